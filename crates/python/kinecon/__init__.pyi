"""Type stubs of the kinecon package (the native module and its pure-Python wrappers)."""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

PathLike = Union[str, os.PathLike[str]]
FloatArray = npt.NDArray[np.float64]

__version__: str

SETTINGS_KEYWORDS: List[str]
"""The keywords ``process`` accepts (the ``kinecon process`` options of the same names)."""

class KineconError(Exception):
    """Whatever kinecon refuses: a file it cannot read, a trial or model it rejects, settings
    out of range; the message names the file, the line, the marker..."""

class Markers:
    """A marker trial as read from a TRC or C3D file."""

    @property
    def positions(self) -> FloatArray:
        """frames × markers × 3, metres, NaN where a marker is missing."""
    @property
    def labels(self) -> List[str]: ...
    @property
    def rate_hz(self) -> float: ...
    @property
    def time(self) -> FloatArray:
        """Time of each frame, s (frame 1 at 0 s)."""
    @property
    def units(self) -> str:
        """The file's unit (``mm`` or ``m``); ``positions`` are in metres."""
    @property
    def first_frame(self) -> int: ...
    @property
    def n_frames(self) -> int: ...
    @property
    def path(self) -> str: ...
    @property
    def format(self) -> str:
        """``trc`` or ``c3d``."""
    @property
    def platform_time(self) -> Optional[FloatArray]:
        """Time of the force-platform samples, s (None without platforms)."""
    @property
    def platforms(self) -> List[Dict[str, Any]]:
        """One dict per C3D force platform: ``name`` (``fp<k>``), ``force`` (N, samples × 3),
        ``point`` (centre of pressure, m), ``torque`` (free moment, N·m, or None)."""
    @property
    def platform_offsets_json(self) -> str:
        """Each platform's offset as measured and whether it was removed (JSON)."""
    def __len__(self) -> int: ...

class Model:
    """A rigid-body model in natural coordinates (docs/MODEL_FORMAT.md), immutable."""

    @staticmethod
    def from_file(path: PathLike) -> Model: ...
    @staticmethod
    def from_json_text(text: str) -> Model: ...
    @property
    def name(self) -> str: ...
    @property
    def bodies(self) -> List[str]: ...
    @property
    def joints(self) -> List[str]: ...
    @property
    def markers(self) -> List[str]: ...
    @property
    def mass(self) -> float:
        """Total mass, kg."""
    @property
    def has_anatomical_frames(self) -> bool: ...
    def to_json(self) -> str: ...
    def save(self, path: PathLike) -> None: ...

def read_trc(path: PathLike) -> Markers:
    """Reads an OpenSim TRC file (positions returned in metres)."""

def read_c3d(
    path: PathLike, baseline: Optional[str] = None, load_threshold: Optional[float] = None
) -> Markers:
    """Reads a C3D file: points (metres) and force platforms; ``baseline`` (``auto``
    default, ``none``, ``zero``, ``FIRST:LAST``) and ``load_threshold`` (N, default 20) as
    ``kinecon process`` takes them."""

def read_markers(path: PathLike) -> Markers:
    """Reads a TRC or C3D file by its extension."""

def calibrate(
    template: PathLike,
    static_trial: PathLike,
    mass: Optional[float] = None,
    height: Optional[float] = None,
    sex: str = "male",
    measurements: Optional[Mapping[str, float]] = None,
    from_trial: bool = False,
) -> Model:
    """A subject's model from a marker-set template and a static trial
    (``kinecon calibrate``)."""

class Table:
    """A table of ``kinecon process`` (the header of its CSV file, ``time`` first)."""

    columns: List[str]
    values: FloatArray
    def __init__(self, columns: Sequence[str], values: FloatArray) -> None: ...
    def __len__(self) -> int: ...
    def __contains__(self, name: object) -> bool: ...
    def __getitem__(self, name: str) -> FloatArray: ...
    @property
    def time(self) -> FloatArray: ...
    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` (ImportError without pandas)."""

class FilteredOnly:
    kinematics: Table
    joint_loads: Table

class Result:
    """What ``process`` computed."""

    time: FloatArray
    kinematics: Table
    joint_loads: Table
    filtered_only: FilteredOnly
    status: Table
    joint_angles: Optional[Table]
    joint_moments: Optional[Table]
    joint_moments_Nm: Optional[Table]
    joint_powers: Optional[Table]
    anatomical_reason: Optional[str]
    report: Dict[str, Any]
    settings: Dict[str, Any]
    settings_origin: List[str]
    notes: List[str]
    warnings: List[str]
    forces: List[Dict[str, Any]]
    forces_source: str
    gaps: List[Dict[str, Any]]
    flagged_frames: List[int]
    outliers: List[Dict[str, Any]]
    anatomical: Dict[str, Any]
    def __init__(self, raw: Dict[str, Any]) -> None: ...
    def tables(self) -> Dict[str, Table]: ...
    def to_pandas(self) -> Dict[str, Any]: ...

def process(
    model: Model,
    markers: Union[PathLike, Markers],
    forces: Optional[PathLike] = None,
    *,
    settings: Optional[PathLike] = None,
    cutoff_hz: Union[float, str, None] = None,
    order: Optional[int] = None,
    metric: Optional[str] = None,
    parameters: Optional[str] = None,
    sequence: Optional[str] = None,
    method: Optional[str] = None,
    max_gap_frames: Optional[int] = None,
    end_blend_s: Optional[float] = None,
    end_blend_weight: Optional[float] = None,
    external_loads: Optional[PathLike] = None,
    assign_platforms: Optional[str] = None,
    platform_bodies: Union[Sequence[str], str, None] = None,
    baseline: Optional[str] = None,
    load_threshold: Optional[float] = None,
    moments_in: Optional[str] = None,
    mass: Optional[float] = None,
) -> Result:
    """One trial through the method, as ``kinecon process`` runs it."""

__all__: List[str]
