"""StateSpace: the frequency response equals the CLI's to the last bit, closed forms, poles,
interconnections, the python-control bridge."""

from __future__ import annotations

import numpy as np
import pytest

import rotorvib
from conftest import write_mtx


def modal_plant(n_modes: int, m: int, p: int, seed: int):
    """A lightly damped structural plant in 2×2 modal blocks (the modal kernel's input)."""
    rng = np.random.default_rng(seed)
    n = 2 * n_modes
    a = np.zeros((n, n))
    for k in range(n_modes):
        w = 2 * np.pi * (2.0 + 3.0 * k + rng.uniform(0, 1))
        z = rng.uniform(0.005, 0.05)
        a[2 * k : 2 * k + 2, 2 * k : 2 * k + 2] = [[0.0, 1.0], [-w * w, -2 * z * w]]
    b = rng.standard_normal((n, m))
    c = rng.standard_normal((p, n))
    d = rng.standard_normal((p, m)) * 0.1
    return a, b, c, d


def dense_plant(n: int, m: int, p: int, seed: int):
    """A modal plant hidden behind a random similarity transform: a dense A."""
    a, b, c, d = modal_plant(n // 2, m, p, seed)
    rng = np.random.default_rng(seed + 1)
    t = rng.standard_normal((n, n)) + n * np.eye(n)
    ti = np.linalg.inv(t)
    return t @ a @ ti, t @ b, c @ ti, d


def rigid_plant():
    """Two masses on a spring, free-free: a rigid-body Jordan block at 0 (the Hessenberg or
    block-diagonal path)."""
    m1, m2, k, c = 2.0, 3.0, 4.0e3, 2.0
    mm = np.diag([m1, m2])
    kk = np.array([[k, -k], [-k, k]])
    cc = np.array([[c, -c], [-c, c]])
    mi = np.linalg.inv(mm)
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-mi @ kk, -mi @ cc]])
    b = np.vstack([np.zeros((2, 2)), mi])
    cmat = np.hstack([-mi @ kk, -mi @ cc])  # accelerations
    d = mi
    return a, b, cmat, d


def cli_frf(cli, tmp_path, a, b, c, d, path="auto", freq="0.5,40,301", log=True):
    files = [write_mtx(tmp_path / f"{n}.mtx", x) for n, x in zip("ABCD", (a, b, c, d))]
    out = tmp_path / "frf.npy"
    args = ["frf", "--a", files[0], "--b", files[1], "--c", files[2], "--d", files[3]]
    args += ["--freq-hz", freq, "--path", path, "--format", "npy", "--out", out]
    if log:
        args.append("--log")
    cli(*args)
    return np.load(out), np.load(tmp_path / "frf.omega_rad_s.npy")


def same_bits(x: np.ndarray, y: np.ndarray) -> bool:
    return x.shape == y.shape and x.dtype == y.dtype and np.array_equal(
        x.view(np.uint64), y.view(np.uint64)
    )


@pytest.mark.parametrize(
    "plant, path",
    [
        (modal_plant(12, 3, 4, 1), "auto"),
        (dense_plant(24, 2, 3, 2), "auto"),
        (dense_plant(24, 2, 3, 3), "hessenberg"),
        (dense_plant(16, 2, 2, 4), "dense-lu"),
        (rigid_plant(), "auto"),
    ],
    ids=["modal", "eigen", "hessenberg", "dense-lu", "rigid-body"],
)
def test_frequency_response_is_the_cli_s_to_the_last_bit(cli, tmp_path, plant, path):
    a, b, c, d = plant
    g_cli, omega = cli_frf(cli, tmp_path, a, b, c, d, path=path)
    sys = rotorvib.StateSpace(a, b, c, d)
    g = sys.frequency_response(omega, path=path)
    assert g.shape == (len(omega), c.shape[0], b.shape[1])
    assert g.dtype == np.complex128
    assert same_bits(g, g_cli), f"max difference {np.max(np.abs(g - g_cli))}"


def test_frequency_response_matches_the_resolvent():
    """G(jω) = C (jωI − A)⁻¹ B + D by numpy's own solve, to rounding."""
    a, b, c, d = dense_plant(10, 2, 3, 7)
    omega = np.linspace(1.0, 100.0, 37)
    g = rotorvib.StateSpace(a, b, c, d).frequency_response(omega)
    for k, w in enumerate(omega):
        ref = c @ np.linalg.solve(1j * w * np.eye(10) - a, b) + d
        assert np.allclose(g[k], ref, rtol=1e-9, atol=1e-12 * np.abs(ref).max())


