//! faer's sparse LU (minimal version; the tuned one comes from the `lu` branch).
use std::sync::Arc;
use std::time::Instant;

use faer::linalg::solvers::SolveCore;
use faer::sparse::linalg::solvers::{Lu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};

use super::{LinearSolver, LinearSolverError, SolverTimings};
use crate::sparse::{CscMatrix, SparsityPattern};

#[derive(Default)]
pub struct FaerLu {
    symbolic: Option<(Arc<SparsityPattern>, SymbolicLu<usize>)>,
    lu: Option<Lu<usize, f64>>,
    timings: SolverTimings,
}

impl FaerLu {
    pub fn new() -> Self {
        Self::default()
    }
}

impl LinearSolver for FaerLu {
    fn name(&self) -> &'static str {
        "faer"
    }
    fn factor(&mut self, a: &CscMatrix) -> Result<(), LinearSolverError> {
        let n = a.n();
        let sym = SymbolicSparseColMatRef::new_checked(n, n, a.pattern.col_ptr(), None, a.pattern.row_idx());
        let t = Instant::now();
        let reuse = matches!(&self.symbolic, Some((p, _)) if Arc::ptr_eq(p, &a.pattern));
        if !reuse {
            let s = SymbolicLu::try_new(sym).map_err(|e| LinearSolverError::Backend { solver: "faer", detail: format!("{e:?}") })?;
            self.symbolic = Some((a.pattern.clone(), s));
        }
        self.timings.symbolic_s = if reuse { 0.0 } else { t.elapsed().as_secs_f64() };
        let t = Instant::now();
        let mat = SparseColMatRef::new(sym, &a.values);
        let s = self.symbolic.as_ref().unwrap().1.clone();
        let lu = Lu::try_new_with_symbolic(s, mat).map_err(|e| LinearSolverError::Singular { solver: "faer", detail: format!("{e:?}") })?;
        self.lu = Some(lu);
        self.timings.numeric_s = t.elapsed().as_secs_f64();
        Ok(())
    }
    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        let lu = self.lu.as_ref().ok_or(LinearSolverError::NotFactored { solver: "faer" })?;
        let t = Instant::now();
        let n = rhs.len();
        let m = faer::MatMut::from_column_major_slice_mut(rhs, n, 1);
        lu.solve_in_place_with_conj(faer::Conj::No, m);
        self.timings.solve_s = t.elapsed().as_secs_f64();
        Ok(())
    }
    fn timings(&self) -> SolverTimings {
        self.timings
    }
}
