"""Writes the MAT-file fixtures of crates/io/tests/mat.rs with scipy.io.savemat, and the values
they hold as Matrix Market files (scipy.io.mmwrite, 17 digits) for the Rust test to compare with.

    cd crates/io/tests/data/mat && python3 make_fixtures.py

Outputs (committed next to this script):
  plant_v6.mat, plant_v7.mat        A, B, C, D of a 4-state plant, uncompressed / compressed
  kinds_v6.mat, kinds_v7.mat        every supported class plus struct, char and cell variables
  kinds_v6_be.mat, kinds_v7_be.mat  the same files byte-swapped by hand to big-endian ('MI')
  oned_row.mat, oned_column.mat     a 1-D array saved with oned_as='row' / 'column'
  nd.mat                            a 3-D array (must be refused, naming it) next to a 2-D one
  nan.mat                           a variable with NaN next to a clean one
  bigint.mat                        an int64 beyond 2**53 (not exact in f64: refused)
  ref_<name>.mtx                    the values of each numeric variable (float64, exact)
The big-endian files are checked here with scipy.io.loadmat before they are written.

matlab/ holds MAT-files written by MATLAB itself (5.3 to 8 on Solaris, big-endian, and Linux;
v4, v6, v7 compressed and v7.3) and a few deliberately broken ones, copied from scipy's own test
data (scipy/io/matlab/tests/data, BSD-3-Clause, (c) the SciPy developers), with
matlab/ref_<file>_<variable>.mtx holding what scipy.io.loadmat reads from each numeric variable.
"""

import os
import shutil

import struct
import zlib

import numpy as np
import scipy.io
import scipy.sparse as sp


def plant():
    # Two masses m1 = 2 kg, m2 = 1 kg, springs k1 = 400, k2 = 100 N/m, dampers 1.2, 0.3 N s/m:
    # state x = [q1, q2, q1', q2'], inputs f1, f2, outputs q1, q2, q2''.
    m = np.diag([2.0, 1.0])
    k = np.array([[500.0, -100.0], [-100.0, 100.0]])
    c = np.array([[1.5, -0.3], [-0.3, 0.3]])
    mi = np.linalg.inv(m)
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-mi @ k, -mi @ c]])
    b = np.vstack([np.zeros((2, 2)), mi])
    cc = np.vstack([np.hstack([np.eye(2), np.zeros((2, 2))]), a[3:4, :]])
    d = np.vstack([np.zeros((2, 2)), b[3:4, :]])
    return {"A": a, "B": b, "C": cc, "D": d}


def kinds():
    rng = np.random.default_rng(20261213)
    dbl = rng.standard_normal((3, 5)) * 10.0 ** rng.integers(-200, 200, (3, 5))
    dbl[1, 2] = -0.0
    dbl[2, 4] = 5e-324  # the smallest subnormal
    sgl = (rng.standard_normal((4, 2)) * 1e3).astype(np.float32)
    i32 = np.array([[-(2**31), 2**31 - 1, 0], [7, -8, 9]], dtype=np.int32)
    i16 = np.array([[-32768, 32767]], dtype=np.int16)
    u8 = np.array([[0, 255], [17, 3]], dtype=np.uint8)
    i64 = np.array([[2**53, -(2**53)], [3, 4]], dtype=np.int64)
    u64 = np.array([[2**53, 12345]], dtype=np.uint64)
    cplx = rng.standard_normal((2, 3)) + 1j * rng.standard_normal((2, 3))
    cplx[0, 1] = 2.5  # a purely real entry inside a complex matrix
    logic = np.array([[True, False, True], [False, False, True]])
    spr = sp.random(6, 7, density=0.3, random_state=5, format="csc") * 1e2
    spr[5, 6] = -3.25
    spc = (sp.random(5, 4, density=0.4, random_state=6, format="csc")
           + 1j * sp.random(5, 4, density=0.4, random_state=8, format="csc")).tocsc()
    empty = np.zeros((0, 3))
    return {
        "dbl": dbl, "sgl": sgl, "i32": i32, "i16": i16, "u8": u8, "i64": i64, "u64": u64,
        "cplx": cplx, "logic": logic, "spr": spr, "spc": spc, "empty": empty,
    }


