//! glidepath-sim.
