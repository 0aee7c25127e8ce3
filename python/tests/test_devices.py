"""Devices from Python: K(ω) of the presets against their closed forms; the preset list; J."""

from __future__ import annotations

import numpy as np
import pytest

import rotorvib


def msa_closed_form(w, m, k, c=0.0):
    """end1 –(k, c)– m –(k, c)– end2: K = D_tt − D_ti D_ii⁻¹ D_it."""
    kc = k + 1j * w * c
    d = 2 * kc - w * w * m
    off = -kc * kc / d
    return np.array([[kc + off, off], [off, kc + off]])


def test_msa_dynamic_stiffness_is_the_condensed_network():
    m, k, c = 5.0, 61590.0, 12.0
    dev = rotorvib.Device("msa", {"beater_mass_kg": m, "spring_stiffness_n_per_m": k, "spring_damping_n_s_per_m": c}, axis="strut1")
    assert dev.terminals == ["end1", "end2"]
    assert dev.role == "treatment" and dev.added_mass_kg == m
    omega = np.array([0.0, 10.0, 2 * np.pi * 25.0, 400.0])
    ks = dev.dynamic_stiffness(omega)
    assert ks.shape == (4, 2, 2) and ks.dtype == np.complex128
    for i, w in enumerate(omega):
        assert np.allclose(ks[i], msa_closed_form(w, m, k, c), rtol=1e-12, atol=0)
        assert np.array_equal(dev.dynamic_stiffness(float(w)), ks[i])
    # A static MSA is the two springs in series: k/2 across the strut.
    assert np.allclose(ks[0], [[k / 2, -k / 2], [-k / 2, k / 2]], rtol=1e-14)


def test_undamped_msa_beater_resonance_and_high_frequency_limit():
    # At the beater's resonance √(2k/m) with both ends held, D_ii = 0: K does not exist. Far
    # above it the beater stands still and each end sees its spring alone: K → k I.
    m, k = 2.0, 1.0e5
    dev = rotorvib.Device("msa", {"beater_mass_kg": m, "spring_stiffness_n_per_m": k})
    with pytest.raises(rotorvib.DeviceError):
        dev.dynamic_stiffness(np.sqrt(2 * k / m))
    w = 1.0e5
    kk = dev.dynamic_stiffness(w)
    assert np.allclose(kk, k * np.eye(2), rtol=1e-5, atol=1.0)
    assert np.allclose(kk, msa_closed_form(w, m, k), rtol=1e-12)


def test_set_parameter_changes_k_and_bounds_are_kept():
    dev = rotorvib.Device("msa", {"beater_mass_kg": 5.0, "spring_stiffness_n_per_m": 6e4})
    dev.set_parameter("spring_stiffness_n_per_m", 8e4)
    assert np.allclose(dev.dynamic_stiffness(30.0), msa_closed_form(30.0, 5.0, 8e4), rtol=1e-12)
    params = {p["name"]: p for p in dev.parameters()}
    assert params["spring_stiffness_n_per_m"]["value"] == 8e4
    assert params["spring_stiffness_n_per_m"]["unit"] == "N/m"
    with pytest.raises(rotorvib.DeviceError):
        dev.set_parameter("spring_stiffness_n_per_m", -1.0)
    assert {p["name"]: p["value"] for p in dev.parameters()}["spring_stiffness_n_per_m"] == 8e4


def test_presets_list_the_registry():
    by_name = {p["name"]: p for p in rotorvib.presets()}
    assert {"msa", "davi", "tma", "wan-schimmels"} <= set(by_name)
    msa = by_name["msa"]
    assert msa["terminals"] == ["end1", "end2"] and not msa["periodic"]
    units = {q["name"]: q["unit"] for q in msa["parameters"]}
    assert units["beater_mass_kg"] == "kg" and units["spring_stiffness_n_per_m"] == "N/m"
    assert by_name["wan-schimmels"]["role"] == "fixture"


def test_an_occupant_is_a_fixture_with_a_static_mass():
    dev = rotorvib.Device("wan-schimmels", {})
    assert dev.role == "fixture"
    # At ω → 0 a seated body moves rigidly with the seat: K → −ω² M_total.
    w = 1e-3
    k = dev.dynamic_stiffness(w)
    total = -k[0, 0].real / (w * w)
    assert 40.0 < total < 120.0, total


def test_performance_index_closed_form():
    # J = Σ w|y|², J0 of the nominal, PI = (J/J0 − 1)·100; a parameter cost weight·(g/ref)².
    w = np.array([1.0, 4.0])
    y0 = np.array([2.0 + 0j, 1.0j])
    pi = rotorvib.PerformanceIndex(w, y0, parameter_costs=[("msa.beater_mass_kg", 0.1, 5.0)])
    assert pi.j0 == 1 * 4 + 4 * 1
    v = pi.evaluate(np.array([1.0, 0.5j]), g=[5.0])
    assert v["sensor_part"] == 1 + 4 * 0.25 and v["parameter_part"] == pytest.approx(0.1)
    assert v["pi_percent"] == pytest.approx((2.1 / 8 - 1) * 100, rel=1e-14)
    # Two load cases weighted 0.25 and 0.75.
    pi2 = rotorvib.PerformanceIndex(w, np.array([y0, 2 * y0]), case_weights=[0.25, 0.75])
    assert pi2.ncases == 2 and pi2.j0 == pytest.approx(0.25 * 8 + 0.75 * 32)
    # A full Hermitian W equals the diagonal one when it is diagonal.
    full = rotorvib.PerformanceIndex(np.diag(w).astype(complex), y0)
    assert full.j0 == pi.j0
