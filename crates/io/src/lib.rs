//! Scenario, telemetry, truth and result files, exactly as `FORMATS.md` fixes them.
//!
//! Every reader validates what it reads and reports problems as an [`IoError`]
//! that names the file, the line and the field. Nothing here panics on input.

mod error;
mod types;

pub use error::IoError;
pub use types::*;
