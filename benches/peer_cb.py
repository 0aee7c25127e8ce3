#!/usr/bin/env python3
"""Peer benchmark of `rotorvib cb` (sparse Craig-Bampton) against scipy.

On the matrices written by `cargo run --release -p rotorvib-cms --example fuselage_mesh`
(k.mtx, m.mtx, km.op4, dofmap.csv, boundary.txt, nodes.csv), this script times

* scipy: `eigsh(K_ii, k=MODES, M=M_ii, sigma=0)` for the fixed-interface modes plus
  `splu(K_ii).solve(-K_ib)` for the constraint modes (the matrices already in memory: only the
  two computations are timed);
* rotorvib: the whole `rotorvib cb` process (reading the files, the reduction, the checks and
  writing every output), wall clock, and its peak resident memory (getrusage of the child);

then compares the fixed-interface frequencies. Each side runs REPEAT times; medians are quoted.

usage: peer_cb.py MESH_DIR [--modes 30] [--repeat 3] [--format mtx|op4]
                  [--rotorvib target/release/rotorvib]
"""

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy
import scipy.io
import scipy.sparse as sp
import scipy.sparse.linalg as spla


def read_dofs(mesh):
    dofs = []
    with open(os.path.join(mesh, "dofmap.csv")) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("grid"):
                continue
            g, c = line.split(",")
            dofs.append((int(g), int(c)))
    return dofs


def read_boundary(mesh):
    out = []
    with open(os.path.join(mesh, "boundary.txt")) as f:
        for line in f:
            if not line.strip():
                continue
            g, comps = line.split()
            out.extend((int(g), int(c)) for c in comps)
    return out


def scipy_cb(k, m, b_idx, i_idx, modes):
    kii = k[i_idx][:, i_idx].tocsc()
    mii = m[i_idx][:, i_idx].tocsc()
    kib = k[i_idx][:, b_idx].toarray()
    t0 = time.perf_counter()
    lam, _ = spla.eigsh(kii, k=modes, M=mii, sigma=0, which="LM")
    t1 = time.perf_counter()
    lu = spla.splu(kii)
    psi = -lu.solve(kib)
    t2 = time.perf_counter()
    assert psi.shape == kib.shape
    return np.sort(lam), t1 - t0, t2 - t1


def run_rotorvib(exe, mesh, fmt, modes, out):
    if fmt == "mtx":
        ka = ["--k", os.path.join(mesh, "k.mtx"), "--m", os.path.join(mesh, "m.mtx")]
    else:
        op4 = os.path.join(mesh, "km.op4")
        ka = ["--k", op4 + ":KAA", "--m", op4 + ":MAA"]
    cmd = [exe, "cb", *ka,
           "--dof-map", os.path.join(mesh, "dofmap.csv"),
           "--boundary", os.path.join(mesh, "boundary.txt"),
           "--nodes", os.path.join(mesh, "nodes.csv"),
           "--modes", str(modes), "--out", out]
    t0 = time.perf_counter()
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(p.pid, 0)
    t = time.perf_counter() - t0
    err = p.stderr.read().decode()
    if status != 0:
        sys.exit(f"rotorvib cb failed: {err}")
    freqs = []
    with open(os.path.join(out, "fixed_interface_freq.csv")) as f:
        next(f)
        for line in f:
            idx, fhz, _, kept = line.strip().split(",")
            if kept == "1":
                freqs.append(float(fhz))
    check = {}
    with open(os.path.join(out, "check.txt")) as f:
        for line in f:
            parts = line.split(None, 1)
            if len(parts) == 2:
                check[parts[0]] = parts[1].strip()
    return t, ru.ru_maxrss * 1024, np.array(freqs), check


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mesh")
    ap.add_argument("--modes", type=int, default=30)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--format", choices=["mtx", "op4"], default="mtx")
    ap.add_argument("--rotorvib", default="target/release/rotorvib")
    a = ap.parse_args()

    k = scipy.io.mmread(os.path.join(a.mesh, "k.mtx")).tocsr()
    m = scipy.io.mmread(os.path.join(a.mesh, "m.mtx")).tocsr()
    dofs = read_dofs(a.mesh)
    pos = {d: j for j, d in enumerate(dofs)}
    b_idx = np.array([pos[d] for d in read_boundary(a.mesh)])
    is_b = np.zeros(len(dofs), bool)
    is_b[b_idx] = True
    i_idx = np.nonzero(~is_b)[0]

    t_rv, rss, t_eig, t_lu = [], [], [], []
    lam = f_rv = check = None
    for _ in range(a.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t, r, f_rv, check = run_rotorvib(a.rotorvib, a.mesh, a.format, a.modes,
                                             os.path.join(tmp, "out"))
        t_rv.append(t)
        rss.append(r)
        lam, te, tl = scipy_cb(k, m, b_idx, i_idx, a.modes)
        t_eig.append(te)
        t_lu.append(tl)
    f_sp = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
    rel = float(np.max(np.abs(f_rv - f_sp) / f_sp))
    t_scipy = [e + l for e, l in zip(t_eig, t_lu)]
    res = {
        "n": k.shape[0],
        "nnz_k": int(k.nnz),
        "nnz_m": int(m.nnz),
        "n_boundary": int(len(b_idx)),
        "modes": a.modes,
        "format": a.format,
        "repeat": a.repeat,
        "rotorvib_s_median": statistics.median(t_rv),
        "rotorvib_peak_rss_mb": max(rss) / 2**20,
        "scipy_eigsh_s_median": statistics.median(t_eig),
        "scipy_splu_s_median": statistics.median(t_lu),
        "scipy_total_s_median": statistics.median(t_scipy),
        "ratio_rotorvib_over_scipy": statistics.median(t_rv) / statistics.median(t_scipy),
        "max_rel_freq_diff": rel,
        "nnz_factor": check.get("nnz_factor"),
        "lanczos_basis": check.get("lanczos_basis"),
        "sturm_count": check.get("sturm_count"),
        "scipy": scipy.__version__,
    }
    print(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
