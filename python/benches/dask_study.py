"""Samples per second of a study locally and on a Dask LocalCluster of 1 and 2 worker
processes, and the Dask overhead per chunk (docs/performance.md, "Studies on Dask").

    python python/benches/dask_study.py [SCENARIO] [--repeats 3] [--chunk 8]

Every figure is the median of --repeats runs made in this one script, so they share the
machine's conditions; the overhead per chunk is the median round trip of a task that computes
no sample (an empty range) on a warm worker, which is scheduling, transfer and the plan lookup.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import rotorvib
import rotorvib._dask as rdask
from rotorvib import _rotorvib

REPO = Path(__file__).resolve().parents[2]


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", nargs="?", default=str(REPO / "scenarios" / "generic-5-blade-tolerances.toml"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--chunk", type=int, default=8)
    ap.add_argument("--samples", type=int, default=None, help="samples per study (default: all)")
    args = ap.parse_args()
    from distributed import Client, LocalCluster

    path = Path(args.scenario)
    studies = [n for n, k in rotorvib.load_scenario(path).analyses if k == "study"]
    print(f"scenario {path.name}; studies {studies}; chunk {args.chunk}; repeats {args.repeats}")
    bundle = rdask._bundle(path)
    rows = {}
    for study in studies:
        plan = _rotorvib.StudyPlan(str(path), study)
        n = min(plan.samples, args.samples or plan.samples)
        local = median_time(lambda: plan.rows_json(0, n, 1), args.repeats)
        rows[study] = {"samples": n, "local 1 thread": n / local}
    overhead = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cl, Client(cl) as client:
            shared = client.scatter(bundle, broadcast=True, hash=False)
            for study in studies:
                n = rows[study]["samples"]
                # Warm every worker's plan first.
                client.gather([client.submit(rdask.worker_rows, shared, study, 0, 0, _rotorvib.BUILD_ID, pure=False, workers=[w]) for w in client.nthreads()])

                def once():
                    futs = [
                        client.submit(rdask.worker_rows, shared, study, s, min(s + args.chunk, n), _rotorvib.BUILD_ID, pure=False)
                        for s in range(0, n, args.chunk)
                    ]
                    client.gather(futs)

                rows[study][f"dask {workers} worker{'s' if workers > 1 else ''}"] = n / median_time(once, args.repeats)
            if workers == 1:
                study = studies[0]
                trips = []
                for _ in range(50):
                    t0 = time.perf_counter()
                    client.submit(rdask.worker_rows, shared, study, 0, 0, _rotorvib.BUILD_ID, pure=False).result()
                    trips.append(time.perf_counter() - t0)
                overhead["round trip of an empty chunk (median of 50), ms"] = 1e3 * statistics.median(trips)
    cols = ["samples", "local 1 thread", "dask 1 worker", "dask 2 workers"]
    print("| study | " + " | ".join(cols) + " |")
    print("|" + " --- |" * (len(cols) + 1))
    for study, r in rows.items():
        print(f"| {study} | {r['samples']} | " + " | ".join(f"{r[c]:.1f}" for c in cols[1:]) + " |")
    for k, v in overhead.items():
        print(f"{k}: {v:.2f}")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory():
        main()
