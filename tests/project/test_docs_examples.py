"""Every code example of the documentation site runs (docs/**/*.md, and README.md).

- A ```python block runs as a script (``python -c``-like, ``__name__ == "__main__"``) in a
  temporary folder that holds a ``scenarios`` symlink to the repository's scenarios; the blocks of
  one page run in order in the same folder, so a page may build on its earlier blocks.  A block
  fails the test by a non-zero exit (an exception or a failed ``assert`` in the example).
- A ```toml block that is a complete scenario (``[simulation]`` with ``stop_time`` and
  ``[components]``, no ``[procedure]``) is written into that folder as ``<name>.toml`` and run by
  ``cosim.run`` with ``stop_time`` cut to at most 0.5 s; the run must complete.
- An HTML comment on the line before a block steers it: ``<!-- docs-test: skip REASON -->``,
  ``<!-- docs-test: slow -->`` (``@pytest.mark.slow``), ``<!-- docs-test: needs MODULE -->``
  (skipped while MODULE is not importable); several are joined by ``;``
  (``<!-- docs-test: slow; needs MODULE -->``).
"""
from __future__ import annotations

import functools
import importlib.util
import os
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
FENCE = re.compile(r"^(?P<marker><!-- docs-test: (?P<what>[^>]*?) -->\n)?```(?P<lang>python|toml)[^\n]*\n"
                   r"(?P<code>.*?)^```\s*$", re.MULTILINE | re.DOTALL)


@dataclass
class Example:
    page: Path
    index: int
    lang: str
    code: str
    marker: str

    @property
    def markers(self) -> list[str]:
        return [m.strip() for m in self.marker.split(";") if m.strip()]

    @property
    def id(self) -> str:
        return f"{self.page.relative_to(ROOT)}#{self.index}-{self.lang}"


def _is_scenario(code: str) -> bool:
    try:
        data = tomllib.loads(code)
    except tomllib.TOMLDecodeError:
        return False
    return ("stop_time" in data.get("simulation", {}) and "components" in data
            and "procedure" not in data)


@functools.lru_cache(maxsize=1)
def examples() -> tuple[Example, ...]:
    found = []
    for page in [ROOT / "README.md", *sorted(DOCS.rglob("*.md"))]:   # the front page too
        if page.parent != ROOT and "reference" in page.relative_to(DOCS).parts:
            continue                                     # generated pages hold no examples
        for i, m in enumerate(FENCE.finditer(page.read_text(encoding="utf-8"))):
            if m["lang"] == "toml" and not _is_scenario(m["code"]):
                continue
            found.append(Example(page, i, m["lang"], m["code"], (m["what"] or "").strip()))
    return tuple(found)


def _params():
    out = []
    for ex in examples():
        marks = [pytest.mark.slow] if "slow" in ex.markers else []
        out.append(pytest.param(ex, id=ex.id, marks=marks))
    return out


def test_the_site_has_examples():
    """The collector finds the blocks (a broken pattern would silently test nothing)."""
    langs = [ex.lang for ex in examples()]
    assert langs.count("python") >= 4 and langs.count("toml") >= 1


@pytest.fixture(scope="session")
def folders(tmp_path_factory):
    """One working folder per page, with ``scenarios`` linked to the repository's (session scope:
    under pytest-xdist a worker may run other modules between one page's blocks, and a module
    fixture would then be made anew)."""
    made: dict[Path, Path] = {}

    def folder(page: Path) -> Path:
        if page not in made:
            d = tmp_path_factory.mktemp(page.stem)
            (d / "scenarios").symlink_to(ROOT / "scenarios")
            made[page] = d
        return made[page]
    return folder


def _skip_reason(ex: Example) -> str | None:
    for marker in ex.markers:
        if marker.startswith("skip"):
            return marker[4:].strip() or "marked skip"
        if marker.startswith("needs "):
            module = marker[6:].strip()
            try:
                if importlib.util.find_spec(module) is None:
                    return f"needs {module}"
            except ModuleNotFoundError:
                return f"needs {module}"
    return None


def _run(ex: Example, cwd: Path) -> None:
    """Run one block in ``cwd`` (the page's folder); AssertionError with its output on failure."""
    env = dict(os.environ, MPLBACKEND="Agg")
    if ex.lang == "python":
        script = cwd / f"example_{ex.index}.py"
        script.write_text(ex.code, encoding="utf-8")
        proc = subprocess.run([sys.executable, script.name], cwd=cwd, env=env,
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"{ex.id} failed:\n{proc.stdout[-2000:]}\n{proc.stderr[-4000:]}"
        return
    import cosim

    data = tomllib.loads(ex.code)
    path = cwd / f"{data.get('name', f'example_{ex.index}')}.toml"
    path.write_text(ex.code, encoding="utf-8")
    stop = min(float(data["simulation"]["stop_time"]), 0.5)
    result = cosim.run(str(path), out=str(cwd / "results" / path.stem), plots=False, force=True,
                       set={"simulation.stop_time": stop})
    assert result.ok, f"{ex.id}: {result.error}"
    assert result.series["time"][-1] == pytest.approx(stop)


#: page -> indices of its blocks run in this process (their files are in the page's folder)
_DONE: dict[Path, set[int]] = {}


@pytest.mark.parametrize("ex", _params())
def test_example_runs(ex: Example, folders):
    reason = _skip_reason(ex)
    if reason:
        pytest.skip(reason)
    cwd = folders(ex.page)
    done = _DONE.setdefault(ex.page, set())
    # the earlier blocks of the page first, when this process has not run them (pytest-xdist may
    # give a page's blocks to different workers): a block may build on the ones before it
    for before in examples():
        if (before.page == ex.page and before.index < ex.index and before.index not in done
                and _skip_reason(before) is None and "slow" not in before.markers):
            _run(before, cwd)
            done.add(before.index)
    _run(ex, cwd)
    done.add(ex.index)
