"""kinecon from Python: motion-capture markers made kinematically consistent with a
rigid-body model in natural coordinates, then inverse dynamics.

Everything is computed by kinecon's Rust code (the native module ``kinecon._native``), the
same functions ``kinecon process`` and ``kinecon calibrate`` call; this file only wraps the
tables it returns (``Table``, ``Result``) and adds ``to_pandas``. See docs/PYTHON.md.

>>> import kinecon
>>> model = kinecon.Model.from_file("examples/four_dof/model.json")   # doctest: +SKIP
>>> r = kinecon.process(model, "trial.trc", forces="forces.mot")      # doctest: +SKIP
>>> r.joint_loads["J1_Mz"]                                            # doctest: +SKIP
"""

from __future__ import annotations

import json as _json
import os as _os
from typing import Any, Dict, List, Optional, Union

import numpy as _np

from . import _native
from ._native import (
    SETTINGS_KEYWORDS,
    KineconError,
    Markers,
    Model,
    __version__,
    calibrate,
    read_c3d,
    read_markers,
    read_trc,
)

__all__ = [
    "KineconError",
    "Markers",
    "Model",
    "Result",
    "SETTINGS_KEYWORDS",
    "Table",
    "calibrate",
    "process",
    "read_c3d",
    "read_markers",
    "read_trc",
    "__version__",
]


def _pandas():
    try:
        import pandas
    except ImportError as e:  # pragma: no cover - exercised only without pandas
        raise ImportError(
            "to_pandas() needs pandas, which is not installed: pip install pandas"
        ) from e
    return pandas


class Table:
    """A table of ``kinecon process``: ``columns`` (the header of its CSV file, ``time``
    first) and ``values`` (frames × columns, float64, NaN where a frame has no value)."""

    __slots__ = ("columns", "values")

    def __init__(self, columns: List[str], values: _np.ndarray) -> None:
        self.columns = list(columns)
        self.values = values

    def __len__(self) -> int:
        return self.values.shape[0]

    def __contains__(self, name: object) -> bool:
        return name in self.columns

    def __getitem__(self, name: str) -> _np.ndarray:
        """The column called ``name`` (a view of ``values``)."""
        try:
            j = self.columns.index(name)
        except ValueError:
            shown = ", ".join(self.columns[:20]) + (", ..." if len(self.columns) > 20 else "")
            raise KeyError(f"no column {name!r} (columns: {shown})") from None
        return self.values[:, j]

    @property
    def time(self) -> _np.ndarray:
        """The ``time`` column, s."""
        return self["time"]

    def to_pandas(self):
        """The table as a ``pandas.DataFrame`` (needs pandas)."""
        return _pandas().DataFrame(self.values, columns=self.columns)

    def __repr__(self) -> str:
        return f"Table({self.values.shape[0]} rows × {len(self.columns)} columns: {', '.join(self.columns[:6])}{', ...' if len(self.columns) > 6 else ''})"


class FilteredOnly:
    """The filtered-only baseline: the same smoothing, no projection."""

    __slots__ = ("kinematics", "joint_loads")

    def __init__(self, kinematics: Table, joint_loads: Table) -> None:
        self.kinematics = kinematics
        self.joint_loads = joint_loads


def _table(raw: Optional[tuple]) -> Optional[Table]:
    return None if raw is None else Table(raw[0], raw[1])


