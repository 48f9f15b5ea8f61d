"""Real data from Python: subject01 calibrated (template, static trial, 72.6 kg) and its walk
processed with its ground reactions — the knee moment against OpenSim's inverse dynamics
(../shared/reference/opensim_gait/id.sto, an independent reference; the bound is the Rust
test's, crates/cli/tests/anatomical.rs) — and a C3D's points and force platforms against
ezc3d's values (../shared/data/real/reference_values.json)."""

import json
import math

import numpy as np
import pytest

import kinecon
from conftest import GAIT, REAL, SHARED, read_sto

MASS = 72.6
STANCE = (0.620, 1.404)  # right stance 1, s


@pytest.fixture(scope="module")
def walk(subject01_model):
    return kinecon.process(
        subject01_model, GAIT / "subject01_walk1.trc", forces=GAIT / "subject01_walk1_grf.mot"
    )


def test_calibrated_model(subject01_model):
    assert subject01_model.has_anatomical_frames
    assert abs(subject01_model.mass - MASS) < 1e-9


def test_knee_moment_in_stance_reads_as_opensims(walk):
    m = walk.joint_moments
    assert m is not None and "knee_r_flexion" in m
    assert walk.joint_angles is not None and "knee_r_flexion" in walk.joint_angles
    t = m.time
    knee = m["knee_r_flexion"]
    stance = (t >= STANCE[0]) & (t <= STANCE[1])
    assert stance.sum() > 40
    assert np.all(np.isfinite(knee[stance]))
    header, rows = read_sto(SHARED / "reference" / "opensim_gait" / "id.sto")
    ti, ki = header.index("time"), header.index("knee_angle_r_moment")
    pairs = [(r[ti], r[ki] / MASS) for r in rows if STANCE[0] <= r[ti] <= STANCE[1]]
    ours = np.interp([p[0] for p in pairs], t, knee)
    theirs = np.array([p[1] for p in pairs])
    rms = math.sqrt(np.mean((ours - theirs) ** 2))
    r = np.corrcoef(ours, theirs)[0, 1]
    print(f"knee_r_flexion vs OpenSim: RMS {rms:.3f} N·m/kg, r {r:.3f}")
    assert rms < 0.10 and r > 0.9
    # N·m = N·m/kg × mass (the model's: calibrated at 72.6 kg)
    np.testing.assert_allclose(walk.joint_moments_Nm["knee_r_flexion"][stance], knee[stance] * MASS, rtol=1e-12)
    assert walk.joint_powers is not None and "knee_r_power_W" in walk.joint_powers


def test_read_c3d_matches_ezc3d():
    ref = json.loads((REAL / "reference_values.json").read_text())
    rel = "BTKData/Gait.c3d"
    r = ref["files"][rel]
    # ezc3d applies no offset removal and no threshold
    m = kinecon.read_c3d(REAL / rel, baseline="none", load_threshold=0.0)
    assert m.format == "c3d" and m.units == r["units"]
    assert (m.n_frames, len(m.labels), m.rate_hz) == (r["frames"], r["markers"], r["point_rate"])
    assert m.labels[: len(r["first_labels"])] == r["first_labels"]
    for frame, samples in r["marker_samples_frame_index_0based"].items():
        for key, xyz in samples.items():
            i, label = key.split(":")
            assert m.labels[int(i)] == label
            got = m.positions[int(frame), int(i)]
            if xyz is None:
                assert np.all(np.isnan(got)), (frame, key)
            else:
                # float32 in the file: the Rust reader test's tolerance, 1e-3 mm
                np.testing.assert_allclose(got * 1000.0, xyz, rtol=0, atol=1e-3)
    assert len(m.platforms) == len(r["force_platforms"])
    for fp in r["force_platforms"]:
        p = m.platforms[fp["index"]]
        assert p["name"] == f"fp{fp['index'] + 1}"
        k = fp["peak_sample"]
        np.testing.assert_allclose(p["force"][k], fp["force_at_peak"], rtol=0, atol=1e-3)
        np.testing.assert_allclose(p["point"][k] * 1000.0, fp["cop_at_peak"], rtol=0, atol=1e-2)
    assert len(m.platform_time) == len(m.platforms[0]["force"])


def test_calibrate_and_gait_tables_equal_the_cli_files(subject01_model, walk, tmp_path):
    """`kinecon calibrate` and `kinecon process` on the same inputs write the same model and
    the same anatomical tables, to the last digit printed."""
    from conftest import REPO, read_csv, run_cli

    model_file = tmp_path / "subject01.json"
    run_cli("calibrate", "--template", REPO / "models" / "subject01" / "template.json",
            "--static", GAIT / "subject01_static.trc", "--mass", "72.6", "--out", model_file)
    assert subject01_model.to_json() == model_file.read_text()
    out = tmp_path / "out"
    run_cli("process", "--quiet", "--no-plots", "--model", model_file, "--markers",
            GAIT / "subject01_walk1.trc", "--forces", GAIT / "subject01_walk1_grf.mot", "--out", out)
    for name in ("joint_angles", "joint_moments", "joint_moments_Nm", "joint_powers", "joint_loads"):
        header, rows = read_csv(out / f"{name}.csv")
        table = getattr(walk, name)
        assert table.columns == header, name
        theirs = np.array(rows)
        same = (table.values == theirs) | (np.isnan(table.values) & np.isnan(theirs))
        assert same.all(), f"{name}: {(~same).sum()} values differ"
