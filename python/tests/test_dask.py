"""Studies on a Dask LocalCluster of two worker processes: the folder equals the local run's and
the CLI's; the scenario's files travel as bytes; the workers' build is checked."""

from __future__ import annotations

import json
import types

import pytest

import rotorvib
import rotorvib._dask as rdask
from conftest import REPO

distributed = pytest.importorskip("distributed")

STUDY = REPO / "tests" / "data" / "scenarios" / "study.toml"


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as c:
        yield c


def files(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def same_folders(a, b):
    fa, fb = files(a), files(b)
    assert sorted(fa) == sorted(fb)
    for name in fa:
        if name == "summary.json":
            assert json.loads(fa[name]) == json.loads(fb[name])
        else:
            assert fa[name] == fb[name], name


def test_cluster_study_equals_the_local_run_and_the_cli(cli, tmp_path, client):
    studies = [n for n, kind in rotorvib.load_scenario(STUDY).analyses if kind == "study"]
    assert len(studies) >= 2
    client.run(rdask.reset_counts)
    local = rotorvib.run(STUDY, out=tmp_path / "local")
    dist = rotorvib.run(STUDY, out=tmp_path / "dask", client=client, chunk_size=3)
    cli("run", STUDY, "--out", tmp_path / "cli")
    same_folders(tmp_path / "local", tmp_path / "dask")
    same_folders(tmp_path / "cli", tmp_path / "dask")
    assert dist.summary == local.summary
    for name, table in local.tables.items():
        assert table.equals(dist.tables[name]), name
    # Every chunk of every study ran on a worker, and both workers took part.
    samples = {a["name"]: a["study"]["samples"] for a in dist.summary["analyses"] if a["kind"] == "study"}
    chunks = sum(-(-n // 3) for n in samples.values())
    counts = client.run(rdask.task_count)
    assert sum(counts.values()) == chunks, counts
    assert sum(1 for c in counts.values() if c > 0) == 2, counts


def test_chunking_does_not_change_the_rows(tmp_path, client):
    a = rotorvib.run(STUDY, out=tmp_path / "a", client=client, chunk_size=1)
    b = rotorvib.run(STUDY, out=tmp_path / "b", client=client)
    same_folders(tmp_path / "a", tmp_path / "b")
    assert a.summary == b.summary


def test_the_bundle_holds_the_scenario_and_its_files():
    rel, bundle = rotorvib._rotorvib.scenario_bundle(str(STUDY))
    names = [n for n, _ in bundle]
    assert rel == "study.toml" and names[0] == rel
    assert "structures/two_mass_study.toml" in names
    # A scenario whose matrices lie three folders up keeps that layout under a common root.
    rel, bundle = rotorvib._rotorvib.scenario_bundle(str(REPO / "tests" / "data" / "interrupt" / "base.toml"))
    names = {n for n, _ in bundle}
    assert rel == "tests/data/interrupt/base.toml"
    assert {"scenarios/data/example-plant/A.mtx", "tests/data/interrupt/inputs.csv"} <= names
    assert dict(bundle)["scenarios/data/example-plant/A.mtx"] == (REPO / "scenarios/data/example-plant/A.mtx").read_bytes()


def test_a_worker_of_another_build_is_refused(client, monkeypatch):
    bundle = rdask._bundle(STUDY)
    with pytest.raises(rotorvib.VersionMismatchError, match="rotorvib 0.0.0"):
        rdask.worker_rows(bundle, "tolerances", 0, 1, "rotorvib 0.0.0 (x86_64 linux)")
    # The client sees its workers' build before it submits anything.
    fake = types.SimpleNamespace(BUILD_ID="rotorvib 0.0.0 (x86_64 linux)", SIMD=rotorvib.SIMD)
    monkeypatch.setattr(rdask, "_rotorvib", fake)
    with pytest.raises(rotorvib.VersionMismatchError, match="these workers run another build"):
        rdask._check_workers(client)