class Result:
    """What ``process`` computed; the tables in the layouts of ``kinecon process``'s files:

    * ``kinematics`` (kinematics.csv), ``joint_loads`` (joint_loads.csv), ``filtered_only``
      (its two tables), ``status`` (frames.csv: per frame, the status code of every stage);
    * with a model whose bodies carry anatomical frames, ``joint_angles`` (degrees),
      ``joint_moments`` (N·m/kg), ``joint_moments_Nm``, ``joint_powers`` (W/kg, then W);
      otherwise None (``anatomical_reason`` says why);
    * ``report``: the summary of report.json; ``settings``, ``settings_origin``, ``notes``,
      ``warnings``, ``forces`` (which force columns went to which body), ``gaps``,
      ``flagged_frames``, ``outliers``.
    """

    def __init__(self, raw: Dict[str, Any]) -> None:
        info = _json.loads(raw["json"])
        self.time: _np.ndarray = raw["time"]
        self.kinematics: Table = _table(raw["kinematics"])
        self.joint_loads: Table = _table(raw["joint_loads"])
        self.filtered_only = FilteredOnly(
            _table(raw["filtered_only_kinematics"]), _table(raw["filtered_only_joint_loads"])
        )
        self.status: Table = _table(raw["status"])
        self.joint_angles: Optional[Table] = _table(raw.get("joint_angles"))
        self.joint_moments: Optional[Table] = _table(raw.get("joint_moments"))
        self.joint_moments_Nm: Optional[Table] = _table(raw.get("joint_moments_Nm"))
        self.joint_powers: Optional[Table] = _table(raw.get("joint_powers"))
        self.anatomical_reason: Optional[str] = raw["anatomical_reason"]
        self.report: Dict[str, Any] = info["summary"]
        self.settings: Dict[str, Any] = info["settings"]
        self.settings_origin: List[str] = info["settings_origin"]
        self.notes: List[str] = info["notes"]
        self.warnings: List[str] = info["warnings"]
        self.forces: List[Dict[str, Any]] = info["forces"]
        self.forces_source: str = info["forces_source"]
        self.gaps: List[Dict[str, Any]] = info["gaps"]
        self.flagged_frames: List[int] = info["flagged_frames"]
        self.outliers: List[Dict[str, Any]] = info["outliers"]
        self.anatomical: Dict[str, Any] = info["anatomical"]

    def tables(self) -> Dict[str, Table]:
        """Every table there is, by its file's stem (``filtered_only/...`` for the baseline)."""
        out = {
            "kinematics": self.kinematics,
            "joint_loads": self.joint_loads,
            "frames": self.status,
            "filtered_only/kinematics": self.filtered_only.kinematics,
            "filtered_only/joint_loads": self.filtered_only.joint_loads,
        }
        for name in ("joint_angles", "joint_moments", "joint_moments_Nm", "joint_powers"):
            t = getattr(self, name)
            if t is not None:
                out[name] = t
        return out

    def to_pandas(self) -> Dict[str, Any]:
        """``tables()`` as ``pandas.DataFrame``s (needs pandas)."""
        _pandas()
        return {k: t.to_pandas() for k, t in self.tables().items()}

    def __repr__(self) -> str:
        s = self.report
        return (
            f"Result({len(self.time)} frames; projection {s.get('position_converged')}/{s.get('frames')} "
            f"converged, inverse dynamics {s.get('dynamics_solved')}/{s.get('frames')} solved; "
            f"tables: {', '.join(self.tables())})"
        )


PathLike = Union[str, "_os.PathLike[str]"]


def process(
    model: Model,
    markers: Union[PathLike, Markers],
    forces: Optional[PathLike] = None,
    **settings: Any,
) -> Result:
    """One trial through the method, as ``kinecon process`` runs it.

    ``markers``: a TRC or C3D path, or a ``Markers`` read from one; ``forces``: an OpenSim
    external-loads MOT/STO (None: a C3D's force platforms, or no external forces).
    ``settings``: the options of ``kinecon process`` by name (``SETTINGS_KEYWORDS``:
    ``cutoff_hz``, ``order``, ``sequence``, ``metric``, ``parameters``, ``max_gap_frames``,
    ``end_blend_s``, ``end_blend_weight``, ``method``, ``settings`` (a JSON file),
    ``external_loads``, ``assign_platforms``, ``platform_bodies``, ``baseline``,
    ``load_threshold``, ``moments_in``, ``mass``), with its defaults; None = not given.
    An unknown keyword is a ``TypeError``; whatever kinecon refuses a ``KineconError``.
    The GIL is released while it runs.
    """
    return Result(_native.process(model, markers, forces, **settings))
