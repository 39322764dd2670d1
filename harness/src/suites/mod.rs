//! The verification suites of `eulerfsi verify` (SPEC §5).

pub mod area_table;
pub mod cylinder_shear;
pub mod dfg;
pub mod dfg_2d2;
pub mod jacobian_check;
pub mod level_set;
pub mod lu_crosscheck;
pub mod manufactured;
pub mod mms;
pub mod theta_order;

use eulerfsi::flow::FlowError;
use eulerfsi::linsolve::LinearSolverError;

/// An inclusive range of refinement levels, written `A..B` on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Levels {
    pub first: usize,
    pub last: usize,
}

impl Levels {
    pub fn iter(&self) -> impl Iterator<Item = usize> {
        self.first..=self.last
    }
}

impl std::str::FromStr for Levels {
    type Err = String;
    /// `A..B` (inclusive) or a single level `A`.
    fn from_str(s: &str) -> Result<Self, String> {
        let parse = |t: &str| {
            t.trim().parse::<usize>().map_err(|_| {
                format!("`{s}` is not a level range: expected A..B with whole numbers, e.g. 2..6")
            })
        };
        let (first, last) = match s.split_once("..") {
            Some((a, b)) => (parse(a)?, parse(b.trim_start_matches('='))?),
            None => {
                let l = parse(s)?;
                (l, l)
            }
        };
        if first > last {
            return Err(format!("level range `{s}` is empty: {first} > {last}"));
        }
        if last > 10 {
            return Err(format!(
                "level {last} is beyond what this machine can hold (at most 10)"
            ));
        }
        Ok(Levels { first, last })
    }
}

#[derive(Debug, thiserror::Error)]
pub enum HarnessError {
    #[error(transparent)]
    Flow(#[from] FlowError),
    #[error(transparent)]
    Linear(#[from] LinearSolverError),
    #[error(transparent)]
    FluidSolid(#[from] eulerfsi::fluid_solid::FluidSolidError),
    #[error(transparent)]
    LevelSet(#[from] eulerfsi::level_set::LevelSetError),
    #[error("{0}")]
    Other(String),
}

/// A linear solver by name: a back end (`faer`, `umfpack`), optionally followed by `+sc`
/// for static condensation of the cell-interior Q2 dofs in front of it.
pub fn make_solver(
    name: &str,
    dofs: &eulerfsi::dofmap::DofMap,
) -> Result<Box<dyn eulerfsi::linsolve::LinearSolver>, HarnessError> {
    use eulerfsi::linsolve::{condensation::StaticCondensation, solver_by_name};
    match name.strip_suffix("+sc") {
        Some(base) => Ok(Box::new(StaticCondensation::new(
            solver_by_name(base)?,
            std::sync::Arc::new(dofs.cell_blocks()),
        ))),
        None => Ok(solver_by_name(name)?),
    }
}

/// Median of samples (mean of the middle two for an even count).
pub fn median(samples: &[f64]) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    let mut s = samples.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The repository's `references/` directory (published and peer numbers with sources).
pub fn references_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../references")
}

/// Reads one reference JSON file from `references/`.
pub fn reference(name: &str) -> Result<serde_json::Value, HarnessError> {
    let path = references_dir().join(name);
    let text = std::fs::read_to_string(&path).map_err(|e| {
        HarnessError::Other(format!("cannot read reference {}: {e}", path.display()))
    })?;
    serde_json::from_str(&text).map_err(|e| {
        HarnessError::Other(format!(
            "reference {} is not valid JSON: {e}",
            path.display()
        ))
    })
}

/// Our Stokes times beside NGSolve's (issue #2 figures) for the levels both have.
pub fn speed_against_ngsolve(
    stokes: &crate::results::SuiteResult,
) -> Result<crate::results::SuiteResult, HarnessError> {
    use crate::results::{num, Row, SuiteResult};
    use serde_json::json;
    let peer = reference("ngsolve-stokes-q2p1.json")?;
    let mut r = SuiteResult::new("speed-vs-ngsolve");
    for p in peer["rows"].as_array().into_iter().flatten() {
        let level = p["level"].as_u64().unwrap_or(0) as usize;
        let ours = stokes.rows.iter().find(|row| {
            row.get("mesh").and_then(|m| m.as_str()) == Some("uniform")
                && row.get("level").and_then(|l| l.as_u64()) == Some(level as u64)
        });
        let Some(ours) = ours else { continue };
        let mut row = Row::new();
        row.insert("level".into(), json!(level));
        row.insert("ndof".into(), ours["ndof"].clone());
        let (na, ns) = (
            p["assemble_s"].as_f64().unwrap_or(f64::NAN),
            p["factor_solve_s"].as_f64().unwrap_or(f64::NAN),
        );
        let oa = num(ours, "assemble_s").unwrap_or(f64::NAN);
        let setup = num(ours, "setup_s").unwrap_or(f64::NAN);
        let os = num(ours, "solve_s").unwrap_or(f64::NAN);
        row.insert("ngsolve_assemble_s".into(), json!(na));
        row.insert("assemble_s".into(), json!(oa));
        row.insert("setup_s".into(), json!(setup));
        row.insert("ngsolve_solve_s".into(), json!(ns));
        row.insert("solve_s".into(), json!(os));
        row.insert("ngsolve_total_s".into(), json!(na + ns));
        row.insert("total_s".into(), json!(oa + setup + os));
        row.insert("speedup".into(), json!((na + ns) / (oa + setup + os)));
        r.rows.push(row);
    }
    let m = &mut r.meta;
    m.insert("key_columns".into(), json!(["level"]));
    m.insert("error_columns".into(), json!([]));
    m.insert(
        "time_columns".into(),
        json!([
            "ngsolve_assemble_s",
            "assemble_s",
            "setup_s",
            "ngsolve_solve_s",
            "solve_s",
            "ngsolve_total_s",
            "total_s"
        ]),
    );
    m.insert(
        "title".into(),
        json!("Speed against NGSolve (Stokes, unit square, one thread)"),
    );
    m.insert(
        "description".into(),
        json!(format!(
            "NGSolve 6.2 + UMFPACK figures from `references/ngsolve-stokes-q2p1.json` ({}), beside \
             this run's `mms-stokes` uniform rows (solver `{}`). Our `assemble_s` is one Jacobian \
             assembly, `setup_s` the once-per-mesh pattern, scatter table and geometry, `solve_s` \
             a fresh factorisation and solve; `total_s` adds all three. `speedup` = NGSolve total \
             / ours (> 1: we are faster).",
            peer["source"].as_str().unwrap_or("no source"),
            stokes.meta.get("solver").and_then(|s| s.as_str()).unwrap_or("?")
        )),
    );
    Ok(r)
}

/// A progress bar on stderr for a suite's levels (drawn only on a terminal).
pub fn progress(len: usize, suite: &str) -> indicatif::ProgressBar {
    let pb = indicatif::ProgressBar::new(len as u64);
    pb.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>14} [{bar:30}] {pos}/{len} {elapsed_precise} {msg}",
        )
        .expect("valid template")
        .progress_chars("=> "),
    );
    pb.set_prefix(suite.to_string());
    pb
}
