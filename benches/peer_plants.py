#!/usr/bin/env python3
"""Whole-process frequency response on plants as real exports look: `rotorvib frf` (process wall
time: file reading, preparation, sweep and CSV or .npy output included) against python-control
(slycot TB05AD) and a numpy eig + matrix-product sweep (file reading excluded for the peers), in
one run. Plants come from `cargo run --release --example synth_plant` (rotorvib_ss::synth), so
every tool reads the same numbers. Accuracy is measured against an extended-precision reference
at 12 frequencies: a complex LU solve refined three times with residuals in numpy longdouble
(80-bit extended precision on x86). The error of a channel is relative to its peak over those
frequencies; channels that are identically zero by the plant's structure (an input and an output
on unconnected parts of a free-free model: the reference is an exact 0 there) have no peak and
are reported apart, as the largest magnitude a tool returns there relative to the largest peak of
the channel's row and column.

Needs numpy, scipy, control, slycot, threadpoolctl and a release build with the example.
Usage: python3 benches/peer_plants.py [--kinds second-order,mck-free] [--sizes 1000]
                                      [--freqs 1000] [--repeat 2] [--peer-threads 1,2]
                                      [--big-freqs-sizes 1000] [--peers control,numpy]
                                      [--baseline BINARY] [--out FILE]
(--freqs counts above 1000 run only at the sizes of --big-freqs-sizes: python-control's cost
grows with n^2 per frequency. --peers numpy leaves python-control out, for the sizes where it
takes many minutes; its columns then read "-". --baseline times a second `rotorvib` binary, for
example the build before a change, on the same files right after the first one, CSV output.)
Every row also prints where rotorvib's process spent its time: reading the files, each stage of
the preparation, the sweep and the writing, as `rotorvib frf` reports them.
`benches/peer_frf.py --table` runs this script with the plant kinds and sizes of the peer table.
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
    """C (jwI - A)^-1 B + D: a double-precision LU of jwI - A, refined three times with the
    solution carried and the residual computed in longdouble (real and imaginary parts apart)."""
    n = a.shape[0]
    lu = scipy.linalg.lu_factor(1j * w * np.eye(n) - a)
    x = scipy.linalg.lu_solve(lu, b.astype(complex))
    al, bl, wl = a.astype(np.longdouble), b.astype(np.longdouble), np.longdouble(w)
    xr, xi = x.real.astype(np.longdouble), x.imag.astype(np.longdouble)
    for _ in range(3):
        rr = bl + wl * xi + al.dot(xr)
        ri = -wl * xr + al.dot(xi)
        dx = scipy.linalg.lu_solve(lu, rr.astype(float) + 1j * ri.astype(float))
        xr, xi = xr + dx.real.astype(np.longdouble), xi + dx.imag.astype(np.longdouble)
    cl = c.astype(np.longdouble)
    return (cl.dot(xr) + d).astype(float) + 1j * cl.dot(xi).astype(float)


def accuracy(g, ref):
    """(largest error relative to each channel's peak (at least 1e-6 of its row's and column's
    peaks) on the channels with a response, largest
    magnitude on the structurally zero channels relative to their row's and column's peaks)."""
    peak = np.abs(ref).max(axis=0)
    near = np.maximum(peak.max(axis=1)[:, None], peak.max(axis=0)[None, :])
    zero = peak == 0
    live = np.abs(g - ref) / np.maximum(np.maximum(peak, 1e-6 * near), 1e-300)
    live = float(live[:, ~zero].max()) if (~zero).any() else 0.0
    noise = float((np.abs(g[:, zero]) / np.maximum(near[zero], 1e-300)).max()) if zero.any() else 0.0
    return live, noise


def timed(fn, repeat):
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), out


def stage_times(stdout):
    """rotorvib's own account of its time, seconds: reading, the preparation's stages, sweep,
    writing (from the `time:` lines `rotorvib frf` prints)."""
    ms = lambda key, text: float(text.split(key + " ")[1].split(" ms")[0]) / 1e3
    out = {"reading": ms("reading", stdout)} if "reading " in stdout else {}
    for line in stdout.splitlines():
        if line.strip().startswith("preparation: "):
            for part in line.strip()[len("preparation: "):].split(", "):
                name, value = part.rsplit(" ", 2)[0], part.rsplit(" ", 2)[1]
                out[name] = out.get(name, 0.0) + float(value) / 1e3
    out["sweep"] = ms("sweep", stdout)
    out["writing"] = ms("writing", stdout)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--kinds", default="second-order,mck-free")
    ap.add_argument("--sizes", default="1000")
    ap.add_argument("--freqs", default="1000")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--peer-threads", default="1,2")
    ap.add_argument("--big-freqs-sizes", default="1000")
    ap.add_argument("--peers", default="control,numpy")
    ap.add_argument("--baseline", default=None)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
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
                    if nf > 1000 and n not in map(int, args.big_freqs_sizes.split(",")):
                        continue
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
                    stages = stage_times(stdout)
                    base = None
                    if args.baseline:
                        bcmd = [args.baseline] + cmd[1:]
                        bcmd[bcmd.index("--format") + 1] = "csv"
                        bcmd[bcmd.index("--out") + 1] = os.path.join(tmp, "frf.csv")
                        base, _ = timed(lambda: subprocess.run(bcmd, check=True, capture_output=True, text=True), args.repeat)
                    g = np.load(os.path.join(tmp, "frf.npy"))
                    path = stdout.split("path: ")[1].split(",")[0]
                    check = stdout.split("check error ")[1].split(" ")[0] if "check error" in stdout.split("path: ")[1].split("\n")[0] else "-"
                    prep = float(stdout.split("preparation ")[1].split(" ms")[0]) / 1e3
                    threads = list(map(int, args.peer_threads.split(",")))
                    peers = args.peers.split(",")
                    pc, g_pc = {}, None
                    for th in (threads if "control" in peers else []):
                        with threadpool_limits(limits=th):
                            pc[th], g_pc = timed(lambda: control.ss(a, b, c, dd).frequency_response(omega, squeeze=False).fresp, args.repeat)
                    ne, g_ne = {}, None
                    for th in (threads if "numpy" in peers else []):
                        with threadpool_limits(limits=th):
                            def eig_sweep():
                                lam, v = np.linalg.eig(a)
                                res_ = ((c @ v).T[:, :, None] * np.linalg.solve(v, b)[:, None, :]).reshape(n, -1)
                                return ((1.0 / (1j * omega[:, None] - lam[None, :])) @ res_).reshape(nf, c.shape[0], b.shape[1]) + dd
                            ne[th], g_ne = timed(eig_sweep, args.repeat)
                    g_pc = np.moveaxis(g_pc, 2, 0) if g_pc is not None else None
                    idx = np.unique(np.linspace(0, nf - 1, 12).astype(int))
                    ref = np.array([ext_reference(a, b, c, dd, omega[k]) for k in idx])
                    acc = [accuracy(G[idx], ref) if G is not None else (float("nan"), float("nan")) for G in (g, g_pc, g_ne)]
                    nan = float("nan")
                    pcb = min(pc.values()) if pc else nan
                    neb = min(ne.values()) if ne else nan
                    fmt_t = lambda d: " / ".join(f"{d[t]:.3f}" for t in threads) if d else "–"
                    rows.append((kind, n, nf, path, check, prep, res["csv"], res["npy"], fmt_t(pc), fmt_t(ne),
                                 pcb / res["csv"], res["csv"] / neb, res["npy"] / neb, acc, stages, base))
                    print(rows[-1], flush=True)
    th = " / ".join(f"{t}t" for t in map(int, args.peer_threads.split(",")))
    lines = [f"| plant | n | ω | rotorvib path (check error) | rotorvib preparation (s) | rotorvib process, CSV / npy (s) | python-control {th} (s) | numpy eig {th} (s) | speed-up vs best python-control (CSV) | rotorvib CSV / npy vs best numpy | error vs extended precision, channels with a response: rotorvib / python-control / numpy | structurally zero channels, largest magnitude: rotorvib / python-control / numpy |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    e = lambda x: "–" if x != x else f"{x:.1e}"
    for r in rows:
        acc = r[13]
        zero = " / ".join(e(a[1]) for a in acc) if any(a[1] > 0 for a in acc) or "free" in r[0] else "–"
        ratio = lambda x, unit: "–" if x != x else f"{x:{unit}}×"
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} ({r[4]}) | {r[5]:.2f} | {r[6]:.3f} / {r[7]:.3f} | {r[8]} | {r[9]} | {ratio(r[10], '.1f')} | {ratio(r[11], '.2f')} / {ratio(r[12], '.2f')} | {e(acc[0][0])} / {e(acc[1][0])} / {e(acc[2][0])} | {zero} |")
    lines += ["", "Where rotorvib's process spent its time (s; last `.npy` run, as `rotorvib frf` reports it):", ""]
    names = []
    for r in rows:
        names += [k for k in r[14] if k not in names]
    lines += ["| plant | n | ω | " + " | ".join(names) + " |", "|---|---|---|" + "---|" * len(names)]
    for r in rows:
        lines.append(f"| {r[0]} | {r[1]} | {r[2]} | " + " | ".join(f"{r[14][k]:.3f}" if k in r[14] else "–" for k in names) + " |")
    if args.baseline:
        lines += ["", f"Baseline binary `{args.baseline}` against this build, whole process with CSV output, same run:", "",
                  "| plant | n | ω | baseline (s) | this build (s) | this / baseline |", "|---|---|---|---|---|---|"]
        for r in rows:
            lines.append(f"| {r[0]} | {r[1]} | {r[2]} | {r[15]:.3f} | {r[6]:.3f} | {r[6] / r[15]:.2f} |")
    print("\n".join(lines))
    if args.out:
        open(args.out, "w").write("\n".join(lines) + "\n")


if __name__ == "__main__":
    sys.exit(main())
