//! Checks of the command-line options before a suite or an export runs: the ranges of the
//! numbers, and the size of the finest level against this machine's memory
//! ([`crate::budget`]), so that a bad option is a one-line error (exit 2) and not a panic
//! or an abort after allocating.

use crate::budget::{self, Fields};
use crate::common::Levels;
use eulerfsi::fem::coarse_meshes::DfgChannelMesh;

/// The options of `eulerfsi verify` that are checked here (the command line's own struct
/// stays in `cli`, which calls this module).
pub struct VerifyChecks<'a> {
    pub suite: &'a str,
    pub quadrature: usize,
    pub jacobian_reuse: Option<f64>,
    pub extrapolate: Option<usize>,
    pub chord_limit: Option<usize>,
    pub dt: &'a [f64],
    pub repeats: usize,
    pub levels: Option<Levels>,
    pub dfg_mesh: Option<&'a DfgChannelMesh>,
}

/// Gauss points per direction the assembly accepts: at least one, and more than 16 buy
/// nothing for Q2/P1disc (3 is exact for the Q2 mass matrix on affine cells, thesis §2.5)
/// while the cached cell geometry grows with their square.
pub const MAX_QUADRATURE: usize = 16;

/// The coarse cells and fields of a suite's problems: the unit square or [−1, 1]² (one
/// coarse cell) for the MMS, θ-order, LU and elastic suites, the DFG channel's O-grid for
/// the DFG suites.
fn suite_problem(args: &VerifyChecks) -> Option<(f64, Fields)> {
    let dfg = || budget::dfg_coarse_cells(&args.dfg_mesh.cloned().unwrap_or_default());
    Some(match args.suite {
        "mms-stokes" | "mms-ns" | "lu-crosscheck" | "theta-order" => (1.0, budget::FLOW),
        "dfg-2d1" | "dfg-2d2" => (dfg(), budget::FLOW),
        "area-table" | "rest-state" | "jacobian-check" | "shear-sweeps" => (1.0, budget::ELASTIC),
        "levelset-area" => (1.0, budget::TRANSPORT),
        _ => return None,
    })
}

/// `eulerfsi verify`: `--quadrature`, `--jacobian-reuse`, `--extrapolate`, `--chord-limit`,
/// `--dt` and the finest level (with `--dfg-mesh`) checked before the suite runs.
pub fn check_verify_args(args: &VerifyChecks) -> Result<(), String> {
    if !(1..=MAX_QUADRATURE).contains(&args.quadrature) {
        return Err(format!(
            "--quadrature: Gauss points per direction must be in 1..={MAX_QUADRATURE}, got {}",
            args.quadrature
        ));
    }
    if let Some(r) = args.jacobian_reuse {
        crate::scene::validate::check_jacobian_reuse(r)
            .map_err(|m| format!("--jacobian-reuse: {m}"))?;
    }
    let max = crate::scene::MAX_EXTRAPOLATION_DEGREE;
    if let Some(d) = args.extrapolate.filter(|&d| d > max) {
        return Err(format!(
            "--extrapolate: the degree must be in 0..={max}, got {d}"
        ));
    }
    if let Some(limit) = args.chord_limit {
        // the suite that takes it (dfg-2d2) reuses its factorisation unless told otherwise
        crate::scene::validate::check_chord_limit(limit, args.jacobian_reuse)
            .map_err(|m| format!("--chord-limit: {m}"))?;
    }
    if let Some(dt) = args.dt.iter().find(|dt| !(**dt > 0.0 && dt.is_finite())) {
        return Err(format!("--dt: every time step must be positive, got {dt}"));
    }
    if args.repeats == 0 {
        return Err("--repeats: at least 1".into());
    }
    if let (Some((cells, fields)), Some(levels)) = (suite_problem(args), args.levels) {
        let key = if args.dfg_mesh.is_some() && cells > 1e6 {
            "--dfg-mesh"
        } else {
            "--levels"
        };
        budget::check_level(cells, levels.last, fields).map_err(|m| format!("{key}: {m}"))?;
    } else if let Some(m) = args.dfg_mesh {
        // the suite's default levels: the coarse mesh alone must fit
        budget::check_level(budget::dfg_coarse_cells(m), 0, budget::FLOW)
            .map_err(|e| format!("--dfg-mesh: {e}"))?;
    }
    Ok(())
}

/// `eulerfsi export-matrix`: the level against the memory (mms-ns on the unit square,
/// the cylinder-shear problems on [−1, 1]²).
pub fn check_export(level: usize, problem: &str) -> Result<(), String> {
    let fields = if problem.starts_with("cylinder-shear") {
        budget::ELASTIC
    } else {
        budget::FLOW
    };
    budget::check_level(1.0, level, fields).map_err(|m| format!("--level: {m}"))
}

/// `eulerfsi compare --tolerance`: a relative increase, finite and ≥ 0 (NaN would pass
/// every error, since every comparison with it is false).
pub fn check_tolerance(tolerance: f64) -> Result<(), String> {
    if tolerance >= 0.0 && tolerance.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "--tolerance: must be a finite relative increase ≥ 0 (e.g. 0.02), got {tolerance}"
        ))
    }
}
