//! `speed-vs-ngsolve`: our Stokes times beside NGSolve's, a companion of `mms-stokes` (it
//! runs nothing of its own: the NGSolve figures are `references/ngsolve-stokes-q2p1.json`,
//! measured on this machine, and ours are the `mms-stokes` uniform rows of the same run).

use serde::Serialize;
use serde_json::Value;

use crate::common::{reference, HarnessError};
use crate::results::{num, Meta, SuiteResult};

/// One level: NGSolve's and our assembly and solve times.
#[derive(Debug, Clone, Serialize)]
pub struct SpeedRow {
    pub level: usize,
    /// As in the `mms-stokes` row.
    pub ndof: Value,
    pub ngsolve_assemble_s: f64,
    pub assemble_s: f64,
    pub setup_s: f64,
    pub ngsolve_solve_s: f64,
    pub solve_s: f64,
    pub ngsolve_total_s: f64,
    pub total_s: f64,
    /// NGSolve total / ours (> 1: we are faster).
    pub speedup: f64,
}

/// The speed table for the levels both have.
pub fn against_ngsolve(stokes: &SuiteResult) -> Result<SuiteResult, HarnessError> {
    let peer = reference("ngsolve-stokes-q2p1.json")?;
    let mut r = SuiteResult::new("speed-vs-ngsolve");
    for p in peer["rows"].as_array().into_iter().flatten() {
        let level = p["level"].as_u64().unwrap_or(0) as usize;
        let ours = stokes.rows.iter().find(|row| {
            row.get("mesh").and_then(|m| m.as_str()) == Some("uniform")
                && row.get("level").and_then(|l| l.as_u64()) == Some(level as u64)
        });
        let Some(ours) = ours else { continue };
        let (na, ns) = (
            p["assemble_s"].as_f64().unwrap_or(f64::NAN),
            p["factor_solve_s"].as_f64().unwrap_or(f64::NAN),
        );
        let oa = num(ours, "assemble_s").unwrap_or(f64::NAN);
        let setup = num(ours, "setup_s").unwrap_or(f64::NAN);
        let os = num(ours, "solve_s").unwrap_or(f64::NAN);
        r.push_row(&SpeedRow {
            level,
            ndof: ours["ndof"].clone(),
            ngsolve_assemble_s: na,
            assemble_s: oa,
            setup_s: setup,
            ngsolve_solve_s: ns,
            solve_s: os,
            ngsolve_total_s: na + ns,
            total_s: oa + setup + os,
            speedup: (na + ns) / (oa + setup + os),
        });
    }
    r.set_meta(Meta {
        key_columns: vec!["level"],
        error_columns: Vec::new(),
        time_columns: vec![
            "ngsolve_assemble_s",
            "assemble_s",
            "setup_s",
            "ngsolve_solve_s",
            "solve_s",
            "ngsolve_total_s",
            "total_s",
        ],
        title: "Speed against NGSolve (Stokes, unit square, one thread)".into(),
        description: format!(
            "NGSolve 6.2 + UMFPACK figures from `references/ngsolve-stokes-q2p1.json` ({}), beside \
             this run's `mms-stokes` uniform rows (solver `{}`). Our `assemble_s` is one Jacobian \
             assembly, `setup_s` the once-per-mesh pattern, scatter table and geometry, `solve_s` \
             a fresh factorisation and solve; `total_s` adds all three. `speedup` = NGSolve total \
             / ours (> 1: we are faster).",
            peer["source"].as_str().unwrap_or("no source"),
            stokes.meta.get("solver").and_then(|s| s.as_str()).unwrap_or("?")
        ),
        ..Meta::default()
    });
    Ok(r)
}
