#!/usr/bin/env python3
"""Whole-process frequency response on plants as real exports look: `rotorvib frf` (process wall
time: file reading, preparation, sweep and CSV or .npy output included) against python-control
(slycot TB05AD) and a numpy eig + matrix-product sweep (file reading excluded for the peers), in
one run. Plants come from `cargo run --release --example synth_plant` (rotorvib_ss::synth), so
every tool reads the same numbers. Accuracy is measured against an extended-precision reference
at 12 frequencies: a complex LU solve refined twice with residuals in numpy longdouble.

Needs numpy, scipy, control, slycot, threadpoolctl and a release build with the example.
Usage: python3 benches/peer_plants.py [--kinds second-order,mck-free] [--sizes 1000]
                                      [--freqs 1000] [--repeat 2] [--out FILE]
Benchmark with OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE unset in this command only.
"""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy.io
import scipy.linalg

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")


def load(d):
    r = lambda n: np.asarray(scipy.io.mmread(os.path.join(d, n + ".mtx")).todense() if hasattr(scipy.io.mmread(os.path.join(d, n + ".mtx")), "todense") else scipy.io.mmread(os.path.join(d, n + ".mtx")), dtype=float)
    return r("A"), r("B"), r("C"), r("D")


def ext_reference(a, b, c, d, w):
    n = a.shape[0]
    m_ = 1j * w * np.eye(n) - a
    lu = scipy.linalg.lu_factor(m_)
    x = scipy.linalg.lu_solve(lu, b.astype(complex))
    al = a.astype(np.longdouble)
    bl = b.astype(np.longdouble)
    for _ in range(2):
        xl = x.real.astype(np.longdouble) + 1j * x.imag.astype(np.longdouble)
        r = bl - (1j * np.longdouble(w) * xl - al.dot(xl))
        x = x + scipy.linalg.lu_solve(lu, r.astype(complex))
        x_l = x
    xl = x_l.real.astype(np.longdouble) + 1j * x_l.imag.astype(np.longdouble)
    return (c.astype(np.longdouble).dot(xl) + d).astype(complex)


def timed(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--kinds", default="second-order,mck-free")
    ap.add_argument("--sizes", default="1000")
    ap.add_argument("--freqs", default="1000")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    import control
    from threadpoolctl import threadpool_limits
    exe = os.path.join(ROOT, "target", "release", "rotorvib")
    synth = os.path.join(ROOT, "target", "release", "examples", "synth_plant")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in args.kinds.split(","):
            for n in map(int, args.sizes.split(",")):
                d = os.path.join(tmp, f"{kind}-{n}")
                subprocess.run([synth, kind, str(n), d], check=True)
                a, b, c, dd = load(d)
                for nf in map(int, args.freqs.split(",")):
                    omega = 2 * np.pi * np.geomspace(0.5, 150.0, nf)
                    wfile = os.path.join(tmp, f"w{nf}.txt")
                    np.savetxt(wfile, omega, fmt="%.17g")
                    res = {}
                    for fmt in ("csv", "npy"):
                        out = os.path.join(tmp, "frf." + fmt)
                        cmd = [exe, "frf", "--a", d + "/A.mtx", "--b", d + "/B.mtx", "--c", d + "/C.mtx",
                               "--d", d + "/D.mtx", "--omega-file", wfile, "--threads", "2", "--format", fmt, "--out", out]
                        t, p = timed(lambda: subprocess.run(cmd, check=True, capture_output=True, text=True), args.repeat)
                        res[fmt] = t
                        stdout = p.stdout
                    g = np.load(os.path.join(tmp, "frf.npy"))
                    path = stdout.split("path: ")[1].split(",")[0]
                    check = stdout.split("check error ")[1].split(" ")[0] if "check error" in stdout.split("path: ")[1].split("\n")[0] else "-"
                    pc = {}
                    for th in (1, 2):
                        with threadpool_limits(limits=th):
                            pc[th], g_pc = timed(lambda: control.ss(a, b, c, dd).frequency_response(omega, squeeze=False).fresp, args.repeat)
                    ne = {}
                    for th in (1, 2):
                        with threadpool_limits(limits=th):
                            def eig_sweep():
                                lam, v = np.linalg.eig(a)
                                res_ = ((c @ v).T[:, :, None] * np.linalg.solve(v, b)[:, None, :]).reshape(n, -1)
                                return ((1.0 / (1j * omega[:, None] - lam[None, :])) @ res_).reshape(nf, c.shape[0], b.shape[1]) + dd
                            ne[th], g_ne = timed(eig_sweep, args.repeat)
                    g_pc = np.moveaxis(g_pc, 2, 0)
                    idx = np.unique(np.linspace(0, nf - 1, 12).astype(int))
                    ref = np.array([ext_reference(a, b, c, dd, omega[k]) for k in idx])
                    peak = np.maximum(np.abs(ref).max(axis=0), 1e-6 * np.maximum(np.abs(ref).max(axis=(0, 2))[:, None], np.abs(ref).max(axis=(0, 1))[None, :]))
                    err = lambda G: float((np.abs(G[idx] - ref) / peak).max())
                    pcb, neb = min(pc.values()), min(ne.values())
                    rows.append((kind, n, nf, path, check, res["csv"], res["npy"], pc[1], pc[2], ne[1], ne[2],
                                 pcb / res["csv"], res["csv"] / neb, err(g), err(g_pc), err(g_ne)))
                    print(rows[-1], flush=True)
    lines = ["| plant | n | ω | rotorvib path (check error) | rotorvib process, CSV / npy (s) | python-control 1t / 2t (s) | numpy eig 1t / 2t (s) | speed-up vs best python-control (CSV) | rotorvib CSV / best numpy | error vs extended precision: rotorvib / python-control / numpy (of channel peak) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} ({r[4]}) | {r[5]:.3f} / {r[6]:.3f} | {r[7]:.3f} / {r[8]:.3f} | {r[9]:.3f} / {r[10]:.3f} | {r[11]:.1f}× | {r[12]:.2f}× | {r[13]:.1e} / {r[14]:.1e} / {r[15]:.1e} |")
    print("\n".join(lines))
    if args.out:
        open(args.out, "w").write("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
