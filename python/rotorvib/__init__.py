"""rotorvib from Python: rotorcraft vibration analysis on the library of the ``rotorvib`` CLI.

SI units throughout; frequencies ω in rad/s (names carry their unit: ``omega_rad_s``,
``freq_hz``); harmonic signals are peak phasors, x(t) = Re(X e^{jωt}).

- :class:`StateSpace` — a plant ẋ = Ax + Bu, y = Cx + Du with named channels;
  ``frequency_response(omega)`` is the CLI's kernel (bit-identical), ``poles()``,
  ``feedback``/``append``/``series`` in python-control's vocabulary,
  ``to_control()``/``StateSpace.from_control(sys)``.
- :func:`load_scenario`, :func:`check`, :func:`run` — TOML scenarios; ``run`` writes the same
  result folder as ``rotorvib run`` and returns the summary and the tables; with ``client=`` a
  ``dask.distributed.Client``, a study's samples are computed on the cluster's workers.
- :class:`Device`, :func:`presets` — device presets and their dynamic stiffness K(ω).
- :class:`PerformanceIndex` — J, J₀ and PI for given sensor phasors.
- :mod:`rotorvib.errors` — the exception classes.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from . import errors
from ._rotorvib import (
    BUILD_ID,
    SIMD,
    Device,
    PerformanceIndex,
    Scenario,
    StateSpace,
    __version__,
    check,
    load_scenario,
    presets,
)
from ._rotorvib import run_local as _run_local
from .errors import (
    DeviceError,
    FrequencyError,
    ObjectiveError,
    ResultFolderError,
    RotorvibError,
    RunError,
    ScenarioError,
    StateSpaceError,
    VersionMismatchError,
)

__all__ = [
    "BUILD_ID",
    "SIMD",
    "Device",
    "DeviceError",
    "FrequencyError",
    "ObjectiveError",
    "PerformanceIndex",
    "ResultFolderError",
    "RotorvibError",
    "RunError",
    "RunResult",
    "Scenario",
    "ScenarioError",
    "StateSpace",
    "StateSpaceError",
    "VersionMismatchError",
    "__version__",
    "append",
    "check",
    "errors",
    "feedback",
    "load_scenario",
    "presets",
    "run",
    "series",
]


def append(*systems: StateSpace) -> StateSpace:
    """Block-diagonal combination of the systems, in order (python-control's ``append``)."""
    if not systems:
        raise StateSpaceError("append: give at least one system")
    out = systems[0]
    for s in systems[1:]:
        out = out.append(s)
    return out


def series(*systems: StateSpace) -> StateSpace:
    """Series connection ``sys1`` then ``sys2`` …: y = G_n ⋯ G_2 G_1 u (python-control's
    ``series(sys1, sys2, …)``); each system's outputs drive the next one's inputs in order."""
    if not systems:
        raise StateSpaceError("series: give at least one system")
    out = systems[0]
    for s in systems[1:]:
        out = out.series(s)
    return out


def feedback(sys1: StateSpace, sys2: Any = 1, sign: int = -1) -> StateSpace:
    """python-control's ``feedback(sys1, sys2=1, sign=-1)``: u₁ = r + sign·y₂, u₂ = y₁,
    output y₁; ``sys2`` a StateSpace or a gain (a number or an array)."""
    return sys1.feedback(sys2, sign)


@dataclass
class RunResult:
    """What :func:`run` returns.

    ``summary`` is ``summary.json`` as a dict; ``tables`` maps each CSV file name of the folder
    (``nb-response.csv``) to its table: a pandas DataFrame when pandas is installed, else a
    numpy structured array (integers as int64, other numbers as float64, text as objects); ``out`` is the result folder.
    """

    summary: dict
    tables: dict = field(default_factory=dict)
    out: Path = Path(".")


def _table(header: list, columns: list) -> Any:
    try:
        import pandas as pd
    except ImportError:
        pd = None
    if pd is not None:
        return pd.DataFrame({h: c for h, c in zip(header, columns)}, columns=header)
    import numpy as np

    arrays = [
        c if isinstance(c, np.ndarray) else np.asarray(c, dtype=object)
        for c in columns
    ]
    dtype = [(h, a.dtype) for h, a in zip(header, arrays)]
    n = len(arrays[0]) if arrays else 0
    out = np.empty(n, dtype=dtype)
    for h, a in zip(header, arrays):
        out[h] = a
    return out


def _result(summary_json: str, tables: list, out: Any) -> RunResult:
    return RunResult(
        summary=json.loads(summary_json),
        tables={name: _table(header, cols) for name, header, cols in tables},
        out=Path(out),
    )


def run(
    path: str | Path,
    out: str | Path | None = None,
    client: Any = None,
    *,
    threads: int | None = None,
    force: bool = False,
    chunk_size: int | None = None,
    progress: Callable[[str, str, int, int], Any] | None = None,
) -> RunResult:
    """Runs a scenario and writes its result folder, as ``rotorvib run PATH --out OUT``.

    ``out`` defaults to ``results/NAME`` (NAME the scenario name) under the current folder; a
    folder that is not a rotorvib result folder is refused unless it is empty or ``force`` is
    set (files of the outputs' names are then replaced, others kept). The folder is written
    atomically (a temporary folder beside it, then renames) by the same writer as the CLI:
    summary.json, one CSV table per analysis, the SVG plots and UFF files.

    ``threads``: worker threads of the local computation (default: all cores); the numbers do
    not depend on it.

    ``client``: a ``dask.distributed.Client``. The samples of the scenario's study analyses
    are then computed on the cluster's workers, ``chunk_size`` samples per task (default: about
    four tasks per worker); the scenario and the data files it names travel with the tasks, the
    workers check that they run this rotorvib build, and only this process writes the folder.
    The folder is the one a local run writes, table for table.

    ``progress``: called in this thread as ``progress(stage, name, index, count)``:
    ``("analysis", analysis name, its 0-based index, number of analyses)`` as each analysis
    starts, ``("writing", folder, 0, 1)`` once the temporary result folder exists. The run
    waits for each call; an exception it raises stops the run as Ctrl-C does, and is raised.

    Returns a :class:`RunResult` (summary dict, tables, folder). Raises ScenarioError for a bad
    scenario (with every problem's file, line and column), RunError when an analysis fails,
    ResultFolderError when the folder is refused or cannot be written, and KeyboardInterrupt on
    Ctrl-C: the analysis in flight stops at its next evaluation (a tuning's objective, a
    sweep's frequency, a study's sample), the writer removes its temporary folder, and the
    previous results are kept; nothing of the run computes after the exception.
    """
    path = Path(path)
    out_arg = None if out is None else Path(out)
    if client is not None:
        from . import _dask

        return _dask.run(
            path, out_arg, client, threads=threads, force=force, chunk_size=chunk_size, progress=progress
        )
    summary, tables, folder = _run_local(path, out_arg, threads, force, progress)
    return _result(summary, tables, folder)