def test_first_order_lag_closed_form():
    sys = rotorvib.StateSpace([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    omega = np.array([0.0, 0.5, 1.0, 10.0])
    g = sys.frequency_response(omega)[:, 0, 0]
    assert np.allclose(g, 1.0 / (1j * omega + 1.0), rtol=1e-15, atol=0)


def test_frequency_on_a_pole_is_an_error_naming_it():
    sys = rotorvib.StateSpace([[0.0, 1.0], [-100.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    with pytest.raises(rotorvib.FrequencyError) as e:
        sys.frequency_response([5.0, 10.0])
    assert e.value.omega_rad_s == 10.0
    assert "10 rad/s" in str(e.value) and "pole" in str(e.value)
    assert isinstance(e.value, ValueError)


def test_poles_of_a_damped_oscillator():
    # ẍ + 0.4ẋ + 4x = u: λ = −0.2 ± j√3.96
    sys = rotorvib.StateSpace([[0.0, 1.0], [-4.0, -0.4]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    p = np.sort_complex(sys.poles())
    assert np.allclose(p, [-0.2 - 1j * np.sqrt(3.96), -0.2 + 1j * np.sqrt(3.96)], atol=1e-12)


def test_unit_feedback_moves_the_pole():
    # 1/(s+1) with unit negative feedback is 1/(s+2); positive feedback 1/s.
    g = rotorvib.StateSpace([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    assert g.feedback().A[0, 0] == -2.0
    assert rotorvib.feedback(g, 1, sign=1).A[0, 0] == 0.0
    k = rotorvib.StateSpace([[-5.0]], [[1.0]], [[3.0]], [[0.0]])
    cl = g.feedback(k)
    w = np.array([0.3, 2.0, 7.0])
    s = 1j * w
    ref = (1 / (s + 1)) / (1 + (1 / (s + 1)) * (3 / (s + 5)))
    assert np.allclose(cl.frequency_response(w)[:, 0, 0], ref, rtol=1e-12)


def test_series_and_append_are_products_and_blocks_of_the_responses():
    a1, b1, c1, d1 = dense_plant(6, 2, 3, 11)
    a2, b2, c2, d2 = dense_plant(4, 3, 2, 12)
    g1 = rotorvib.StateSpace(a1, b1, c1, d1)
    g2 = rotorvib.StateSpace(a2, b2, c2, d2, inputs=["v1", "v2", "v3"], outputs=["z1", "z2"])
    w = np.array([0.7, 3.0, 25.0])
    h1, h2 = g1.frequency_response(w), g2.frequency_response(w)
    ser = rotorvib.series(g1, g2)
    assert ser.inputs == g1.inputs and ser.outputs == g2.outputs
    assert np.allclose(ser.frequency_response(w), h2 @ h1, rtol=1e-9)
    app = rotorvib.append(g1, g2)
    assert app.inputs == ["u1", "u2", "v1", "v2", "v3"]
    h = app.frequency_response(w)
    assert np.allclose(h[:, :3, :2], h1, rtol=1e-12) and np.allclose(h[:, 3:, 2:], h2, rtol=1e-12)
    assert np.all(h[:, :3, 2:] == 0) and np.all(h[:, 3:, :2] == 0)


def test_channels_and_quantities():
    sys = rotorvib.StateSpace(
        [[-1.0]], [[1.0]], [[1.0]], None, inputs=[("hub.fz", "force")], outputs=[("seat.az", "acceleration")]
    )
    assert sys.inputs == ["hub.fz"] and sys.outputs == ["seat.az"]
    assert sys.input_quantities == ["force"] and sys.output_quantities == ["acceleration"]
    assert sys.D.shape == (1, 1) and sys.D[0, 0] == 0.0
    assert sys.select(["seat.az"], ["hub.fz"]).nstates == 1


def test_python_control_round_trip():
    control = pytest.importorskip("control")
    a, b, c, d = dense_plant(6, 2, 2, 21)
    sys = rotorvib.StateSpace(a, b, c, d, inputs=["f1", "f2"], outputs=["a1", "a2"])
    csys = sys.to_control()
    assert list(csys.input_labels) == ["f1", "f2"] and list(csys.output_labels) == ["a1", "a2"]
    w = np.array([1.0, 10.0, 50.0])
    resp = csys.frequency_response(w)
    # python-control's (p, m, F) against rotorvib's (F, p, m): the same system, two solvers.
    g = sys.frequency_response(w)
    assert np.allclose(np.moveaxis(np.asarray(resp.complex), -1, 0), g, rtol=1e-8)
    back = rotorvib.StateSpace.from_control(csys)
    assert back.inputs == ["f1", "f2"]
    assert np.array_equal(back.A, a) and np.array_equal(back.D, d)
    with pytest.raises(rotorvib.StateSpaceError, match="discrete"):
        rotorvib.StateSpace.from_control(control.ss(0.5, 1, 1, 0, dt=0.1))
