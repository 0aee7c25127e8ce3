"""Samples per second of a study locally and on a Dask LocalCluster of 1 and 2 worker
processes, and the Dask overhead per chunk (docs/performance.md, "Studies on Dask").

    python python/benches/dask_study.py [SCENARIO] [--repeats 3] [--chunk 8] [--samples 16]

Every figure is the median of --repeats runs made in this one script, so they share the
machine's conditions; the overhead per chunk is the median round trip of a task that computes
no sample (an empty range) on a warm worker, which is scheduling, transfer and the plan lookup.
The ratios (2 workers against 1, 1 worker against the local thread) are what a loaded machine
still measures; the load average before and after is printed with them. The shipped scenario's
studies: `spring-tolerances` (device parameters only), `scatter` (structural: the airframe
rebuilt per sample) and `scatter-retuned` (structural and re-tuned per sample).
"""

from __future__ import annotations

import argparse
import os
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
    ap.add_argument("--samples", type=int, default=16, help="samples per study (0: all)")
    args = ap.parse_args()
    from distributed import Client, LocalCluster

    path = Path(args.scenario)
    load_before = os.getloadavg()[0]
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
    load_after = os.getloadavg()[0]
    cols = ["samples", "local 1 thread", "dask 1 worker", "dask 2 workers"]
    print(f"samples per second; load average {load_before:.1f} before, {load_after:.1f} after; {os.cpu_count()} CPUs")
    print("| study | " + " | ".join(cols) + " | 2 workers / 1 | 1 worker / local |")
    print("|" + " --- |" * (len(cols) + 3))
    for study, r in rows.items():
        ratios = (r["dask 2 workers"] / r["dask 1 worker"], r["dask 1 worker"] / r["local 1 thread"])
        print(
            f"| {study} | {r['samples']} | "
            + " | ".join(f"{r[c]:.1f}" for c in cols[1:])
            + f" | {ratios[0]:.2f} | {ratios[1]:.2f} |"
        )
    for k, v in overhead.items():
        print(f"{k}: {v:.2f}")


if __name__ == "__main__":
    with tempfile.TemporaryDirectory():
        main()
