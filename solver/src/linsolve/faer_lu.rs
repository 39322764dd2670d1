//! faer's sparse LU (placeholder until implemented).
use super::{LinearSolver, LinearSolverError, SolverTimings};
use crate::sparse::CscMatrix;

pub struct FaerLu;
impl FaerLu {
    pub fn new() -> Self {
        FaerLu
    }
}
impl Default for FaerLu {
    fn default() -> Self {
        Self::new()
    }
}
impl LinearSolver for FaerLu {
    fn name(&self) -> &'static str {
        "faer"
    }
    fn factor(&mut self, _a: &CscMatrix) -> Result<(), LinearSolverError> {
        unimplemented!()
    }
    fn solve_in_place(&mut self, _rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        unimplemented!()
    }
    fn timings(&self) -> SolverTimings {
        SolverTimings::default()
    }
}