def not_numeric():
    cell = np.empty((1, 2), dtype=object)
    cell[0, 0] = np.eye(2)
    cell[0, 1] = "text"
    return {
        "notes": "rotor plant, 5 blades",
        "meta": {"blades": 5.0, "name": "generic", "omega": np.array([[31.4159]])},
        "cellv": cell,
    }


# ----- byte swapping an uncompressed scipy file to big-endian, element by element -----

WIDTH = {1: 1, 2: 1, 3: 2, 4: 2, 5: 4, 6: 4, 7: 4, 9: 8, 12: 8, 13: 8, 16: 1, 17: 2, 18: 4}


def swap_values(ty, data):
    w = WIDTH[ty]
    if w == 1:
        return data
    return b"".join(data[i:i + w][::-1] for i in range(0, len(data), w))


def swap_elements(buf):
    """Swaps a run of sub-elements (tags, numeric data, nested miMATRIX)."""
    out = bytearray()
    pos = 0
    while pos < len(buf):
        (w0,) = struct.unpack("<I", buf[pos:pos + 4])
        if w0 >> 16:
            ty, n = w0 & 0xFFFF, w0 >> 16
            out += struct.pack(">HH", n, ty)  # the big-endian u32 (n << 16 | ty)
            out += swap_values(ty, buf[pos + 4:pos + 4 + n]) + buf[pos + 4 + n:pos + 8]
            pos += 8
            continue
        ty, n = w0, struct.unpack("<I", buf[pos + 4:pos + 8])[0]
        data = buf[pos + 8:pos + 8 + n]
        padded = (n + 7) // 8 * 8
        out += struct.pack(">II", ty, n)
        if ty == 14:
            out += swap_matrix(data)
        else:
            out += swap_values(ty, data)
        out += buf[pos + 8 + n:pos + 8 + padded]
        pos += 8 + padded
    return bytes(out)


def swap_matrix(data):
    # Array flags are two u32 words: swapping them as miUINT32 data keeps class and flags.
    return swap_elements(data)


def to_big_endian(le, compress):
    assert le[126:128] == b"IM"
    out = bytearray(le[:124]) + struct.pack(">H", 0x0100) + b"MI"
    pos = 128
    while pos < len(le):
        ty, n = struct.unpack("<II", le[pos:pos + 8])
        assert ty == 14
        elem = struct.pack(">II", 14, n) + swap_matrix(le[pos + 8:pos + 8 + n])
        if compress:
            z = zlib.compress(elem)
            out += struct.pack(">II", 15, len(z)) + z
        else:
            out += elem
        pos += 8 + n
    return bytes(out)


def same(a, b):
    if sp.issparse(a):
        a = a.toarray()
    if sp.issparse(b):
        b = b.toarray()
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and np.array_equal(a, b)


MATLAB_FILES = [
    # MATLAB-written, numeric: big-endian v6 (Solaris, MATLAB 6.1) and compressed v7 (7.4).
    "testdouble_6.1_SOL2.mat", "testdouble_7.4_GLNX86.mat",
    "testcomplex_6.1_SOL2.mat", "testcomplex_7.4_GLNX86.mat",
    "testmatrix_6.1_SOL2.mat", "testmatrix_7.4_GLNX86.mat",
    "testsparse_6.1_SOL2.mat", "testsparse_7.4_GLNX86.mat",
    "testsparsecomplex_6.1_SOL2.mat", "testsparsecomplex_7.4_GLNX86.mat",
    "testsparsefloat_7.4_GLNX86.mat", "testmulti_7.4_GLNX86.mat",
    "testbool_8_WIN64.mat", "logical_sparse.mat", "miuint32_for_miint32.mat",
    # MATLAB-written, not numeric.
    "teststruct_7.4_GLNX86.mat", "testobject_7.4_GLNX86.mat", "testfunc_7.4_GLNX86.mat",
    "parabola.mat", "teststring_6.1_SOL2.mat", "testcell_7.4_GLNX86.mat",
    # Refused.
    "testhdf5_7.4_GLNX86.mat", "test3dmatrix_7.4_GLNX86.mat", "testdouble_4.2c_SOL2.mat",
    "corrupted_zlib_checksum.mat", "bad_miuint32.mat",
]


