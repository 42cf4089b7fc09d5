"""Headless Chromium (Debian's ``chromium`` package) for the tests that look at pages in a real
browser: the DOM after the page's scripts ran, and screenshots."""
from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="no chromium on PATH (Debian: apt-get install chromium; .ci/run installs it)")


def _chromium(*args: str, budget_ms: int) -> subprocess.CompletedProcess:
    assert CHROMIUM is not None
    with tempfile.TemporaryDirectory() as profile:  # a fresh profile: tests may run side by side
        return subprocess.run(
            [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
             f"--user-data-dir={profile}", f"--virtual-time-budget={budget_ms}", *args],
            capture_output=True, text=True, timeout=180)


def dump_dom(url: str, budget_ms: int = 5000) -> str:
    """The page's DOM as HTML once its scripts ran (``--dump-dom``)."""
    return _chromium("--dump-dom", url, budget_ms=budget_ms).stdout


def screenshot(url: str, png: Path, width: int = 1200, height: int = 900, budget_ms: int = 5000) -> Path:
    """A PNG of the page's first ``width`` x ``height`` pixels."""
    _chromium(f"--screenshot={png}", f"--window-size={width},{height}", url, budget_ms=budget_ms)
    assert png.is_file(), f"chromium wrote no screenshot {png}"
    return png
