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


def test_the_wheel_holds_the_packages_behind_the_symlinks_and_their_data(tmp_path):
    """``pip install .`` builds a wheel: it must build (with setuptools-scm, every git-tracked
    file would be package data, the cosim/models, cosim/controllers and cosim/fmus symlinks
    included, and setuptools cannot copy those), hold the three symlinked packages' modules and
    data files, and no entry for the symlinks themselves."""
    import subprocess
    import sys
    import zipfile

    proc = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w",
                           str(tmp_path), str(ROOT)], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    (wheel,) = tmp_path.glob("cosim_adaptive-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for expected in ("cosim/controllers/lqr.py", "cosim/models/turbine/data/airfoils/airfoils.txt",
                     "cosim/fmus/c/fmi2_shell.c", "cosim/models/data/pendulum_mujoco.xml",
                     "cosim/core/errors.py", "cosim/commands/cli.py"):
        assert expected in names, expected
    assert not {"cosim/controllers", "cosim/models", "cosim/fmus"} & names
    data = [p.relative_to(ROOT).as_posix() for top in ("models", "fmus/c")
            for p in (ROOT / top).rglob("*") if p.is_file() and p.suffix not in (".py", ".pyc")
            and "__pycache__" not in p.parts]
    missing = [d for d in data if f"cosim/{d}" not in names]
    assert not missing, missing
