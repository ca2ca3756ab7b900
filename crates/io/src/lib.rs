//! Scenario, telemetry, truth and result files, exactly as `FORMATS.md` fixes them.
//!
//! Every reader validates what it reads and reports problems as an [`IoError`]
//! that names the file, the line and the field. Nothing here panics on input.
//! CSV readers find columns by name (any order; extra columns are ignored);
//! boxes and corners written as -1 read back as `None`.

mod error;
mod images;
mod json;
mod scenario;
mod tables;
mod types;

pub use error::{IoError, MAX_ECHO_CHARS};
pub use images::{decode_image, decode_image_bytes, ImageLimits, DEFAULT_MAX_IMAGE_PIXELS};
pub use json::{
    label_for_dir, label_from_name, read_camera, read_references, read_references_json,
    read_references_with, read_runway, read_scenario_info, scenario_info_for_dir, write_camera,
    write_references, write_runway, write_scenario_info,
};
pub use scenario::{list_frames, load_image_checked, load_image_limited, FrameSource, Scenario};
pub use tables::{
    parse_results, parse_telemetry, parse_truth, read_results, read_telemetry, read_truth,
    write_results, write_telemetry, write_truth, ResultWriter, CORNER_COLUMNS, MAX_ALT_M,
    MAX_GROUND_SPEED_MPS, MAX_HEADING_DEG, MAX_PITCH_DEG, MAX_ROLL_DEG, MIN_ALT_M, MISSING,
    POSE_COLUMNS, RESULT_COLUMNS, TELEMETRY_COLUMNS, TIME_COLUMN, TRUTH_COLUMNS,
};
pub use types::*;
