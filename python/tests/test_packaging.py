"""The package builds from the workspace's crates at the workspace's versions."""

from __future__ import annotations

import pytest

import rotorvib
from conftest import REPO

tomllib = pytest.importorskip("tomllib")


def locked(path):
    with open(path, "rb") as f:
        return {(p["name"], p["version"]) for p in tomllib.load(f)["package"]}


def test_shared_crates_are_locked_at_the_workspace_s_versions():
    """Every crate both lock files hold is here at a version the workspace locks too (the
    workspace may hold more, for its dev-dependencies): faer's kernels, and so the numbers, are
    those of the CLI."""
    ws, py = locked(REPO / "Cargo.lock"), locked(REPO / "python" / "Cargo.lock")
    ws_names = {n for n, _ in ws}
    shared = {n for n, _ in py} & ws_names
    assert "faer" in shared and "rotorvib-ss" in shared
    for name in sorted(shared):
        assert {v for n, v in py if n == name} <= {v for n, v in ws if n == name}, name


def test_version_is_the_workspace_s():
    with open(REPO / "Cargo.toml", "rb") as f:
        ws = tomllib.load(f)["workspace"]["package"]["version"]
    assert rotorvib.__version__ == ws
    assert rotorvib.BUILD_ID.startswith(f"rotorvib {ws} ")
