"""Shared fixtures of the rotorvib Python tests: the repository, the CLI binary, Matrix Market
files written with every bit of their values."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]


def cli_path() -> Path:
    """The `rotorvib` binary: $ROTORVIB_BIN, else the workspace's release build."""
    env = os.environ.get("ROTORVIB_BIN")
    p = Path(env) if env else REPO / "target" / "release" / "rotorvib"
    if not p.is_file():
        pytest.fail(
            f"the rotorvib binary is needed to compare with the CLI: build it "
            f"(cargo build --release) or set ROTORVIB_BIN; not found at {p}"
        )
    return p


@pytest.fixture(scope="session")
def cli():
    """Runs `rotorvib ARGS...`, returns the completed process (check=True)."""
    exe = cli_path()

    def call(*args: str, cwd: Path | None = None, check: bool = True):
        return subprocess.run(
            [str(exe), *map(str, args)],
            cwd=cwd,
            capture_output=True,
            text=True,
            check=check,
            timeout=600,
        )

    return call


def write_mtx(path: Path, m: np.ndarray) -> Path:
    """A dense real Matrix Market file; repr() gives the shortest decimal of each double,
    which reads back to the same bits."""
    m = np.atleast_2d(np.asarray(m, dtype=np.float64))
    lines = ["%%MatrixMarket matrix array real general", f"{m.shape[0]} {m.shape[1]}"]
    lines += [repr(float(v)) for v in m.T.ravel()]  # column-major
    path.write_text("\n".join(lines) + "\n")
    return path
