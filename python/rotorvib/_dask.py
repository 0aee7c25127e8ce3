"""Studies on a Dask cluster: ``rotorvib.run(path, client=client)``.

The client process loads the scenario, runs every analysis but the studies' samples itself,
and writes the result folder; the samples of each study go to the workers in chunks of
consecutive indices. What travels:

- to each worker once (``Client.scatter(..., broadcast=True)``): the scenario and the data
  files it names, as bytes (no shared file system is assumed); a worker writes them into a
  temporary folder of its own, keyed by their SHA-256, loads the scenario there and keeps the
  prepared study for the following chunks;
- with each task: the study's name, the chunk's sample range and the client's build id; a
  worker whose rotorvib build differs refuses the task (``VersionMismatchError``), and every
  worker is asked for its build before anything is submitted;
- back: the chunk's rows as JSON (every double written so that it reads back to its bits).

Sample i of a study is a function of the scenario, the seed and i alone, so the rows, the
table and the statistics are those of a local run for any chunking and any number of workers
of the same instruction set. faer picks its SIMD kernels at run time: workers whose CPUs offer
other instruction sets (AVX2 against AVX-512) may differ from the client in the last bits; a
warning names them.
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
import threading
import warnings
from pathlib import Path
from typing import Any

from . import _rotorvib
from .errors import RunError, ScenarioError, VersionMismatchError

# Worker-side caches: the folders the bundles were written to, and the prepared studies.
_FOLDERS: dict = {}
_PLANS: dict = {}
_LOCK = threading.Lock()
# Chunks this process computed (read by tests and diagnostics through Client.run).
_TASKS = [0]


def task_count() -> int:
    """How many chunks this worker process has computed."""
    return _TASKS[0]


def reset_counts() -> None:
    """Sets this worker's chunk count back to 0."""
    _TASKS[0] = 0


def worker_build() -> tuple:
    """This process's rotorvib build and SIMD level (run on every worker by the client)."""
    return (_rotorvib.BUILD_ID, _rotorvib.SIMD)


def _cleanup_folders() -> None:
    for folder in list(_FOLDERS.values()):
        shutil.rmtree(folder, ignore_errors=True)
    _FOLDERS.clear()


def _unpack(bundle: tuple) -> Path:
    """The scenario of a bundle, written under a temporary folder of this process (once)."""
    digest, scenario_rel, files = bundle
    with _LOCK:
        folder = _FOLDERS.get(digest)
        if folder is None:
            if not _FOLDERS:
                import atexit

                atexit.register(_cleanup_folders)
            folder = Path(tempfile.mkdtemp(prefix="rotorvib-bundle-"))
            for rel, data in files:
                target = folder / rel
                # Relative paths from scenario_bundle only; refuse anything that would leave the folder.
                if not target.resolve().is_relative_to(folder.resolve()):
                    raise RunError(f"bundle entry {rel!r} leaves its folder; refused")
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(data)
            _FOLDERS[digest] = folder
    return folder / scenario_rel


def worker_rows(bundle: tuple, study: str, start: int, end: int, build_id: str) -> bytes:
    """A Dask task: the rows of samples start..end of ``study``, as JSON bytes."""
    if build_id != _rotorvib.BUILD_ID:
        raise VersionMismatchError(
            f"this worker runs {_rotorvib.BUILD_ID}, the client {build_id}: install the same rotorvib on both"
        )
    key = (bundle[0], study)
    plan = _PLANS.get(key)
    if plan is None:
        plan = _rotorvib.StudyPlan(str(_unpack(bundle)), study)
        with _LOCK:
            _PLANS[key] = plan
    rows = plan.rows_json(start, end, 1)
    with _LOCK:
        _TASKS[0] += 1
    return rows


def _check_workers(client: Any) -> None:
    builds = client.run(worker_build)
    if not builds:
        raise RunError("the Dask cluster has no workers")
    other = {w: b for w, (b, _) in builds.items() if b != _rotorvib.BUILD_ID}
    if other:
        listed = ", ".join(f"{w}: {b}" for w, b in sorted(other.items()))
        raise VersionMismatchError(
            f"the client runs {_rotorvib.BUILD_ID}; these workers run another build: {listed}"
        )
    simd = {w: s for w, (_, s) in builds.items() if s != _rotorvib.SIMD}
    if simd:
        listed = ", ".join(f"{w}: {s}" for w, s in sorted(simd.items()))
        warnings.warn(
            f"the client's CPU offers {_rotorvib.SIMD}, these workers' differ ({listed}): "
            "their rows may differ from a local run in the last bits",
            stacklevel=3,
        )


def _bundle(path: Path) -> tuple:
    scenario_rel, files = _rotorvib.scenario_bundle(str(path))
    h = hashlib.sha256()
    for rel, data in files:
        h.update(rel.encode())
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    digest = h.hexdigest()
    # The bundle must hold every file the scenario reads: load it from a copy as a worker will.
    with tempfile.TemporaryDirectory(prefix="rotorvib-bundle-check-") as tmp:
        for rel, data in files:
            target = Path(tmp) / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(data)
        try:
            _rotorvib.check(str(Path(tmp) / scenario_rel))
        except ScenarioError as e:
            raise ScenarioError(
                f"{path}: the scenario does not load from the files sent to the workers "
                f"({len(files)} files found from its file names): {e}"
            ) from e
    return (digest, scenario_rel, files)


def run(path: Path, out: Path | None, client: Any, *, threads, force, chunk_size, progress=None) -> Any:
    """rotorvib.run with a Dask client (see the module docs)."""
    from . import _result

    kinds = [kind for _, kind in _rotorvib.load_scenario(str(path)).analyses]
    if "study" not in kinds:
        # Nothing to spread: the run is the local one.
        summary, tables, folder = _rotorvib.run_local(
            str(path), None if out is None else str(out), threads, force, progress
        )
        return _result(summary, tables, folder)
    if chunk_size is not None and chunk_size < 1:
        raise RunError(f"chunk_size = {chunk_size}: at least 1 sample per task")
    _check_workers(client)
    bundle = _bundle(path)
    shared = client.scatter(bundle, broadcast=True, hash=False)
    nworkers = max(1, sum(client.nthreads().values()))

    def rows(study: str, samples: int, abandoned) -> list:
        size = chunk_size or max(1, -(-samples // (4 * nworkers)))
        ranges = [(s, min(s + size, samples)) for s in range(0, samples, size)]
        futures = [
            client.submit(worker_rows, shared, study, s, e, _rotorvib.BUILD_ID, pure=False)
            for s, e in ranges
        ]
        from distributed import as_completed

        done = {}
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut in as_completed(futures):
                if abandoned.is_set():
                    raise KeyboardInterrupt
                done[index[fut.key]] = fut.result()
        finally:
            if len(done) < len(futures):
                client.cancel(futures)
        return [done[i] for i in range(len(futures))]

    summary, tables, folder = _rotorvib.run_with_rows(
        str(path), None if out is None else str(out), threads, force, rows, progress
    )
    return _result(summary, tables, folder)


__all__ = ["reset_counts", "run", "task_count", "worker_build", "worker_rows"]
