"""Every class of bad input is a Python exception of its own class, carrying its place."""

from __future__ import annotations

import numpy as np
import pytest

import rotorvib
from conftest import REPO

MALFORMED = REPO / "tests" / "data" / "malformed"


# (case folder, exception attribute line, col of the first problem, text the message holds)
SCENARIO_CASES = [
    # TOML syntax and unknown keys: parsing stops at the first, with line and column.
    ("unknown-key", 6, 1, "unknown field `blade_count`"),
    ("unterminated-string", 22, 17, "invalid basic string"),
    # Values of the scenario itself.
    ("one-blade", 4, 10, "rotor.blades is 1: a rotor has 2 to 64 blades"),
    ("unknown-load-channel", 23, 23, "no plant input named 'hub.fx'"),
    ("nan-amplitude", 23, 45, "amplitude must be finite and non-negative, got NaN"),
    ("device-unknown-channel", 30, 25, "no plant output named 'seat.ax'"),
    ("negative-mass", 31, 22, "params.mass_kg is -20: it must be positive"),
    # Matrix files: the scenario's key, and the matrix file with its own line.
    ("mm-nan", 9, 5, "mm-nan/B.mtx: line 9: non-finite value `NaN`"),
    ("mm-truncated", 8, 5, "mm-truncated/A.mtx: line 51: file ends after 47 of 100 entries"),
    ("mm-missing", 9, 5, "nothere.mtx"),
    ("op4-ascii-nan", None, None, "op4-ascii-nan/plant.op4: line 5, matrix `KAA`: non-finite value `NaN`"),
    # A structure file: the scenario's key and the structure file's own place.
    ("structure-plant-unknown-node", 8, 13, "structure.toml:13:21: bushing 2 refers to node 3"),
]


