//! What every part of the harness shares: its error type, the linear solver by name, the
//! range of refinement levels, the median of timing repeats, and the published numbers in
//! `references/`. It depends on nothing else in the crate, so suites, scenes and the
//! report can all use it without depending on each other.

use eulerfsi::flow::steady::FlowError;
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
    Setup(#[from] eulerfsi::discretisation::SetupError),
    #[error(transparent)]
    Newton(#[from] eulerfsi::newton::NewtonError),
    #[error(transparent)]
    Step(#[from] eulerfsi::time::stepper::StepError),
    #[error(transparent)]
    Linear(#[from] LinearSolverError),
    #[error(transparent)]
    FluidSolid(#[from] eulerfsi::solid::fluid_solid::FluidSolidError),
    #[error(transparent)]
    LevelSet(#[from] eulerfsi::solid::level_set::LevelSetError),
    /// A computation that ran and failed in a way no solver error names (a run that ended
    /// before its result could be read off): exit [`crate::cli::EXIT_RUN_FAILED`].
    #[error("{0}")]
    Failed(String),
    #[error("{0}")]
    Other(String),
}

impl HarnessError {
    /// Whether the error is a computation that failed (Newton did not converge, a linear
    /// solve failed or broke down) rather than input that was refused: the command line
    /// gives the first exit code [`crate::cli::EXIT_RUN_FAILED`], the second 2.
    ///
    /// A linear solver's error on its own, outside Newton, is a failed computation only when
    /// it is singular, out of memory or did not converge: its other errors (an unknown name,
    /// a multigrid name with `+sc`, a matrix of the wrong size) come from how it was asked
    /// for.
    pub fn is_failed_computation(&self) -> bool {
        let failed_solve = |e: &LinearSolverError| {
            matches!(
                e,
                LinearSolverError::Singular { .. }
                    | LinearSolverError::OutOfMemory { .. }
                    | LinearSolverError::NotConverged { .. }
            )
        };
        match self {
            HarnessError::Newton(_) | HarnessError::Step(_) | HarnessError::Failed(_) => true,
            HarnessError::Linear(e) => failed_solve(e),
            HarnessError::LevelSet(eulerfsi::solid::level_set::LevelSetError::Solver(e)) => {
                failed_solve(e)
            }
            _ => false,
        }
    }
}

/// A linear solver by name for systems on `dofs` ([`eulerfsi::discretisation::linear_solver`]:
/// a back end such as `faer` or `umfpack`, optionally followed by `+sc` for the static
/// condensation of the cell-interior Q2 dofs in front of it).
pub fn make_solver(
    name: &str,
    dofs: &eulerfsi::fem::dofmap::DofMap,
) -> Result<Box<dyn eulerfsi::linsolve::LinearSolver>, HarnessError> {
    Ok(eulerfsi::discretisation::linear_solver(name, dofs)?)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn failed_computations_are_told_from_refused_input() {
        let singular = LinearSolverError::Singular {
            solver: "faer",
            detail: "zero pivot".into(),
        };
        assert!(HarnessError::Linear(singular).is_failed_computation());
        let unknown = LinearSolverError::Unknown("lu".into(), "faer, mg".into());
        assert!(!HarnessError::Linear(unknown).is_failed_computation());
        let stalled = LinearSolverError::NotConverged {
            solver: "mg",
            detail: "no convergence to a relative residual of 1e-8 in 60 iterations".into(),
        };
        assert!(HarnessError::Linear(stalled).is_failed_computation());
        let dofs = eulerfsi::fem::dofmap::DofMap::new(
            &crate::setups::unit_square::MeshKind::Uniform.mesh(1),
            &eulerfsi::fem::dofmap::FieldSet::flow(),
        );
        let combined = make_solver("mg+sc", &dofs).err().expect("refused");
        assert!(!combined.is_failed_computation(), "{combined}");
        assert!(!HarnessError::Other("--levels: bad".into()).is_failed_computation());
        let blew_up = eulerfsi::newton::NewtonError::NotFinite {
            iteration: 3,
            report: Default::default(),
        };
        assert!(HarnessError::Newton(blew_up).is_failed_computation());
        assert!(HarnessError::Failed("no full period".into()).is_failed_computation());
    }
}
