"""The package version comes from the git tags (setuptools-scm, pyproject.toml): checked against
git itself, and the fallback a checkout without git metadata builds with."""
from __future__ import annotations

import re
import shutil
import subprocess
import tomllib
from importlib.metadata import version
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)


def test_version_is_derived_from_the_git_tags():
    """An installed checkout's version is its latest tag (vX.Y.Z -> X.Y.Z) at the tag, or the next
    patch's development release ``X.Y.(Z+1).devN+g<commit>`` after it, naming a commit of this
    repository that lies N commits after the tag (the install may predate later commits)."""
    if shutil.which("git") is None or git("rev-parse", "--git-dir").returncode != 0:
        pytest.skip("not a git checkout (a source tarball builds with the fallback version)")
    tag = git("describe", "--tags", "--abbrev=0", "--match", "v[0-9]*").stdout.strip()
    if not tag:
        pytest.skip("no release tag in this clone (the build takes the fallback version)")
    installed = version("cosim-adaptive")
    major, minor, patch = map(int, tag[1:].split("."))
    if installed == f"{major}.{minor}.{patch}":
        return
    m = re.fullmatch(rf"{major}\.{minor}\.{patch + 1}\.dev(\d+)\+g([0-9a-f]+)(\.d\d{{8}})?", installed)
    assert m, f"version {installed!r} does not follow tag {tag}"
    distance, commit = int(m.group(1)), m.group(2)
    assert git("cat-file", "-e", f"{commit}^{{commit}}").returncode == 0, commit
    count = git("rev-list", "--count", f"{tag}..{commit}").stdout.strip()
    assert count and int(count) == distance, (tag, commit, count, distance)


def test_the_fallback_version_is_the_last_release():
    """setuptools-scm is a build requirement only; its fallback is a valid PEP 440 version of the
    last release (the short version of the build below)."""
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" in cfg["project"]["dynamic"] and "version" not in cfg["project"]
    assert any(r.startswith("setuptools-scm") for r in cfg["build-system"]["requires"])
    fallback = cfg["tool"]["setuptools_scm"]["fallback_version"]
    from packaging.version import Version

    assert Version(fallback).public == "0.2.0"


@pytest.mark.slow
def test_a_checkout_without_git_metadata_builds_with_the_fallback_version(tmp_path):
    """pip prepares the metadata of a copy of the sources without .git (a source tarball):
    the fallback version, not an error."""
    import json
    import sys

    src = tmp_path / "cosim-src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.so", "build")
    for folder in ("cosim", "models", "controllers", "fmus"):
        shutil.copytree(ROOT / folder, src / folder, ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy(ROOT / name, src / name)
    report = tmp_path / "report.json"
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--dry-run", "--no-deps",
                           "--ignore-installed", "--quiet", "--report", str(report), str(src)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    built = json.loads(report.read_text())["install"][0]["metadata"]["version"]
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert built == cfg["tool"]["setuptools_scm"]["fallback_version"]


def test_the_changelog_is_in_keep_a_changelog_form():
    """``## [Unreleased]`` first, then ``## [X.Y.Z] - YYYY-MM-DD`` newest first (the latest
    matching the latest release tag, where the clone has one), sections only of the six kinds."""
    text = (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")
    releases = re.findall(r"^## \[(.+?)\]( - \d{4}-\d{2}-\d{2})?$", text, flags=re.M)
    assert releases[0] == ("Unreleased", "")
    versions = [v for v, _ in releases[1:]]
    assert versions and all(re.fullmatch(r"\d+\.\d+\.\d+", v) for v in versions), versions
    assert all(d for _, d in releases[1:-1])       # dated (the first release predates the log)
    key = [tuple(map(int, v.split("."))) for v in versions]
    assert key == sorted(key, reverse=True)
    kinds = set(re.findall(r"^### (.+)$", text, flags=re.M))
    assert kinds <= {"Added", "Changed", "Deprecated", "Removed", "Fixed", "Security"}, kinds
    assert not re.search(r"^## (?!\[)", text, flags=re.M)    # every release heading bracketed
    if shutil.which("git") and git("rev-parse", "--git-dir").returncode == 0:
        tag = git("describe", "--tags", "--abbrev=0", "--match", "v[0-9]*").stdout.strip()
        if tag:
            assert versions[0] == tag[1:]