@pytest.mark.parametrize("case, line, col, needle", SCENARIO_CASES, ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenarios_raise_scenario_error_with_place(tmp_path, case, line, col, needle):
    path = MALFORMED / case / "scenario.toml"
    for call in (rotorvib.load_scenario, rotorvib.check, lambda p: rotorvib.run(p, out=tmp_path / "out")):
        with pytest.raises(rotorvib.ScenarioError) as e:
            call(path)
        err = e.value
        assert isinstance(err, ValueError) and isinstance(err, rotorvib.RotorvibError)
        assert needle in str(err), str(err)
        assert err.file == str(path)
        assert err.problems and all(len(p) == 4 for p in err.problems)
        if line is not None:
            assert (err.line, err.col) == (line, col), str(err)
            assert f"scenario.toml:{line}:{col}:" in str(err)
    assert not (tmp_path / "out").exists(), "a failed run leaves nothing behind"


def test_every_validation_problem_is_reported_with_its_place(tmp_path):
    text = (MALFORMED / "unknown-load-channel" / "scenario.toml").read_text()
    text = text.replace("rpm = 300.0", "rpm = -3.0")
    bad = tmp_path / "two.toml"
    # The plant's matrices are found from the copy's folder.
    bad.write_text(text.replace('"../plant/', f'"{MALFORMED}/plant/'))
    with pytest.raises(rotorvib.ScenarioError) as e:
        rotorvib.check(bad)
    msgs = [p[3] for p in e.value.problems]
    assert len(msgs) == 2, msgs
    assert any("rotor.rpm" in m for m in msgs) and any("hub.fx" in m for m in msgs)
    assert all(p[1] is not None and p[2] is not None for p in e.value.problems)


def test_unreadable_scenario_names_the_file(tmp_path):
    missing = tmp_path / "nothere.toml"
    with pytest.raises(rotorvib.ScenarioError) as e:
        rotorvib.load_scenario(missing)
    assert str(missing) in str(e.value) and e.value.file == str(missing)


@pytest.mark.parametrize(
    "matrix, value, row, col",
    [("A", np.nan, 2, 1), ("B", np.inf, 1, 1), ("C", -np.inf, 1, 2), ("D", np.nan, 1, 1)],
)
def test_non_finite_entries_name_matrix_row_and_column(matrix, value, row, col):
    mats = {"A": np.array([[-1.0, 0.0], [0.0, -2.0]]), "B": np.ones((2, 1)), "C": np.ones((1, 2)), "D": np.zeros((1, 1))}
    mats[matrix][row - 1, col - 1] = value
    with pytest.raises(rotorvib.StateSpaceError) as e:
        rotorvib.StateSpace(mats["A"], mats["B"], mats["C"], mats["D"])
    assert (e.value.matrix, e.value.row, e.value.col) == (matrix, row, col)
    assert f"matrix {matrix}" in str(e.value) and f"row {row}, column {col}" in str(e.value)


def test_shapes_and_channels():
    with pytest.raises(rotorvib.StateSpaceError) as e:
        rotorvib.StateSpace(np.zeros((2, 3)), np.zeros((2, 1)), np.zeros((1, 2)))
    assert e.value.matrix == "A" and "expected square" in str(e.value)
    with pytest.raises(rotorvib.StateSpaceError) as e:
        rotorvib.StateSpace(-np.eye(2), np.zeros((3, 1)), np.zeros((1, 2)))
    assert e.value.matrix == "B"
    with pytest.raises(rotorvib.StateSpaceError, match="not a 2-D array"):
        rotorvib.StateSpace([1.0, 2.0], np.zeros((2, 1)), np.zeros((1, 2)))
    with pytest.raises(rotorvib.StateSpaceError, match="used twice"):
        rotorvib.StateSpace(-np.eye(2), np.ones((2, 2)), np.ones((1, 2)), inputs=["f", "f"])
    with pytest.raises(rotorvib.StateSpaceError, match="not a quantity"):
        rotorvib.StateSpace(-np.eye(1), np.ones((1, 1)), np.ones((1, 1)), inputs=[("f", "speed")])
    g = rotorvib.StateSpace(-np.eye(2), np.ones((2, 2)), np.ones((3, 2)))
    with pytest.raises(rotorvib.StateSpaceError, match="series"):
        g.series(g)


def test_ill_posed_feedback_is_a_frequency_error():
    g = rotorvib.StateSpace([[-1.0]], [[1.0]], [[1.0]], [[1.0]])
    with pytest.raises(rotorvib.FrequencyError, match="ill-posed"):
        g.feedback(1.0, sign=1)  # I − D₂D₁ = 0


def test_device_errors():
    with pytest.raises(rotorvib.DeviceError, match="no device preset named 'msb'"):
        rotorvib.Device("msb", {"beater_mass_kg": 1.0})
    with pytest.raises(rotorvib.DeviceError, match="params.spring_stiffness_n_per_m"):
        rotorvib.Device("msa", {"beater_mass_kg": 1.0}, axis="strut1")
    with pytest.raises(rotorvib.DeviceError, match="beater_mass_kg is -1, it must not be negative"):
        rotorvib.Device("msa", {"beater_mass_kg": -1.0, "spring_stiffness_n_per_m": 1e5}, axis="strut1")
    with pytest.raises(rotorvib.DeviceError, match="no parameter 'mass'"):
        rotorvib.Device("msa", {"mass": 1.0, "spring_stiffness_n_per_m": 1e5})
    with pytest.raises(rotorvib.DeviceError, match="not finite|finite"):
        rotorvib.Device("msa", {"beater_mass_kg": 1.0, "spring_stiffness_n_per_m": 1e5}).dynamic_stiffness(np.nan)


def test_objective_errors():
    with pytest.raises(rotorvib.ObjectiveError):
        rotorvib.PerformanceIndex([1.0, -1.0], [1.0, 1.0])
    pi = rotorvib.PerformanceIndex([1.0, 1.0], [1.0, 1.0])
    with pytest.raises(rotorvib.ObjectiveError, match="expected 2"):
        pi.evaluate([1.0, 2.0, 3.0])
    with pytest.raises(rotorvib.ObjectiveError):
        rotorvib.PerformanceIndex([1.0], [0.0])  # J0 = 0


def test_a_failing_analysis_is_a_run_error(tmp_path):
    # A sweep through the undamped oscillator's pole: the run stops naming the frequency.
    path = REPO / "tests" / "data" / "edge" / "undamped-sweep.toml"
    with pytest.raises(rotorvib.RunError) as e:
        rotorvib.run(path, out=tmp_path / "out")
    assert "pole" in str(e.value) and "undamped-sweep.toml" in str(e.value)
    assert isinstance(e.value, RuntimeError)
    assert not (tmp_path / "out").exists()


def test_a_foreign_folder_is_refused(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    with pytest.raises(rotorvib.ResultFolderError) as e:
        rotorvib.run(REPO / "scenarios" / "example-plant.toml", out=out)
    assert isinstance(e.value, OSError)
    assert "is not a rotorvib result folder" in str(e.value) and str(out) in str(e.value)
    assert (out / "notes.txt").read_text() == "keep me" and len(list(out.iterdir())) == 1
