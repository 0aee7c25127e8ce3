#!/usr/bin/env python3
"""Frequency-response sweeps: rotorvib against python-control (slycot TB05AD) and a hand-written
numpy eigendecomposition sweep, on the same plants, on this machine, in one run.

The plants are those of benches/frequency_response.rs, rebuilt here with numpy's generator:
lightly damped modes (0.5-3 %) log-spaced from 1 to 100 Hz in real Jordan form, hidden behind a
similarity transform T = U diag(1..10) V^T; m = 6 inputs, p = 30 outputs; omega log-spaced from
0.5 to 150 Hz. Each plant is written as Matrix Market files and swept by `rotorvib frf` (its own
printed preparation and sweep times: file reading and CSV writing are excluded, as they are for
the Python peers), by python-control's `frequency_response` at 1 and 2 BLAS threads, and by the
numpy residue sweep. The script also checks that rotorvib's numbers agree with python-control's.

Needs: python3 with numpy, scipy, control 0.10, slycot, threadpoolctl (pip install control slycot
threadpoolctl), and a release build (`cargo build --release`). Usage:

    python3 benches/peer_frf.py [--sizes 100,400,1000,2000] [--freqs 1000] [--repeat 3]
                                [--out docs/performance-peer.md]

The plants as real exports look (second-order blocks in displacement/velocity coordinates, the
free-free M/C/K model with acceleration outputs, ...; `rotorvib_ss::synth` through the
`synth_plant` example, `cargo build --release --bin rotorvib --example synth_plant`) are swept
by the same peers through benches/peer_plants.py:

    python3 benches/peer_frf.py --plants second-order,mck-free [--sizes 1000,2000] [--freqs 1000]
                                [--repeat 2] [--peer-threads 1] [--peers control,numpy]

and the whole peer table of docs/performance.md (both plant families, n = 100 ... 2000, 1000 and
10 000 frequencies) in one command, about 40 minutes on a quiet 2-core machine:

    env -u OPENBLAS_CORETYPE -u OPENBLAS_L2_SIZE python3 benches/peer_frf.py --table --out FILE
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np


def structural(n, m, p, seed):
    rng = np.random.default_rng(seed)
    k = n // 2
    f = np.geomspace(1.0, 100.0, k)
    w = 2 * np.pi * f
    z = rng.uniform(0.005, 0.03, k)
    a = np.zeros((n, n))
    for i in range(k):
        s, wd = -z[i] * w[i], w[i] * np.sqrt(1 - z[i] ** 2)
        a[2 * i, 2 * i] = s
        a[2 * i + 1, 2 * i + 1] = s
        a[2 * i, 2 * i + 1] = wd
        a[2 * i + 1, 2 * i] = -wd
    b = rng.standard_normal((n, m)) * np.repeat(w, 2)[:, None]
    c = rng.standard_normal((p, n))
    u, _ = np.linalg.qr(rng.standard_normal((n, n)))
    v, _ = np.linalg.qr(rng.standard_normal((n, n)))
    sv = np.linspace(1.0, 10.0, n)
    t = (u * sv) @ v.T
    tinv = (v / sv) @ u.T
    return t @ a @ tinv, t @ b, c @ tinv, np.zeros((p, m))


def write_mtx(path, x):
    with open(path, "w") as fh:
        fh.write("%%MatrixMarket matrix array real general\n")
        fh.write(f"{x.shape[0]} {x.shape[1]}\n")
        fh.write("\n".join(repr(float(v)) for v in x.T.ravel()))
        fh.write("\n")


def time_it(fn, repeat):
    times = []
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def python_control(a, b, c, d, omega, threads, repeat):
    import control
    from threadpoolctl import threadpool_limits

    def run():
        sys_ = control.ss(a, b, c, d)
        return sys_.frequency_response(omega, squeeze=False).fresp  # p x m x F

    with threadpool_limits(limits=threads):
        return time_it(run, repeat)


def numpy_eig(a, b, c, omega, threads, repeat):
    from threadpoolctl import threadpool_limits

    def run():
        lam, v = np.linalg.eig(a)
        cv = c @ v
        vb = np.linalg.solve(v, b)
        res = (cv.T[:, :, None] * vb[:, None, :]).reshape(a.shape[0], -1)  # n x (p m)
        h = 1.0 / (1j * omega[:, None] - lam[None, :])  # F x n
        return (h @ res).reshape(len(omega), c.shape[0], b.shape[1])

    with threadpool_limits(limits=threads):
        return time_it(run, repeat)


def rotorvib(binary, files, omega_file, threads, repeat, out_csv):
    times = []
    for _ in range(repeat):
        cmd = [binary, "frf", "--a", files["A"], "--b", files["B"], "--c", files["C"],
               "--omega-file", omega_file, "--threads", str(threads), "--out", out_csv]
        res = subprocess.run(cmd, capture_output=True, text=True, check=True)
        mt = re.search(r"preparation ([0-9.]+) ms, sweep ([0-9.]+) ms", res.stdout)
        path = re.search(r"path: ([a-z-]+)", res.stdout).group(1)
        times.append((float(mt.group(1)) / 1e3, float(mt.group(2)) / 1e3))
    prep = statistics.median(t[0] for t in times)
    sweep = statistics.median(t[1] for t in times)
    return prep, sweep, path


def read_csv(path, nf, p, m):
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=(3, 4))
    g = (data[:, 0] + 1j * data[:, 1]).reshape(nf, p, m)
    return g


def plants(kinds, sizes, freqs, repeat, peer_threads, peers, big_freqs_sizes, out):
    """The plant kinds of `rotorvib_ss::synth` through benches/peer_plants.py (same directory)."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import peer_plants

    argv = ["--kinds", kinds, "--sizes", sizes, "--freqs", freqs, "--repeat", str(repeat),
            "--peer-threads", peer_threads, "--peers", peers, "--big-freqs-sizes", big_freqs_sizes]
    return peer_plants.main(argv + (["--out", out] if out else []))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default=None, help="default 100,400,1000,2000 (1000,2000 with --plants)")
    ap.add_argument("--freqs", default="1000,10000")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default=None)
    ap.add_argument("--binary", default=os.path.join(os.path.dirname(__file__), "..", "target", "release", "rotorvib"))
    ap.add_argument("--plants", default=None,
                    help="plant kinds of rotorvib_ss::synth (second-order, second-order-acc, "
                         "second-order-free, mck, mck-free), swept by benches/peer_plants.py")
    ap.add_argument("--peer-threads", default="1", help="BLAS threads of the peers, with --plants")
    ap.add_argument("--peers", default="control,numpy", help="with --plants: control, numpy or both")
    ap.add_argument("--big-freqs-sizes", default="1000,2000",
                    help="with --plants: the sizes at which --freqs above 1000 run")
    ap.add_argument("--table", action="store_true",
                    help="the whole peer table: this script's plants (n = 100 ... 2000, 1000 ω; "
                         "10 000 ω at n = 1000), then second-order and mck-free at n = 1000 and "
                         "2000, 1000 and 10 000 ω, peers on one BLAS thread, one sample each")
    args = ap.parse_args()
    if args.table:
        part = lambda tag: (args.out + "." + tag) if args.out else None
        classic(args.binary, [100, 400, 1000, 2000], [1000, 10000], args.repeat, part("structural"))
        plants("second-order,mck-free", "1000,2000", "1000,10000", 1, "1", "control,numpy", "1000,2000",
               part("plants"))
        if args.out:
            with open(args.out, "w") as fh:
                for tag in ("structural", "plants"):
                    fh.write(open(part(tag)).read() + "\n")
                    os.remove(part(tag))
        return 0
    if args.plants:
        return plants(args.plants, args.sizes or "1000,2000", args.freqs, args.repeat, args.peer_threads,
                      args.peers, args.big_freqs_sizes, args.out)
    sizes = [int(s) for s in (args.sizes or "100,400,1000,2000").split(",")]
    return classic(args.binary, sizes, [int(s) for s in args.freqs.split(",")], args.repeat, args.out)


