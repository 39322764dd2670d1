//! The verification suites of `eulerfsi verify` (SPEC §5).

pub mod lu_crosscheck;
pub mod manufactured;
pub mod mms;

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
