"""Process a database of trials on a Dask cluster with kinecon's Python API.

The manifest is `kinecon batch`'s (docs/BATCH.md, the module docs of
crates/cli/src/commands/batch.rs): a CSV with a header and a row per trial — `name`, `model`
(or `template` with `static`, and `mass`), `markers`, optional `forces`, `external_loads`,
`mass` and settings by the names of `kinecon process`'s options (`cutoff_hz`, `sequence`,
...). Relative paths are relative to the manifest. Each trial runs as one task on a worker:
`kinecon.process` (the GIL released, kinecon's own threads inside), then its tables are
written under OUT/<name>/ as CSV (the column names of `kinecon process`'s files), and the
task returns one row of OUT/summary.csv. A trial that fails is recorded with its message;
the others go on.

    python examples/python/dask_batch.py MANIFEST OUT --local 2         # a LocalCluster
    python examples/python/dask_batch.py MANIFEST OUT --scheduler tcp://host:8786

On a real cluster the inputs and OUT must be on storage every worker sees at the same path
(NFS, a parallel file system), and every worker needs Python >= 3.9 with `kinecon` (the
wheel of crates/python), numpy and `distributed` installed — docs/PYTHON.md, "Beyond one
machine".
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import pathlib
import time
from typing import Dict, List, Optional

#: Columns that are the manifest's own; the others are settings keywords of kinecon.process.
OWN = {"name", "model", "template", "static", "markers", "forces", "mass"}
SUMMARY = ["name", "status", "frames", "dynamics_solved", "wall_s", "message"]


def _value(text: str):
    """A manifest cell as a Python value: a number where it parses as one."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    return text


def read_manifest(path: pathlib.Path) -> List[Dict[str, str]]:
    """The manifest's rows (empty cells dropped), each with its line number as `_line`."""
    with open(path, newline="", encoding="utf-8-sig") as f:
        rows = []
        for line, row in enumerate(csv.DictReader(f), start=2):
            cells = {k.strip().replace("-", "_"): v.strip() for k, v in row.items() if v and v.strip()}
            if cells:
                cells["_line"] = str(line)
                rows.append(cells)
    if not rows:
        raise SystemExit(f"{path}: no trials")
    return rows


def write_table(path: pathlib.Path, table) -> None:
    """A kinecon.Table as CSV (NaN as an empty field, as kinecon writes gaps)."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(table.columns)
        for row in table.values:
            w.writerow(["" if math.isnan(x) else repr(float(x)) for x in row])


def run_trial(row: Dict[str, str], base: str, out: str) -> Dict[str, object]:
    """One manifest row on a worker: model (or calibration), process, tables written."""
    import kinecon  # imported on the worker

    start = time.perf_counter()
    name = row["name"]
    base_p = pathlib.Path(base)
    try:
        mass: Optional[float] = float(row["mass"]) if "mass" in row else None
        if "model" in row:
            model = kinecon.Model.from_file(base_p / row["model"])
        else:
            model = kinecon.calibrate(base_p / row["template"], base_p / row["static"], mass=mass)
        settings = {
            k: (str(base_p / v) if k in ("external_loads", "settings") else _value(v))
            for k, v in row.items()
            if k not in OWN and not k.startswith("_")
        }
        if mass is not None:
            settings["mass"] = mass
        forces = base_p / row["forces"] if "forces" in row else None
        result = kinecon.process(model, base_p / row["markers"], forces, **settings)
        folder = pathlib.Path(out) / name
        folder.mkdir(parents=True, exist_ok=True)
        for key, table in result.tables().items():  # e.g. "joint_loads", "filtered_only/kinematics"
            path = folder / f"{key}.csv"
            path.parent.mkdir(parents=True, exist_ok=True)
            write_table(path, table)
        summary = result.report  # report.json's "summary": frames, dynamics_solved, ...
        return {
            "name": name,
            "status": "ok",
            "frames": summary.get("frames", len(result.time)),
            "dynamics_solved": summary.get("dynamics_solved", ""),
            "wall_s": round(time.perf_counter() - start, 3),
            "message": "",
        }
    except Exception as e:  # recorded, the other trials go on
        return {
            "name": name,
            "status": "failed",
            "frames": "",
            "dynamics_solved": "",
            "wall_s": round(time.perf_counter() - start, 3),
            "message": f"line {row.get('_line', '?')}: {e}",
        }


def run(manifest: pathlib.Path, out: pathlib.Path, client) -> List[Dict[str, object]]:
    """Every row of `manifest` as a task on `client`'s cluster; OUT/summary.csv written."""
    rows = read_manifest(manifest)
    names = [r.get("name", "") for r in rows]
    if len(set(names)) != len(names) or any(not n or os.sep in n or n.startswith(".") for n in names):
        raise SystemExit(f"{manifest}: every row needs a unique plain `name`")
    out.mkdir(parents=True, exist_ok=True)
    base = str(manifest.resolve().parent)
    futures = [client.submit(run_trial, r, base, str(out.resolve()), pure=False) for r in rows]
    results = client.gather(futures)
    with open(out / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=SUMMARY)
        w.writeheader()
        w.writerows(results)
    return results


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("manifest", type=pathlib.Path)
    p.add_argument("out", type=pathlib.Path)
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--scheduler", help="address of a running Dask scheduler, e.g. tcp://host:8786")
    g.add_argument("--local", type=int, metavar="N", help="start a LocalCluster of N worker processes")
    a = p.parse_args()
    from distributed import Client, LocalCluster

    if a.local is not None:
        with LocalCluster(n_workers=a.local, threads_per_worker=1, processes=True) as cluster, Client(cluster) as client:
            results = run(a.manifest, a.out, client)
    else:
        with Client(a.scheduler) as client:
            results = run(a.manifest, a.out, client)
    failed = [r for r in results if r["status"] != "ok"]
    print(f"{len(results)} trials, {len(failed)} failed; {a.out / 'summary.csv'}")
    raise SystemExit(1 if failed else 0)


if __name__ == "__main__":
    main()
