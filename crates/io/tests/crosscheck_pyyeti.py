"""Cross-check of rotorvib-io's OP4 reader and writer against pyyeti (and its Matrix Market
files against scipy).

    python3 crosscheck_pyyeti.py write DIR   # pyyeti writes py_*.op4, scipy writes NAME.mtx
    python3 crosscheck_pyyeti.py read DIR    # pyyeti reads rs_*.op4, compares with NAME.mtx
    python3 crosscheck_pyyeti.py uff DIR     # pyuff (if installed) reads rs_frf.uff, compares with rs_frf.csv

Run by tests/crosscheck.rs when ROTORVIB_PYTHON_CROSSCHECK=1. Needs `pip install pyyeti scipy`.
Values stay within 1e-30..1e30: pyyeti's ASCII writer cannot fit three-digit exponents in its
E23.16 fields.
"""

import os
import sys

import numpy as np
import scipy.io
import scipy.sparse as sp
from pyyeti.nastran import op4


def matrices():
    rng = np.random.default_rng(20261213)

    def vals(shape):
        return rng.standard_normal(shape) * 10.0 ** rng.integers(-30, 30, shape)

    real = vals((7, 5))
    real[2:4, 1] = 0.0  # a gap inside a column
    real[:, 3] = 0.0  # an empty column
    cplx = vals((4, 6)) + 1j * vals((4, 6))
    cplx[1, :] = 0.0
    cplx[:, 0] = 0.0
    b = vals((6, 6))
    sym = np.tril(b) + np.tril(b, -1).T
    sprs = sp.random(40, 30, density=0.05, random_state=7, format="coo") * 1e3
    return {"real": real, "cplx": cplx, "sym": sym, "sprs": sprs}


def py_files():
    # (file, binary, endian, sparse)
    return [
        ("py_ascii_dense.op4", False, "=", "dense"),
        ("py_ascii_nonbigmat.op4", False, "=", "nonbigmat"),
        ("py_ascii_bigmat.op4", False, "=", "bigmat"),
        ("py_bin_le_dense.op4", True, "<", "dense"),
        ("py_bin_be_nonbigmat.op4", True, ">", "nonbigmat"),
        ("py_bin_be_bigmat.op4", True, ">", "bigmat"),
        ("py_bin_le_auto.op4", True, "<", "auto"),
    ]


def write(d):
    mats = matrices()
    for name, m in mats.items():
        scipy.io.mmwrite(os.path.join(d, name + ".mtx"), m, precision=17)
    names = list(mats)
    for fname, binary, endian, sparse in py_files():
        op4.write(
            os.path.join(d, fname),
            names,
            [mats[n] for n in names],
            binary=binary,
            endian=endian,
            sparse=sparse,
        )
    print("wrote", len(py_files()), "pyyeti files to", d)


def read(d):
    failures = 0
    files = sorted(f for f in os.listdir(d) if f.startswith("rs_") and f.endswith(".op4"))
    if not files:
        print("no rs_*.op4 files in", d)
        return 1
    for f in files:
        dct = op4.read(os.path.join(d, f), sparse=False)
        for name, m in dct.items():
            ref = scipy.io.mmread(os.path.join(d, name + ".mtx"))
            if sp.issparse(ref):
                ref = ref.toarray()
            if m.shape != ref.shape or not np.array_equal(m, ref):
                failures += 1
                print(f"MISMATCH {f}:{name}: shape {m.shape} vs {ref.shape}")
        print(f"pyyeti read {f}: {sorted(dct)}")
    return 1 if failures else 0


def uff(d):
    try:
        import pyuff
    except ImportError:
        print("pyuff not installed: UFF-58 cross-check skipped")
        return 0
    sets = pyuff.UFF(os.path.join(d, "rs_frf.uff")).read_sets()
    if isinstance(sets, dict):
        sets = [sets]
    ref = np.loadtxt(os.path.join(d, "rs_frf.csv"), delimiter=",", skiprows=1)
    failures = 0
    for k, s in enumerate(sets):
        rows = ref[ref[:, 0] == k]
        f, h = rows[:, 1], rows[:, 2] + 1j * rows[:, 3]
        ok = (
            s["type"] == 58
            and s["func_type"] == 4
            and s["ord_data_type"] == 6
            and s["rsp_node"] == 7 + k
            and s["rsp_dir"] == 3
            and s["ref_node"] == 100
            and s["ref_dir"] == -3
            and s["abscissa_spec_data_type"] == 18
            and s["ordinate_spec_data_type"] == 12
            and s["orddenom_spec_data_type"] == 13
            and len(s["x"]) == len(f)
            and np.max(np.abs(s["x"] - f) / f) <= 5e-6
            and np.max(np.abs(s["data"] - h) / np.abs(h)) < 1e-12
        )
        print(f"pyuff read record {k + 1}: {len(s['x'])} points, {'ok' if ok else 'MISMATCH'}")
        failures += not ok
    if len(sets) != int(ref[:, 0].max()) + 1:
        print("MISMATCH: number of records")
        failures += 1
    return 1 if failures else 0


if __name__ == "__main__":
    mode, d = sys.argv[1], sys.argv[2]
    if mode == "write":
        write(d)
    elif mode == "read":
        sys.exit(read(d))
    elif mode == "uff":
        sys.exit(uff(d))
    else:
        sys.exit(f"unknown mode {mode!r}")
