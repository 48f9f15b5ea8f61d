"""Issue 24 §3: examples/python/dask_batch.py maps the Python API over a manifest on a Dask
distributed cluster — here a LocalCluster of two worker processes, with the four-DOF bench
trial three ways and one broken row. Each good trial's joint loads must equal, value for
value, what the `kinecon process` binary writes for the same inputs (a different entry
point: the CLI's argument parsing, files and writers), and the broken row is recorded with
its message while the others finish."""

import csv
import math
import os
import sys

import pytest

from conftest import BENCH, FOUR_DOF_MODEL, REPO, read_csv, run_cli

EXAMPLES = REPO / "examples" / "python"


@pytest.fixture(scope="module")
def client():
    # the workers import dask_batch (run_trial is pickled by reference) from the examples
    os.environ["PYTHONPATH"] = os.pathsep.join(
        [str(EXAMPLES)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    )
    sys.path.insert(0, str(EXAMPLES))
    from distributed import Client, LocalCluster

    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, Client(cluster) as c:
        yield c


def test_a_manifest_runs_on_two_workers_as_the_cli_runs_each_trial(tmp_path, client):
    import dask_batch

    manifest = tmp_path / "trials.csv"
    manifest.write_text(
        "name,model,markers,forces,cutoff_hz,sequence\n"
        f"default,{FOUR_DOF_MODEL},{BENCH / 'markers_noisy_3mm.trc'},{BENCH / 'external_forces.mot'},,\n"
        f"butter6,{FOUR_DOF_MODEL},{BENCH / 'markers_noisy_3mm.trc'},{BENCH / 'external_forces.mot'},6,\n"
        f"pts,{FOUR_DOF_MODEL},{BENCH / 'markers_noisy_3mm.trc'},{BENCH / 'external_forces.mot'},,project_then_smooth\n"
        f"broken,{FOUR_DOF_MODEL},{tmp_path / 'missing.trc'},,,\n"
    )
    out = tmp_path / "out"
    results = dask_batch.run(manifest, out, client)
    status = {r["name"]: r["status"] for r in results}
    assert status == {"default": "ok", "butter6": "ok", "pts": "ok", "broken": "failed"}
    broken = next(r for r in results if r["name"] == "broken")
    assert "missing.trc" in broken["message"] and "line 5" in broken["message"]
    with open(out / "summary.csv", newline="") as f:
        summary = list(csv.DictReader(f))
    assert [r["name"] for r in summary] == ["default", "butter6", "pts", "broken"]
    for r in summary[:3]:
        assert r["frames"] == r["dynamics_solved"] == "201", r  # the bench's 201 frames
    # each good trial against the CLI binary on the same inputs and options
    for name, extra in [
        ("default", []),
        ("butter6", ["--cutoff-hz", "6"]),
        ("pts", ["--sequence", "project_then_smooth"]),
    ]:
        cli_out = tmp_path / f"cli_{name}"
        run_cli(
            "process", "--quiet", "--no-plots",
            "--model", FOUR_DOF_MODEL,
            "--markers", BENCH / "markers_noisy_3mm.trc",
            "--forces", BENCH / "external_forces.mot",
            *extra,
            "--out", cli_out,
        )
        h1, rows1 = read_csv(out / name / "joint_loads.csv")
        h2, rows2 = read_csv(cli_out / "joint_loads.csv")
        assert h1 == h2, name
        assert len(rows1) == len(rows2) == int(next(r for r in summary if r["name"] == name)["frames"])
        for a, b in zip(rows1, rows2):
            for x, y in zip(a, b):
                assert (math.isnan(x) and math.isnan(y)) or x == y, name
