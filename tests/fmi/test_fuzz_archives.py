"""Property-based fuzzing of archive layouts (hypothesis): zip files with hostile member names,
sizes, counts and headers that lie, read as FMUs (``read_description``, ``loading.unpack``) and
as SSPs (``read_ssp``), under small limits.  Every archive is either accepted within the limits
or refused with an ``InputError``; nothing is written outside the folder it is unpacked into, a
refused FMU leaves no unpack folder and a refused SSP nothing in the cache."""
from __future__ import annotations

import os
import random
import struct
import tempfile
import zipfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cosim.core.errors import InputError
from cosim.core.scratch import root_name

NAMES = st.sampled_from(["modelDescription.xml", "SystemStructure.ssd", "binaries/linux64/m.so",
                         "resources/a.txt", "../up.txt", "/abs.txt", "a/../../b.txt", "c:\\x",
                         "dir/", "a\\b.txt", "resources/", "x" * 200]) | st.text(
    alphabet="ab./\\:", min_size=1, max_size=12)
MEMBERS = st.lists(st.tuples(NAMES, st.integers(0, 40_000), st.booleans()), max_size=8)
DESCRIPTION = (b'<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" '
               b'guid="{0}"><CoSimulation modelIdentifier="m"/><ModelVariables/>'
               b'<ModelStructure/></fmiModelDescription>')
LIMITS = {"COSIM_MAX_MEMBER_BYTES": "30000", "COSIM_MAX_UNPACKED_BYTES": "60000",
          "COSIM_MAX_MEMBERS": "6", "COSIM_MAX_XML_BYTES": "20000"}


def archive(path: Path, members, lie: int | None, seed: int) -> None:
    """A zip of ``members`` (name, size, compressible); ``lie``: the index of a member whose
    declared size is rewritten to a smaller value in both headers."""
    rng = random.Random(seed)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for name, size, zeros in members:
            data = DESCRIPTION if name == "modelDescription.xml" else (
                bytes(size) if zeros else rng.randbytes(size))
            try:
                z.writestr(name, data)
            except (ValueError, OSError):  # a name zipfile itself refuses to write
                pass
    if lie is None:
        return
    data = bytearray(path.read_bytes())
    entries = [i for i in range(len(data)) if data[i:i + 4] == b"PK\x01\x02"]
    locals_ = [i for i in range(len(data)) if data[i:i + 4] == b"PK\x03\x04"]
    if entries and len(entries) == len(locals_):
        k = lie % len(entries)
        struct.pack_into("<I", data, entries[k] + 24, 10)
        struct.pack_into("<I", data, locals_[k] + 22, 10)
        path.write_bytes(bytes(data))


#: where each example's folder goes (the FMU test points tempfile at a folder inside it)
BASE = tempfile.gettempdir()


def _outside(root: Path) -> set[str]:
    return set(os.listdir(root))


@settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(members=MEMBERS, lie=st.none() | st.integers(0, 7), seed=st.integers(0, 2**16))
def test_hostile_fmu_archives_are_accepted_or_refused_in_one_line(monkeypatch, members, lie, seed):
    from cosim.core import limits
    from cosim.fmi import loading
    from cosim.fmi.description import read_description

    for k, v in LIMITS.items():
        monkeypatch.setenv(k, v)
    with tempfile.TemporaryDirectory(dir=BASE) as work:
        root = Path(work)
        (root / "tmp").mkdir()
        monkeypatch.setattr(tempfile, "tempdir", str(root / "tmp"))
        fmu = root / "m.fmu"
        archive(fmu, members, lie, seed)
        before = _outside(root)
        try:
            read_description(fmu)
        except InputError as exc:
            assert "\n" not in str(exc)
        try:
            folder = loading.unpack(fmu, "m")
        except InputError as exc:
            assert "\n" not in str(exc)
            scratch = root / "tmp" / root_name()  # cosim.core.scratch's root stays
            assert os.listdir(root / "tmp") == [scratch.name] and os.listdir(scratch) == []
        else:
            total = sum(f.stat().st_size for f in Path(folder).rglob("*") if f.is_file())
            assert total <= limits.limit("COSIM_MAX_UNPACKED_BYTES")
            loading.remove(folder)
        assert _outside(root) == before  # nothing written beside the archive
        assert not (root.parent / "up.txt").exists() and not Path("/abs.txt").exists()


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(members=MEMBERS, lie=st.none() | st.integers(0, 7), seed=st.integers(0, 2**16))
def test_hostile_ssp_archives_are_refused_and_never_cached(monkeypatch, members, lie, seed):
    from cosim.ssp.reader import read_ssp

    for k, v in LIMITS.items():
        monkeypatch.setenv(k, v)
    with tempfile.TemporaryDirectory(dir=BASE) as work:
        root = Path(work)
        monkeypatch.setenv("COSIM_FMU_CACHE", str(root / "cache"))
        ssp = root / "m.ssp"
        archive(ssp, members, lie, seed)
        try:
            read_ssp(ssp)
        except InputError as exc:
            assert "\n" not in str(exc)
        cached = root / "cache" / "ssp"
        assert not cached.exists() or os.listdir(cached) == []  # no SSP here validates
        assert sorted(os.listdir(root)) in (["m.ssp"], ["cache", "m.ssp"])
