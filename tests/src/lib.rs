//! Cross-crate regression tests live in tests/; this library holds what they share.

pub mod vtu;

use std::path::Path;

use eulerfsi_harness::scene::run::{run, RunOptions, RunSummary};
use eulerfsi_harness::scene::Scene;

/// Runs `scene` into `out` without progress bar or Newton output; panics on a setup or I/O
/// error (a failed step is in the summary's `failure`).
pub fn run_quietly(scene: &Scene, out: &Path) -> RunSummary {
    run(
        scene,
        &RunOptions {
            out: out.to_path_buf(),
            progress: false,
            verbose: false,
        },
    )
    .unwrap_or_else(|e| panic!("{}: {e}", out.display()))
}
