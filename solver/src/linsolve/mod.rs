//! Sparse direct solvers behind one trait (SPEC §2: "Linear systems: sparse direct LU. The
//! default is faer's sparse LU; UMFPACK ... is the reference it is cross-checked against").

use crate::sparse::CscMatrix;

pub mod condensation;
pub mod faer_lu;
pub mod krylov;
pub mod metis;
pub mod multigrid;
pub mod node_ordering;
// Generated Q2/P1disc saddle-point matrices for the solver tests; the LU benchmark and the
// `lu_orderings` example include the same file by path.
#[cfg(test)]
pub(crate) mod testmat;
#[cfg(feature = "umfpack")]
pub mod umfpack;

/// Why a factorisation or solve failed.
#[derive(Debug, thiserror::Error)]
pub enum LinearSolverError {
    #[error("{solver}: matrix is singular or numerically singular ({detail})")]
    Singular {
        solver: &'static str,
        detail: String,
    },
    #[error("{solver}: out of memory while factorising a {n}×{n} matrix")]
    OutOfMemory { solver: &'static str, n: usize },
    #[error("{solver}: solve called before a successful factorisation")]
    NotFactored { solver: &'static str },
    /// An iterative solver that did not reach its tolerance: a failed computation, not a
    /// solver asked for wrongly.
    #[error("{solver}: {detail}")]
    NotConverged {
        solver: &'static str,
        detail: String,
    },
    #[error("{solver}: {detail}")]
    Backend {
        solver: &'static str,
        detail: String,
    },
    #[error("unknown linear solver `{0}`; allowed: {1}")]
    Unknown(String, String),
}

/// Wall-clock seconds spent in the last calls, for the harness' timing columns.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SolverTimings {
    /// Symbolic analysis (ordering, elimination tree); zero when it was reused.
    pub symbolic_s: f64,
    /// Numeric factorisation.
    pub numeric_s: f64,
    /// Triangular solves of the last `solve_in_place`.
    pub solve_s: f64,
}

/// A direct solver: factor `A` once, then solve for as many right-hand sides as needed.
///
/// `factor` keeps the symbolic analysis while the matrix' pattern is the same `Arc`
/// (pointer identity), so a Newton iteration pays the ordering once per mesh.
pub trait LinearSolver: Send {
    fn name(&self) -> &'static str;
    fn factor(&mut self, a: &CscMatrix) -> Result<(), LinearSolverError>;
    /// Overwrites `rhs` with `A⁻¹ rhs` for the last factored `A`.
    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError>;
    fn timings(&self) -> SolverTimings;
    /// Iterations of the last solve for an iterative solver (multigrid); 0 for direct ones.
    fn iterations(&self) -> usize {
        0
    }
    /// For an iterative solver: stop once ‖b − A x‖₂ ≤ `target` (absolute) instead of at its
    /// own relative tolerance; `None` clears it. Newton sets it below its own tolerance, so
    /// that the step of a linear problem (Stokes) ends Newton at once instead of leaving
    /// rel_tol ‖R₀‖ for a second solve, and to its forcing term ηₖ ‖R‖ on a nonlinear one
    /// (inexact Newton). Direct solvers ignore it.
    fn set_target_residual(&mut self, _target: Option<f64>) {}
    /// Whether `solve_in_place` is an iterative solve to a tolerance (multigrid), which
    /// Newton may then ask for less than full accuracy ([`crate::newton::Forcing`]).
    fn is_iterative(&self) -> bool {
        false
    }
    /// Overwrites `v` with M⁻¹ v for the preconditioner M this solver makes of the last
    /// factored matrix: the solve itself for a direct solver, one cycle for the multigrid
    /// (whose own solve is an FGMRES iteration of many). Newton's Krylov steps precondition
    /// FGMRES on the current Jacobian with it.
    fn precondition(&mut self, v: &mut [f64]) -> Result<(), LinearSolverError> {
        self.solve_in_place(v)
    }
}

/// Linear solver names: the back ends accepted by [`solver_by_name`] and
/// [`solver_for_layout`], and the multigrid ([`multigrid::NAMES`]), which only
/// `crate::discretisation::linear_solver` builds (it needs the mesh levels).
pub fn available_solvers() -> Vec<&'static str> {
    let mut v = vec!["faer", "faer32", "faer-colamd", "faer-metis"];
    if cfg!(feature = "umfpack") {
        v.push("umfpack");
    }
    v.extend(multigrid::NAMES);
    v
}

/// The default back end (faer's sparse LU) for a matrix known only by its pattern.
pub fn default_solver() -> Box<dyn LinearSolver> {
    Box::new(faer_lu::FaerLu::new())
}

/// A back end by name ([`available_solvers`]) for a matrix known only by its pattern
/// (`faer` then orders by METIS on AᵀA, see [`solver_for_layout`] for the mesh ordering).
pub fn solver_by_name(name: &str) -> Result<Box<dyn LinearSolver>, LinearSolverError> {
    back_end(name, None)
}

/// A back end by name ([`available_solvers`]) for the systems whose unknowns have the mesh
/// structure `nodes`: `faer` then orders by the nested dissection of the mesh's cells
/// ([`node_ordering`]), computed once for the solver's whole life; `faer-metis` keeps METIS
/// on the dof graph of AᵀA for comparison. `crate::discretisation::linear_solver` builds
/// the layout from a dof map.
pub fn solver_for_layout(
    name: &str,
    nodes: node_ordering::DofNodes,
) -> Result<Box<dyn LinearSolver>, LinearSolverError> {
    back_end(name, Some(nodes))
}

fn back_end(
    name: &str,
    nodes: Option<node_ordering::DofNodes>,
) -> Result<Box<dyn LinearSolver>, LinearSolverError> {
    match name {
        "faer" | "faer32" => Ok(Box::new(
            match nodes {
                Some(nodes) => faer_lu::FaerLu::for_layout(std::sync::Arc::new(nodes)),
                None => faer_lu::FaerLu::new(),
            }
            .with_precision(if name == "faer32" {
                faer_lu::Precision::Single
            } else {
                faer_lu::Precision::Double
            }),
        )),
        "faer-colamd" => Ok(Box::new(faer_lu::FaerLu::with_ordering(
            faer_lu::Ordering::Colamd,
        ))),
        "faer-metis" => Ok(Box::new(faer_lu::FaerLu::with_ordering(
            faer_lu::Ordering::Metis,
        ))),
        #[cfg(feature = "umfpack")]
        "umfpack" => Ok(Box::new(umfpack::Umfpack::new())),
        name if multigrid::NAMES.contains(&name) => Err(LinearSolverError::Backend {
            solver: "multigrid",
            detail: format!(
                "`{name}` needs the mesh levels (a dof map, `discretisation::linear_solver`) \
                 and is not combined with `+sc`"
            ),
        }),
        _ => Err(LinearSolverError::Unknown(
            name.to_string(),
            available_solvers().join(", "),
        )),
    }
}