def matlab_files():
    src = os.path.join(os.path.dirname(scipy.io.matlab.__file__), "tests", "data")
    os.makedirs("matlab", exist_ok=True)
    for f in MATLAB_FILES:
        shutil.copyfile(os.path.join(src, f), os.path.join("matlab", f))
        if "_4.2c_" in f:
            continue  # a v4 file: scipy reads it, rotorvib-io refuses it
        try:
            got = scipy.io.loadmat(os.path.join("matlab", f))
        except Exception:
            continue  # the refused ones; scipy refuses them too (v7.3 needs h5py)
        for name, v in got.items():
            if name.startswith("__"):
                continue
            if sp.issparse(v):
                ref = v.astype(np.complex128 if np.iscomplexobj(v.data) else np.float64)
            elif isinstance(v, np.ndarray) and v.dtype.kind in "biufc" and v.ndim == 2:
                ref = v.astype(np.complex128 if v.dtype.kind == "c" else np.float64)
            else:
                continue
            base = f[:-4]
            scipy.io.mmwrite(os.path.join("matlab", f"ref_{base}_{name}.mtx"), ref, precision=17)


def main():
    p = plant()
    scipy.io.savemat("plant_v6.mat", p, do_compression=False)
    scipy.io.savemat("plant_v7.mat", p, do_compression=True)
    for name, m in p.items():
        scipy.io.mmwrite(f"ref_{name}.mtx", m, precision=17)

    k = kinds()
    allvars = dict(k)
    allvars.update(not_numeric())
    scipy.io.savemat("kinds_v6.mat", allvars, do_compression=False)
    scipy.io.savemat("kinds_v7.mat", allvars, do_compression=True)
    for name, m in k.items():
        if sp.issparse(m):
            ref = m
        else:
            ref = np.asarray(m)
            ref = ref.astype(np.complex128 if np.iscomplexobj(ref) else np.float64)
        if name == "empty":
            continue  # Matrix Market has no way to say 0 rows in array form for mmread tools
        scipy.io.mmwrite(f"ref_{name}.mtx", ref, precision=17)

    le = open("kinds_v6.mat", "rb").read()
    orig = scipy.io.loadmat("kinds_v6.mat")
    for tag, compress in (("v6", False), ("v7", True)):
        be = to_big_endian(le, compress)
        fname = f"kinds_{tag}_be.mat"
        open(fname, "wb").write(be)
        back = scipy.io.loadmat(fname)
        for name in k:
            assert same(back[name], orig[name]), (fname, name)
        assert back["notes"][0] == orig["notes"][0]

    vec = np.array([1.5, -2.0, 3.25, 0.0, 1e-300])
    scipy.io.savemat("oned_row.mat", {"v": vec}, oned_as="row")
    scipy.io.savemat("oned_column.mat", {"v": vec}, oned_as="column", do_compression=True)
    scipy.io.mmwrite("ref_v.mtx", vec.reshape(-1, 1), precision=17)

    scipy.io.savemat("nd.mat", {"ok": np.eye(2), "cube": np.arange(24.0).reshape(2, 3, 4)})
    scipy.io.savemat("nan.mat", {"clean": np.eye(2), "gap": np.array([[1.0, np.nan]])})
    scipy.io.savemat("bigint.mat", {"big": np.array([[2**53 + 1]], dtype=np.int64)})
    matlab_files()
    print("fixtures written")


if __name__ == "__main__":
    main()
