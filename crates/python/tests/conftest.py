"""Paths and small independent readers shared by the tests (no kinecon code here)."""

import csv
import math
import os
import pathlib
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
SHARED = pathlib.Path(os.environ.get("KINECON_SHARED", REPO.parent / "shared"))
BENCH = SHARED / "bench" / "four_dof"
REAL = SHARED / "data" / "real"
GAIT = REAL / "opensim-models_Gait2392"
FOUR_DOF_MODEL = REPO / "examples" / "four_dof" / "model.json"
KINECON = pathlib.Path(os.environ.get("KINECON_BIN", REPO / "target" / "release" / "kinecon"))


def read_csv(path):
    """A CSV table as (header, rows of floats; an empty field is NaN)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], [[float(x) if x != "" else math.nan for x in r] for r in rows[1:]]


def read_sto(path):
    """An OpenSim .mot/.sto table as (header, rows of floats): the lines after `endheader`."""
    with open(path) as f:
        lines = f.read().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader") + 1
    header = lines[start].split("\t")
    rows = [[float(x) for x in line.split("\t")] for line in lines[start + 1 :] if line.strip()]
    return [h.strip() for h in header], rows


def read_trc(path):
    """A TRC file as (units, labels, frames × markers × 3 in the file's units; NaN = empty)."""
    with open(path) as f:
        lines = f.read().splitlines()
    keys = lines[1].split("\t")
    values = lines[2].split("\t")
    units = values[keys.index("Units")].strip()
    labels = [x.strip() for x in lines[3].split("\t")[2:] if x.strip()]
    frames = []
    for line in lines[5:]:
        if not line.strip():
            continue
        f = line.split("\t")[2:]
        f += [""] * (3 * len(labels) - len(f))
        v = [float(x) if x.strip() != "" else math.nan for x in f[: 3 * len(labels)]]
        frames.append([v[3 * m : 3 * m + 3] for m in range(len(labels))])
    return units, labels, frames


def run_cli(*args):
    """Runs the kinecon binary; fails the test with its stderr when it fails."""
    assert KINECON.exists(), f"{KINECON} is missing: cargo build --release -p cli"
    p = subprocess.run([str(KINECON), *map(str, args)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return p.stdout


@pytest.fixture(scope="session")
def subject01_model(tmp_path_factory):
    """subject01 calibrated by the Python API (mass 72.6 kg)."""
    import kinecon

    return kinecon.calibrate(
        REPO / "models" / "subject01" / "template.json", GAIT / "subject01_static.trc", mass=72.6
    )
