//! Motion-capture file formats for kinecon (placeholder doc, replaced below).

mod atomic;
pub mod c3d;
mod c3d_params;
pub mod csv;
mod error;
pub mod mot;
mod table;
pub mod trc;
mod trial;

pub use atomic::{ensure_not_input, write_atomic, write_atomic_guarded};
pub use c3d::{C3dTrial, ForcePlatform, PlatformData, PlatformOptions};
pub use error::FormatError;
pub use table::Table;
pub use trial::{GapSummary, MarkerTrial, Units};
