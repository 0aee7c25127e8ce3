"""rotorvib.run writes the folder `rotorvib run` writes; load_scenario and check; Ctrl-C."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import rotorvib
from conftest import REPO

EXAMPLE = REPO / "scenarios" / "example-plant.toml"


def files(folder: Path) -> dict:
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_run_writes_the_cli_s_folder(cli, tmp_path):
    cli("run", EXAMPLE, "--out", tmp_path / "cli")
    res = rotorvib.run(EXAMPLE, out=tmp_path / "py")
    assert res.out == tmp_path / "py"
    mine, theirs = files(tmp_path / "py"), files(tmp_path / "cli")
    assert sorted(mine) == sorted(theirs)
    for name in theirs:
        if name == "summary.json":
            assert json.loads(mine[name]) == json.loads(theirs[name])
        else:
            # Tables, plots, UFF files, the manifest: byte for byte.
            assert mine[name] == theirs[name], name
    # The returned summary is the file's.
    assert res.summary == json.loads(mine["summary.json"])
    assert res.summary["scenario"] == rotorvib.load_scenario(EXAMPLE).name


def test_tables_are_the_csv_files(tmp_path):
    pd = pytest.importorskip("pandas")
    res = rotorvib.run(EXAMPLE, out=tmp_path / "r")
    csvs = sorted(p.name for p in (tmp_path / "r").glob("*.csv"))
    assert sorted(res.tables) == csvs and csvs
    for name, df in res.tables.items():
        assert isinstance(df, pd.DataFrame)
        ref = pd.read_csv(tmp_path / "r" / name, keep_default_na=False)
        assert list(df.columns) == list(ref.columns)
        assert len(df) == len(ref)
        for col in df.columns:
            if df[col].dtype in (np.float64, np.int64):
                # The CSV holds the shortest decimal that reads back to the same double.
                assert np.array_equal(df[col].to_numpy(), ref[col].to_numpy(dtype=df[col].dtype)), col
            else:
                assert [v or "" for v in df[col]] == [str(v) for v in ref[col]], col


def test_rerun_replaces_and_foreign_files_are_kept(tmp_path):
    out = tmp_path / "r"
    rotorvib.run(EXAMPLE, out=out)
    (out / "notes.txt").write_text("mine")
    rotorvib.run(EXAMPLE, out=out)
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "summary.json").is_file()


def test_default_folder_is_results_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    res = rotorvib.run(EXAMPLE)
    name = rotorvib.load_scenario(EXAMPLE).name
    assert res.out == Path("results") / name and (tmp_path / "results" / name / "summary.json").is_file()


def test_threads_do_not_change_the_numbers(tmp_path):
    one = rotorvib.run(EXAMPLE, out=tmp_path / "one", threads=1)
    two = rotorvib.run(EXAMPLE, out=tmp_path / "two", threads=2)
    assert one.summary == two.summary
    for name in one.tables:
        assert (tmp_path / "one" / name).read_bytes() == (tmp_path / "two" / name).read_bytes()


def test_load_scenario_and_check():
    sc = rotorvib.load_scenario(EXAMPLE)
    info = rotorvib.check(EXAMPLE)
    assert info["name"] == sc.name
    assert info["states"] == sc.plant.nstates == sc.plant.A.shape[0]
    assert info["load_cases"] == len(sc.load_cases) and info["sensors"] == len(sc.sensors)
    assert [a[0] for a in sc.analyses] and all(isinstance(a[1], str) for a in sc.analyses)
    rotor = sc.rotor
    assert rotor["nb_per_rev_hz"] == pytest.approx(rotor["blades"] * rotor["omega_rad_s"] / (2 * np.pi), rel=1e-15)
    for lc in sc.load_cases:
        assert set(lc["forces"]) <= set(sc.plant.inputs)
    for s in sc.sensors:
        assert s["channel"] in sc.plant.outputs


def msa_scenario(tmp_path: Path) -> Path:
    """The example plant with one MSA across the strut, no fixture, one harmonic analysis."""
    data = REPO / "scenarios" / "data" / "example-plant"
    text = (EXAMPLE).read_text()
    head = text[: text.index("[[devices]]")].replace('"data/example-plant/', f'"{data}/')
    body = textwrap.dedent(
        """
        [[devices]]
        name = "msa"
        preset = "msa"
        terminals = [{ motion = "gearbox.az", force = "hub.fz" }, { motion = "roof.az", force = "roof.fz" }]
        params = { beater_mass_kg = 5.0, spring_stiffness_n_per_m = 61590.0 }
        [[device_sets]]
        name = "msa"
        devices = ["msa"]
        [[analyses]]
        name = "h"
        kind = "harmonic"
        """
    )
    p = tmp_path / "msa.toml"
    p.write_text(head + body)
    return p


def test_harmonic_analysis_equals_the_loop_closed_in_python(tmp_path):
    """The nominal amplitudes are |G(jω) f|; with the MSA, the loop closed here from the plant's
    response and the device's K(ω): y = (I + G_yu K)⁻¹ G_yw w, z = G_zw w − G_zu K y, in
    displacements (an acceleration channel divided by (jω)²); J and PI from PerformanceIndex."""
    path = msa_scenario(tmp_path)
    sc = rotorvib.load_scenario(path)
    res = rotorvib.run(path, out=tmp_path / "r")
    (rec,) = res.summary["analyses"][0]["records"]
    plant = sc.plant
    (lc,) = sc.load_cases
    w = lc["omega_rad_s"]
    g = plant.frequency_response([w])[0]
    f = np.zeros(plant.ninputs, dtype=complex)
    for ch, v in lc["forces"].items():
        f[plant.inputs.index(ch)] = v
    msa = rotorvib.Device("msa", sc.devices[0]["params"], axis="z")
    k = msa.dynamic_stiffness(w)
    yo = [plant.outputs.index(c) for c in ("gearbox.az", "roof.az")]
    ui = [plant.inputs.index(c) for c in ("hub.fz", "roof.fz")]
    to_disp = 1.0 / (1j * w) ** 2
    g_yw = to_disp * (g[yo] @ f)
    g_yu = to_disp * g[np.ix_(yo, ui)]
    y = np.linalg.solve(np.eye(2) + g_yu @ k, g_yw)
    z = g @ f - g[:, ui] @ (k @ y)
    sensors = [plant.outputs.index(s["channel"]) for s in sc.sensors]
    for s, i in zip(rec["sensors"], sensors):
        assert s["nominal"] == pytest.approx(abs((g @ f)[i]), rel=1e-9)
        assert s["with_devices"] == pytest.approx(abs(z[i]), rel=1e-9)
    weights = [s["weight"] for s in sc.sensors]
    index = rotorvib.PerformanceIndex(weights, (g @ f)[sensors])
    v = index.evaluate(z[sensors])
    assert v["j0"] == pytest.approx(rec["j0"], rel=1e-9)
    assert v["j"] == pytest.approx(rec["j"], rel=1e-9)
    assert v["pi_percent"] == pytest.approx(rec["pi_percent"], rel=1e-7, abs=1e-9)
    assert msa.added_mass_kg == pytest.approx(rec["added_mass_kg"])


INTERRUPT = REPO / "tests" / "data" / "interrupt"

# The child tells the test where the run is through the progress callback, which the run waits
# for: "computing" as the long analysis starts (it then takes minutes), "writing" once the
# temporary result folder exists (the writer then waits in the callback, reading standard input,
# until the interrupt comes). After KeyboardInterrupt it reports the CPU time the process used in
# the following second: a run whose computation went on in the background would use about one.
CHILD = textwrap.dedent(
    """
    import sys, time, rotorvib

    def progress(stage, name, index, count):
        if stage == "analysis" and name == sys.argv[3]:
            print("computing", flush=True)
        elif stage == "writing" and sys.argv[3] == "(writing)":
            print("writing", flush=True)
            sys.stdin.readline()

    try:
        rotorvib.run(sys.argv[1], out=sys.argv[2], threads=1, progress=progress)
        print("finished", flush=True)
    except KeyboardInterrupt:
        t = time.process_time()
        time.sleep(1.0)
        print(f"interrupted {time.process_time() - t:.3f}", flush=True)
    """
)


@pytest.mark.parametrize(
    "scenario, phase",
    [("long-compute.toml", "robust"), ("large-output.toml", "(writing)")],
)
def test_ctrl_c_is_keyboard_interrupt_and_keeps_the_previous_results(tmp_path, scenario, phase):
    out = tmp_path / "results"
    rotorvib.run(INTERRUPT / "base.toml", out=out)
    before = files(out)
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(INTERRUPT / scenario), str(out), phase],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        marker = child.stdout.readline().strip()
        assert marker == ("writing" if phase == "(writing)" else "computing"), marker + child.stderr.read()
        if phase == "(writing)":
            assert any(p.name.startswith(".results.rotorvib-tmp") for p in tmp_path.iterdir())
        child.send_signal(signal.SIGINT)
        stdout, stderr = child.communicate(timeout=120)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait()
    assert child.returncode == 0, stderr
    word, _, cpu = stdout.strip().partition(" ")
    assert word == "interrupted", stdout + stderr
    # Nothing computes after the exception: the analysis in flight stopped (a robust tuning
    # would run for minutes more on its thread).
    assert float(cpu) < 0.5, f"{cpu} s of CPU in the second after KeyboardInterrupt"
    assert files(out) == before, "the previous results are kept byte for byte"
    strays = [p.name for p in tmp_path.iterdir() if p.name != "results"]
    assert strays == [], strays


def test_an_exception_of_the_progress_callback_stops_the_run(tmp_path):
    """The callback's exception is raised as it is, after the run stopped; nothing is written,
    and the next run computes (the cancellation is cleared)."""
    seen = []

    def progress(stage, name, index, count):
        seen.append((stage, name, index, count))
        if name == "robust":
            raise ValueError("enough")

    t0 = time.monotonic()
    with pytest.raises(ValueError, match="enough"):
        rotorvib.run(INTERRUPT / "long-compute.toml", out=tmp_path / "r", threads=1, progress=progress)
    assert time.monotonic() - t0 < 60
    assert seen == [("analysis", "nb-response", 0, 2), ("analysis", "robust", 1, 2)]
    assert not (tmp_path / "r").exists() and list(tmp_path.iterdir()) == []
    seen.clear()
    res = rotorvib.run(INTERRUPT / "base.toml", out=tmp_path / "r", progress=lambda *a: seen.append(a))
    assert [s[0] for s in seen][-1] == "writing" and seen[-1][1] == str(tmp_path / "r")
    assert [s[1] for s in seen[:-1]] == [a["name"] for a in res.summary["analyses"]]
