"""Packaging: every package folder of the design card's layout is installed under the project's
namespace (pyproject's ``package-dir`` + ``packages``), and every data file of the physics is
package data, so a non-editable ``pip install .`` has all that a checkout has."""
import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def _dotted(folder: Path) -> str:
    """The installed name of a package folder, through the package-dir mapping."""
    rel = folder.relative_to(ROOT).as_posix()
    for name, where in sorted(CONFIG["package-dir"].items(), key=lambda kv: -len(kv[1])):
        if rel == where or rel.startswith(where + "/"):
            return name + rel[len(where):].replace("/", ".")
    raise AssertionError(f"{rel} is not under any package-dir mapping")


def test_every_package_folder_is_listed():
    folders = [p.parent for top in ("cosim", "models", "controllers", "fmus")
               for p in (ROOT / top).rglob("__init__.py")]
    missing = sorted({_dotted(f) for f in folders} - set(CONFIG["packages"]))
    assert not missing, f"add to [tool.setuptools] packages in pyproject.toml: {missing}"
    assert all(n == "cosim" or n.startswith("cosim.") for n in CONFIG["packages"])


def _glob(pattern: str) -> re.Pattern:
    """setuptools' package-data glob: ``*`` stays inside one folder, ``**/`` spans folders."""
    rx = re.escape(pattern).replace(r"\*\*/", "(?:.*/)?").replace(r"\*", "[^/]*")
    return re.compile(rx + r"\Z")


def test_every_physics_data_file_is_package_data():
    patterns = CONFIG["package-data"]["cosim.models"]
    models = ROOT / "models"
    data = [p for p in models.rglob("*") if p.is_file() and p.suffix not in (".py", ".pyc")
            and "__pycache__" not in p.parts]
    assert data, "models/ ships data files (tables, polars, MJCF)"
    unmatched = [p.relative_to(models).as_posix() for p in data
                 if not any(_glob(pat).match(p.relative_to(models).as_posix()) for pat in patterns)]
    assert not unmatched, f"add to package-data of cosim.models: {unmatched}"
