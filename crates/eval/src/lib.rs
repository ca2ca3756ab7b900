//! glidepath-eval.
