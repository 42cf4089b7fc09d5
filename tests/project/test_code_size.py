"""The code-size limits (.ci/check_sizes.py): no function over 60 lines and no module over 450
lines in cosim, models, controllers and fmus -- on the checkout, and the check itself on files
of known size."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CHECK = ROOT / ".ci" / "check_sizes.py"


def check(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(CHECK), *args], capture_output=True, text=True,
                          timeout=120)


def test_the_project_keeps_its_size_limits():
    done = check()
    assert done.returncode == 0, done.stdout


def _function(name: str, lines: int) -> str:
    """A function of exactly ``lines`` lines (its def line included)."""
    return f"def {name}():\n" + "".join(f"    x{i} = {i}\n" for i in range(lines - 2)) + "    return 0\n"


def test_the_check_names_each_long_function_and_module_and_passes_the_limits(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "ok.py").write_text(_function("at_limit", 60))
    (pkg / "sub" / "long.py").write_text(
        "class A:\n" + "".join("    " + ln + "\n" for ln in _function("method", 61).splitlines()))
    (pkg / "big.py").write_text(_function("short", 5) + "\n" * 446)     # 451 lines
    done = check("--root", str(tmp_path), "pkg")
    assert done.returncode == 1
    breaches = [ln for ln in done.stdout.splitlines() if not ln.startswith("check_sizes:")]
    assert sorted(breaches) == ["pkg/big.py: module has 451 lines (limit 450)",
                                "pkg/sub/long.py:2: function method has 61 lines (limit 60)"]
    (pkg / "big.py").write_text(_function("short", 5) + "\n" * 445)     # 450 lines
    (pkg / "sub" / "long.py").unlink()
    done = check("--root", str(tmp_path), "pkg")
    assert done.returncode == 0 and "2 files" in done.stdout, done.stdout
