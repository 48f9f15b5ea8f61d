"""The four-DOF benchmark (σ = 3 mm markers, tip force) from Python: the joint loads
against the bench's truth (an independent engine) within the accuracy the Rust tests hold
the defaults to (crates/pipeline/tests/downstream.rs: interior torques ≤ 0.07 N·m RMS,
reaction forces ≤ 0.28 N RMS, mean over the joints), and the results equal to the files
`kinecon process` writes for the same inputs, to the last digit printed."""

import math

import numpy as np
import pytest

import kinecon
from conftest import BENCH, FOUR_DOF_MODEL, read_csv, read_trc, run_cli

MARKERS = BENCH / "markers_noisy_3mm.trc"
FORCES = BENCH / "external_forces.mot"


@pytest.fixture(scope="module")
def model():
    return kinecon.Model.from_file(FOUR_DOF_MODEL)


def test_read_trc_gives_the_files_positions_in_metres():
    m = kinecon.read_trc(MARKERS)
    units, labels, frames = read_trc(MARKERS)
    assert (units, m.units) == ("mm", "mm")
    assert m.labels == labels
    assert m.positions.shape == (201, 13, 3)
    assert m.rate_hz == 100.0 and m.n_frames == 201 and m.first_frame == 1
    np.testing.assert_allclose(m.positions, np.array(frames) / 1000.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.time[:3], [0.0, 0.01, 0.02])
    assert m.platforms == [] and m.platform_time is None


def rms(v):
    return math.sqrt(sum(x * x for x in v) / len(v))


def test_joint_loads_match_the_bench_truth(model):
    r = kinecon.process(model, kinecon.read_trc(MARKERS), forces=FORCES)
    header, truth = read_csv(BENCH / "truth_loads.csv")
    col = {h: [row[j] for row in truth] for j, h in enumerate(header)}
    loads = r.joint_loads
    trim = round(0.1 * 100.0)
    frames = range(trim, min(len(loads), len(truth)) - trim)
    assert len(frames) == 181
    tau, force = [], []
    for joint in model.joints:
        te = [loads[f"{joint}_tau"][k] - col[f"{joint}_tau"][k] for k in frames]
        fe = [
            math.sqrt(sum((loads[f"{joint}_F{c}"][k] - col[f"{joint}_F{c}"][k]) ** 2 for c in "xyz"))
            for k in frames
        ]
        tau.append(rms(te))
        force.append(rms(fe))
    tau_mean, force_mean = sum(tau) / len(tau), sum(force) / len(force)
    print(f"interior RMS: torques {tau_mean:.4f} N·m, forces {force_mean:.4f} N")
    assert tau_mean <= 0.07, tau
    assert force_mean <= 0.28, force
    assert r.report["dynamics_solved"] == 201
    assert r.joint_angles is None and r.anatomical_reason


def assert_same_as_file(table, path):
    """Every value of `table` equal to the CSV's (shortest round-trip decimals: exact)."""
    header, rows = read_csv(path)
    assert table.columns == header
    ours = table.values
    theirs = np.array(rows)
    assert ours.shape == theirs.shape
    same = (ours == theirs) | (np.isnan(ours) & np.isnan(theirs))
    bad = np.argwhere(~same)
    assert bad.size == 0, f"{path.name}: {len(bad)} values differ, first at row/column {bad[0]}: {ours[tuple(bad[0])]!r} vs {theirs[tuple(bad[0])]!r}"


@pytest.mark.parametrize(
    "keywords,options",
    [
        ({}, []),
        ({"cutoff_hz": 6, "order": 4, "metric": "mass"}, ["--cutoff-hz", "6", "--order", "4", "--metric", "mass"]),
        ({"sequence": "project_then_smooth", "max_gap_frames": 5}, ["--sequence", "project_then_smooth", "--max-gap-frames", "5"]),
    ],
)
def test_results_equal_the_cli_files(model, tmp_path, keywords, options):
    out = tmp_path / "out"
    run_cli("process", "--quiet", "--no-plots", "--model", FOUR_DOF_MODEL, "--markers", MARKERS,
            "--forces", FORCES, *options, "--out", out)
    r = kinecon.process(model, MARKERS, FORCES, **keywords)
    assert_same_as_file(r.kinematics, out / "kinematics.csv")
    assert_same_as_file(r.joint_loads, out / "joint_loads.csv")
    assert_same_as_file(r.filtered_only.kinematics, out / "filtered_only" / "kinematics.csv")
    assert_same_as_file(r.filtered_only.joint_loads, out / "filtered_only" / "joint_loads.csv")
    assert_same_as_file(r.status, out / "frames.csv")
    import json

    report = json.loads((out / "report.json").read_text())
    assert r.settings == report["settings"]
    assert r.settings_origin == report["settings_origin"]
    for k, v in report["summary"].items():
        assert r.report[k] == v, k


def test_to_pandas(model):
    import pandas as pd  # run_tests.sh installs it
    r = kinecon.process(model, MARKERS, FORCES)
    df = r.joint_loads.to_pandas()
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == r.joint_loads.columns
    np.testing.assert_array_equal(df["J1_tau"].to_numpy(), r.joint_loads["J1_tau"])
    assert set(r.to_pandas()) == set(r.tables())
