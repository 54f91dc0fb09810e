"""The version ermtrace declares and installs as is the release CHANGELOG.md names last.

setuptools-scm reads the version from git tags; a clone without them (tags do not travel
with every clone) counts from pyproject's ``fallback_version`` instead, so that setting
must be the last release. Before, it said 0.1.0 while CHANGELOG said 0.2.0, and such a
clone installed as 0.1.1.devN, the version every report then recorded.
"""

from __future__ import annotations

import json
import re
import tomllib
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

import pytest
from packaging.version import Version

ROOT = Path(__file__).parents[1]


def latest_release() -> Version:
    """The newest ``## X.Y.Z`` heading of CHANGELOG.md (``## Unreleased`` is not one)."""
    for line in (ROOT / "CHANGELOG.md").read_text().splitlines():
        m = re.match(r"## v?(\d+\.\d+\.\d+)\b", line)
        if m:
            return Version(m.group(1))
    raise AssertionError("CHANGELOG.md names no release (## X.Y.Z)")


def next_dev_base(release: Version) -> tuple[int, ...]:
    """The release setuptools-scm's default scheme (guess-next-dev) counts development
    versions towards after ``release``: its last component plus one."""
    parts = list(release.release)
    parts[-1] += 1
    return tuple(parts)


def test_fallback_version_is_the_last_release() -> None:
    scm = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools_scm"]
    assert Version(scm["fallback_version"]) == latest_release(), (
        "pyproject.toml's [tool.setuptools_scm] fallback_version must be CHANGELOG.md's "
        "newest release (the release step sets both)"
    )


def test_installed_version_is_the_last_release_or_after_it() -> None:
    """The installed metadata of this checkout: the release itself (its tag, or a tree
    without git metadata) or a development version counted from it. An install made
    elsewhere (another checkout's) says nothing about this one and is skipped; an install
    of this checkout made before a release heading was added must be redone."""
    try:
        dist = distribution("ermtrace")
    except PackageNotFoundError:
        pytest.skip("ermtrace is not installed")
    url = json.loads(dist.read_text("direct_url.json") or "{}").get("url", "")
    if Path(url.removeprefix("file://")).resolve() != ROOT.resolve():
        pytest.skip(f"ermtrace is installed from {url or 'an index'}, not from this checkout")
    installed, release = Version(dist.version), latest_release()
    assert installed == release or (
        installed.is_devrelease and installed.release == next_dev_base(release)
    ), (
        f"installed as {installed}, but CHANGELOG.md's newest release is {release}: "
        f"reinstall (pip install -e .) after setting fallback_version"
    )


def test_the_check_knows_stale_and_foreign_versions() -> None:
    release = Version("0.2.0")
    assert next_dev_base(release) == (0, 2, 1)
    assert Version("0.2.1.dev14+g1a2b3c4").release == next_dev_base(release)
    assert Version("0.1.1.dev255+gf2fa80b91").release != next_dev_base(release)
