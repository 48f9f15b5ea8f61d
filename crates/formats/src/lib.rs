//! # formats — motion-capture files in and out of kinecon
//!
//! Reads what users arrive with and writes what OpenSim and the rest of kinecon read:
//!
//! | format | read | write | module |
//! |---|---|---|---|
//! | C3D (Vicon, Qualisys, Motion Analysis, BTS; Intel/DEC/MIPS, integer/float) | yes | no | [`c3d`] |
//! | TRC, OpenSim 4 dialect | yes | yes | [`trc`] |
//! | OpenSim MOT / STO | yes | yes | [`mot`] |
//! | CSV (one header row, comma separated, `time` first) | yes | yes | [`csv`] |
//! | OpenSim ExternalLoads XML (which force columns act on which body) | yes | no | [`external_loads`] |
//!
//! Markers live in a [`MarkerTrial`] (frame-major positions in the file's [`Units`], NaN =
//! gap, time rebuilt from frame number and rate); tables in a column-major [`Table`]; a C3D
//! file in a [`C3dTrial`] (markers, descriptions, residuals, scaled analog channels,
//! [`ForcePlatform`]s). Every writer goes through [`write_atomic`] (temporary file in the
//! target directory, then rename; not forced to the disk — [`write_atomic_synced`] is);
//! [`ensure_not_input`] lets callers refuse to overwrite an
//! input. Every error is a [`FormatError`] naming the file and the line (text) or byte
//! offset / parameter (C3D). The file-level details are in `docs/FORMATS.md`.
//!
//! ## C3D markers and analogs
//! Labels from `POINT:LABELS` (+`LABELS2`…), kept as stored even when truncated or
//! duplicated (BTK's Gait.c3d); `POINT:DESCRIPTIONS` and the index tell duplicates apart.
//! Units from `POINT:UNITS` (`mm`, `m`; `cm` is converted to mm). A negative residual word
//! is a gap (NaN). Analog values are `(raw − ANALOG:OFFSET) · ANALOG:SCALE · GEN_SCALE`.
//!
//! ## Force platforms (TYPE 2 and TYPE 4)
//! For each analog sample, with the six channels `c = (Fx, Fy, Fz, Mx, My, Mz)` named by
//! `FORCE_PLATFORM:CHANNEL`:
//!
//! * TYPE 2: `(F, M₀) = c`. TYPE 4: `(F, M₀) = C · c` with `C` the 6×6 `CAL_MATRIX`
//!   (stored column-major: element (i, j) at index `i + 6j`).
//! * Units: moments in N·mm (by `ANALOG:UNITS` of the Mx channel, else force × the point
//!   length unit) are multiplied by 10⁻³ → N·m; corners and origin by the length factor → m.
//! * Plate frame from `CORNERS` c₁…c₄ (laboratory frame): x ∥ c₁ − c₂, z = x × (c₁ − c₄)
//!   normalised, y = z × x; `R = [x y z]` maps plate to laboratory; the plate centre
//!   `P = (c₁ + c₂ + c₃ + c₄)/4`.
//! * `ORIGIN` `o` (plate frame), taken with z ≤ 0 (negated if its z is positive, as ezc3d
//!   does, since vendors store either sign). Moment transferred from the transducer origin
//!   to the plate-surface centre: `M = M₀ + F × o`.
//! * Centre of pressure in the plate frame: `COP = (−My/Fz, Mx/Fz, 0)`; laboratory
//!   `COP_lab = R · COP + P`.
//! * Free moment about the COP: `Tz = Mz − (COPx·Fy − COPy·Fx)`, laboratory `R · (0, 0, Tz)`.
//! * Laboratory force `R · F`, moment `R · M` (about `P`).
//! * COP and free moment are NaN where `|Fz| < threshold` (unloaded plate, default 20 N,
//!   decided on the offset-free Fz). No zeroing by default (as ezc3d); [`c3d::Baseline`]
//!   subtracts the mean of an unloaded window, the `FORCE_PLATFORM:ZERO` range, or each
//!   plate's quietest unloaded stretch when it reads off zero ([`c3d::forces_table`] is the
//!   strict path: a window outside the trial is an error).
//! * [`PlatformData::resample_to`] brings the analog-rate series to the marker rate;
//!   [`c3d::to_forces_table`] writes OpenSim's external-loads columns
//!   `fp<k>_vx _vy _vz`, `fp<k>_px _py _pz`, `fp<k>_torque_x _y _z`.
//!
//! ## Robustness
//! Our own bounds-checked header/parameter walk runs before c3dio, rejecting wrong magic
//! bytes, bad block pointers, parameter records that run past the section, point/analog
//! counts that disagree with the header, and data sections shorter than the header and
//! parameters imply (truncated files). c3dio is then called inside `catch_unwind` as a last
//! resort. Text readers refuse non-UTF-8 bytes with the line number. Every reader checks the
//! file's size before reading it whole ([`read_limited`]): at most [`MAX_DATA_FILE_BYTES`]
//! (4 GiB) for C3D, TRC, MOT/STO and CSV, [`MAX_DOC_FILE_BYTES`] (64 MiB) for XML and JSON,
//! [`MAX_STREAM_BYTES`] (256 MiB) from a device or a pipe.
//! Property tests cover
//! write→read round trips and random mutations of the real files.

mod atomic;
pub mod blocks;
pub mod c3d;
mod c3d_params;
mod c3d_platforms;
pub mod csv;
mod error;
pub mod external_loads;
mod fields;
mod limits;
pub mod mot;
pub mod number;
mod table;
pub mod trc;
mod trial;
pub mod xml;

pub use atomic::{
    ensure_not_input, write_atomic, write_atomic_guarded, write_atomic_synced, AtomicFile,
};
pub use c3d::{C3dTrial, ForcePlatform, PlatformData, PlatformOptions};
pub use error::FormatError;
pub use limits::{read_limited, MAX_DATA_FILE_BYTES, MAX_DOC_FILE_BYTES, MAX_STREAM_BYTES};
pub use table::Table;
pub use trial::{GapSummary, MarkerTrial, Units};
