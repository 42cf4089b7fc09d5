"""Sweeps against a ``tls://`` scheduler (issue 28, part 6): a real ``dask scheduler`` and
``dask worker`` with mutual TLS, certificates made here by the ``openssl`` command (a CA, one
certificate for the cluster, one for the client); ``cosim sweep --tls-*`` runs the tiny sweep
through it and gets the sine's figures.  A tls:// address without certificates, certificates
without a tls:// address, and a client certificate the CA did not sign are refused."""
from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from cosim.commands.cli import main
from tests.helpers import TINY_SWEEP
from tests.helpers.dask_processes import scheduler_address, stop

OPENSSL = shutil.which("openssl")
pytestmark = pytest.mark.skipif(OPENSSL is None, reason="the openssl command is not installed")

#: the leaf certificates' extensions, as docs/howto/sweeps.md makes them (they name no host)
LEAF = ("basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature,keyEncipherment\n"
        "extendedKeyUsage=serverAuth,clientAuth\nauthorityKeyIdentifier=keyid\n"
        "subjectKeyIdentifier=hash\n")
EC = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]


def _ssl(*args: str, cwd: Path) -> None:
    subprocess.run([OPENSSL, *args], cwd=cwd, check=True, capture_output=True, timeout=60)


def _ca(d: Path, name: str) -> None:
    _ssl("req", "-x509", *EC, "-keyout", f"{name}.key", "-out", f"{name}.pem", "-days", "2",
         "-subj", f"/CN={name}", "-addext", "basicConstraints=critical,CA:TRUE",
         "-addext", "keyUsage=critical,keyCertSign,cRLSign", cwd=d)


def _leaf(d: Path, name: str, ca: str) -> None:
    (d / "leaf.ext").write_text(LEAF)
    _ssl("req", *EC, "-keyout", f"{name}.key", "-out", f"{name}.csr", "-subj", f"/CN={name}",
         cwd=d)
    _ssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key",
         "-CAcreateserial", "-out", f"{name}.pem", "-days", "2", "-extfile", "leaf.ext", cwd=d)


@pytest.fixture(scope="module")
def certs(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("certs")
    _ca(d, "ca")
    _leaf(d, "cluster", "ca")
    _leaf(d, "client", "ca")
    _ca(d, "other_ca")
    _leaf(d, "stranger", "other_ca")  # a certificate this cluster's CA did not sign
    return d


def _tls(certs: Path, name: str) -> list[str]:
    return ["--tls-ca-file", str(certs / "ca.pem"), "--tls-cert", str(certs / f"{name}.pem"),
            "--tls-key", str(certs / f"{name}.key")]


@pytest.fixture(scope="module")
def tls_cluster(tmp_path_factory, certs):
    """A tls:// scheduler on 127.0.0.1 and one worker, both with the cluster certificate."""
    tmp = tmp_path_factory.mktemp("tls_cluster")
    dask = str(Path(sys.executable).parent / "dask")
    env = {**os.environ, "COSIM_WORKER_CACHE": str(tmp / "worker_cache"), "MPLBACKEND": "Agg"}
    sf = tmp / "scheduler.json"
    procs = [subprocess.Popen([dask, "scheduler", "--protocol", "tls", "--host", "127.0.0.1",
                               "--port", "0", "--scheduler-file", str(sf), "--dashboard-address",
                               "127.0.0.1:0", "--no-show", *_tls(certs, "cluster")], cwd=tmp,
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        address = scheduler_address(sf)
        assert address.startswith("tls://127.0.0.1:")
        procs.append(subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads",
                                       "1", "--no-dashboard", "--local-directory", str(tmp),
                                       *_tls(certs, "cluster")], cwd=tmp, env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True))
        from dask.distributed import Client

        from cosim.sweep.scheduler_address import tls_security

        security = tls_security(address, {"ca_file": str(certs / "ca.pem"),
                                          "cert": str(certs / "client.pem"),
                                          "key": str(certs / "client.key")})
        with Client(address, security=security, timeout="60s") as c:
            c.wait_for_workers(1, timeout=120)
        yield address
    finally:
        stop(procs)


@pytest.mark.parametrize("given", ["options", "table"])
def test_a_sweep_runs_through_a_tls_scheduler(tmp_path, certs, tls_cluster, given):
    """The certificates as ``cosim sweep`` options, or as ``[sweep] tls`` (relative paths)."""
    text, options = TINY_SWEEP, _tls(certs, "client")
    if given == "table":
        for name in ("ca.pem", "client.pem", "client.key"):
            shutil.copy(certs / name, tmp_path / name)
        text += 'tls = { ca_file = "ca.pem", cert = "client.pem", key = "client.key" }\n'
        options = []
    (tmp_path / "tiny.toml").write_text(text)
    out = tmp_path / "sweep"
    assert main(["sweep", str(tmp_path / "tiny.toml"), "--out", str(out), "--quiet",
                 "--scheduler", tls_cluster, *options]) == 0
    with open(out / "sweep.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["completed"] for r in rows] == ["True", "True"]
    assert json.loads((out / "sweep.json").read_text())["scheduler"] == tls_cluster
    for r in rows:  # A sin(2 pi f t), f = 1 Hz, at t = 0, 0.1, 0.2 s
        with open(out / r["run_dir"] / "results.csv", newline="") as fh:
            series = list(csv.DictReader(fh))
        amplitude = float(r["components.src.parameters.amplitude"])
        assert len(series) == 3
        assert [float(s["src.value"]) for s in series] == pytest.approx(
            [amplitude * math.sin(2 * math.pi * float(s["time"])) for s in series], abs=1e-12)


def test_a_tls_address_needs_certificates(tmp_path, capsys):
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    assert main(["sweep", str(tmp_path / "tiny.toml"), "--out", str(tmp_path / "o"),
                 "--scheduler", "tls://127.0.0.1:1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is tls:// and needs certificates" in err
    assert "--tls-ca-file, --tls-cert, --tls-key missing" in err
    assert not (tmp_path / "o").exists()


def test_certificates_need_a_tls_address(tmp_path, certs, capsys):
    (tmp_path / "tiny.toml").write_text(TINY_SWEEP)
    assert main(["sweep", str(tmp_path / "tiny.toml"), "--scheduler", "tcp://127.0.0.1:1",
                 *_tls(certs, "client")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "need a tls:// scheduler, got tcp://127.0.0.1:1" in err


def test_a_client_certificate_the_ca_did_not_sign_is_refused(tmp_path, certs, tls_cluster):
    from dask.distributed import Client

    from cosim.sweep.scheduler_address import tls_security

    security = tls_security(tls_cluster, {"ca_file": str(certs / "ca.pem"),
                                          "cert": str(certs / "stranger.pem"),
                                          "key": str(certs / "stranger.key")})
    with pytest.raises(OSError):
        Client(tls_cluster, security=security, timeout="5s")
    signed = tls_security(tls_cluster, {"ca_file": str(certs / "ca.pem"),
                                        "cert": str(certs / "client.pem"),
                                        "key": str(certs / "client.key")})
    with Client(tls_cluster, security=signed, timeout="60s") as c:  # the same cluster, signed
        assert c.submit(sum, [1, 2]).result() == 3