def classic(binary, sizes, freq_counts, repeat, out):
    """The structural plants of benches/frequency_response.rs (real Jordan form behind a basis
    of condition 10), rebuilt here with numpy's generator."""
    m, p = 6, 30
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            a, b, c, d = structural(n, m, p, seed=n)
            files = {}
            for name, x in (("A", a), ("B", b), ("C", c)):
                files[name] = os.path.join(tmp, f"{name}{n}.mtx")
                write_mtx(files[name], x)
            for nf in freq_counts:
                if nf > 1000 and n != 1000:
                    continue
                omega = 2 * np.pi * np.geomspace(0.5, 150.0, nf)
                wfile = os.path.join(tmp, f"w{nf}.txt")
                np.savetxt(wfile, omega, fmt="%.17g")
                out_csv = os.path.join(tmp, "frf.csv")
                rv = {t: rotorvib(binary, files, wfile, t, repeat, out_csv) for t in (1, 2)}
                g_rv = read_csv(out_csv, nf, p, m)
                pc = {t: python_control(a, b, c, d, omega, t, repeat) for t in (1, 2)}
                ne = {t: numpy_eig(a, b, c, omega, t, repeat) for t in (1, 2)}
                g_pc = np.moveaxis(pc[1][1], 2, 0)  # F x p x m
                peak = np.abs(g_pc).max(axis=0)
                err = (np.abs(g_rv - g_pc).max(axis=0) / peak).max()
                err_np = (np.abs(ne[1][1] - g_pc).max(axis=0) / peak).max()
                pc_best = min(pc[1][0], pc[2][0])
                ne_best = min(ne[1][0], ne[2][0])
                rv_best = min(sum(rv[1][:2]), sum(rv[2][:2]))
                rows.append(dict(n=n, nf=nf, path=rv[1][2],
                                 rv1=sum(rv[1][:2]), rv2=sum(rv[2][:2]), rv_prep=rv[1][0], rv_sweep=rv[1][1],
                                 pc1=pc[1][0], pc2=pc[2][0], ne1=ne[1][0], ne2=ne[2][0],
                                 speedup=pc_best / rv_best, vs_numpy=rv_best / ne_best,
                                 err=err, err_np=err_np))
                r = rows[-1]
                print(f"n={n} F={nf}: rotorvib {r['rv1']:.3f}/{r['rv2']:.3f} s ({r['path']}), "
                      f"python-control {r['pc1']:.3f}/{r['pc2']:.3f} s, numpy-eig {r['ne1']:.3f}/{r['ne2']:.3f} s, "
                      f"speed-up {r['speedup']:.1f}x, err vs python-control {err:.1e}", flush=True)
    lines = [
        "| n | ω | rotorvib path | rotorvib 1t / 2t (s) | prep / sweep 1t (s) | python-control 1t / 2t (s) | numpy eig 1t / 2t (s) | speed-up vs best python-control | rotorvib / best numpy | max error vs python-control (of channel peak) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['n']} | {r['nf']} | {r['path']} | {r['rv1']:.3f} / {r['rv2']:.3f} | {r['rv_prep']:.3f} / {r['rv_sweep']:.4f} | "
            f"{r['pc1']:.3f} / {r['pc2']:.3f} | {r['ne1']:.3f} / {r['ne2']:.3f} | {r['speedup']:.1f}× | {r['vs_numpy']:.2f}× | {r['err']:.1e} |"
        )
    table = "\n".join(lines)
    print(table)
    if out:
        with open(out, "w") as fh:
            fh.write(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
