//! Global assembly of residuals and Jacobians from cell kernels.
//!
//! The sparsity pattern is built once per mesh and dof map, together with a scatter table
//! that gives, for every cell and every local (row, column) pair, the position of that entry
//! in the CSC value array: filling the matrix then needs no search.
//!
//! With more than one thread ([`crate::threads`]) the cells are taken in rounds: the kernels
//! of a round's cells are evaluated in parallel into per-cell buffers, then the buffers are
//! added into the global residual and matrix serially, in cell order. Every global entry
//! thus receives the same contributions in the same order as in the serial loop, so the
//! result is bit-identical for any thread count (the kernels dominate the cost; the
//! scatter is a few additions per local entry).
//!
//! Constrained dofs (Dirichlet values, the pinned pressure) are handled by row replacement:
//! their rows receive no cell contributions, a one on the diagonal, and a zero residual —
//! Newton starts from a vector that already satisfies the constraints, so every correction
//! keeps them.

use std::sync::Arc;

use rayon::prelude::*;

use crate::fem::cell_map::{CellGeometry, PointGeometry};
use crate::fem::dofmap::DofMap;
use crate::fem::mesh::QuadMesh;
use crate::fem::quadrature::QuadratureRule;
use crate::sparse::{CscMatrix, SparsityPattern};

/// What a cell kernel sees of its cell.
pub struct CellContext<'a> {
    pub cell: usize,
    pub points: &'a [PointGeometry],
    /// Q2 values at the points (same for every cell).
    pub q2_values: &'a [[f64; 9]],
    /// Centre of the cell for the non-parametric P1 basis.
    pub centre: [f64; 2],
    /// The cell's local values of the previous state (time stepping); empty when none.
    pub old: &'a [f64],
    /// Which terms of the residual to evaluate ([`Terms`]).
    pub terms: Terms,
}

/// The terms of a residual R(x) = R_impl(x) + R_expl, split by whether they depend on the
/// unknown x. In a θ-step (thesis §2.7, SPEC §2) the explicit part holds everything
/// evaluated at the old state (−ρ/k M uⁿ + (1 − θ) F(uⁿ, fⁿ)) and the data (−θ fⁿ⁺¹): it is
/// the same for every Newton
/// iterate of the step, so it is assembled once per step ([`Assembler::explicit_residual`])
/// instead of at every residual evaluation. Kernels that can split say so
/// ([`CellKernel::splits_explicit_terms`]); the others only ever see [`Terms::All`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Terms {
    /// The whole residual (and Jacobian).
    All,
    /// The terms that depend on x (and the whole Jacobian: the others have none).
    Implicit,
    /// The terms that do not depend on x (no Jacobian is asked for).
    Explicit,
}

/// A term of the weak form restricted to one cell: it gives its local residual and, when
/// asked, its local Jacobian ∂R_i/∂x_j (row-major, `local_len()²`).
pub trait CellKernel: Sync {
    fn local_len(&self) -> usize;
    fn evaluate(&self, ctx: &CellContext, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>);
    /// Whether [`CellContext::terms`] other than [`Terms::All`] are honoured; if not, the
    /// assembler evaluates the whole residual every time.
    fn splits_explicit_terms(&self) -> bool {
        false
    }
}

/// Assembles kernels over a fixed mesh and dof map.
pub struct Assembler {
    pub dofs: DofMap,
    pub geometry: CellGeometry,
    pub pattern: Arc<SparsityPattern>,
    cell_dofs: Vec<usize>,
    scatter: Vec<u32>,
    diagonal: Vec<usize>,
    constrained: Vec<bool>,
    /// Threads of the cell loop; `None`: [`crate::threads::count`] at each call.
    threads: Option<usize>,
}

/// Cells per thread in one round of the parallel cell loop: large enough that rayon's task
/// overhead is small against the kernels, small enough that the round's local Jacobians
/// (48² values per cell for the elastic model) stay in the caches' reach.
const CELLS_PER_THREAD: usize = 128;

impl Assembler {
    /// Builds the pattern, the scatter table and the geometry for the rule `rule`.
    pub fn new(mesh: &QuadMesh, dofs: DofMap, rule: QuadratureRule) -> Self {
        let nloc = dofs.local_len();
        let nc = dofs.n_cells;
        let mut cell_dofs = vec![0; nc * nloc];
        for c in 0..nc {
            dofs.cell_dofs(c, &mut cell_dofs[c * nloc..(c + 1) * nloc]);
        }
        // Dof → cells incidence (CSR), so that each column is built from the cells of its
        // dof alone: a marker array deduplicates rows, and a second marker array maps a
        // row to its position while the scatter table is filled — no search, no sort of
        // long lists.
        let n = dofs.n_dofs;
        let mut cells_ptr = vec![0usize; n + 1];
        for &g in &cell_dofs {
            cells_ptr[g + 1] += 1;
        }
        for i in 0..n {
            cells_ptr[i + 1] += cells_ptr[i];
        }
        let mut fill = cells_ptr.clone();
        let mut cells_of = vec![(0usize, 0usize); cell_dofs.len()];
        for c in 0..nc {
            for (k, &g) in cell_dofs[c * nloc..(c + 1) * nloc].iter().enumerate() {
                cells_of[fill[g]] = (c, k);
                fill[g] += 1;
            }
        }
        let mut marker = vec![usize::MAX; n];
        let mut col_ptr = Vec::with_capacity(n + 1);
        col_ptr.push(0);
        let mut row_idx = Vec::new();
        for j in 0..n {
            let start = row_idx.len();
            // the diagonal is always present (constraint rows need it)
            marker[j] = j;
            row_idx.push(j);
            for &(c, _) in &cells_of[cells_ptr[j]..cells_ptr[j + 1]] {
                for &i in &cell_dofs[c * nloc..(c + 1) * nloc] {
                    if marker[i] != j {
                        marker[i] = j;
                        row_idx.push(i);
                    }
                }
            }
            row_idx[start..].sort_unstable();
            col_ptr.push(row_idx.len());
        }
        let pattern = SparsityPattern::from_raw(n, col_ptr, row_idx);
        assert!(
            pattern.nnz() < u32::MAX as usize,
            "scatter table uses u32 positions"
        );
        let mut scatter = vec![0u32; nc * nloc * nloc];
        let mut position_of_row = vec![0u32; n];
        let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
        for j in 0..n {
            for k in cp[j]..cp[j + 1] {
                position_of_row[ri[k]] = k as u32;
            }
            for &(c, jl) in &cells_of[cells_ptr[j]..cells_ptr[j + 1]] {
                for (il, &i) in cell_dofs[c * nloc..(c + 1) * nloc].iter().enumerate() {
                    scatter[(c * nloc + il) * nloc + jl] = position_of_row[i];
                }
            }
        }
        let diagonal = (0..dofs.n_dofs)
            .map(|i| pattern.position(i, i).expect("diagonal in pattern"))
            .collect();
        let geometry = CellGeometry::new(mesh, rule);
        Self {
            dofs,
            geometry,
            pattern: Arc::new(pattern),
            cell_dofs,
            scatter,
            diagonal,
            constrained: vec![false; n],
            threads: None,
        }
    }

    /// Fixes the threads of the cell loop (`None`: [`crate::threads::count`] at each call).
    pub fn set_threads(&mut self, threads: Option<usize>) {
        self.threads = threads.map(|t| t.max(1));
    }

    pub fn n_dofs(&self) -> usize {
        self.dofs.n_dofs
    }

    /// Marks the rows of these dofs as constrained (Dirichlet / pinned).
    pub fn set_constrained(&mut self, dofs: &[usize]) {
        self.constrained.iter_mut().for_each(|c| *c = false);
        for &d in dofs {
            self.constrained[d] = true;
        }
    }

    /// Sets the components of the constrained dofs to zero.
    pub fn zero_constrained(&self, v: &mut [f64]) {
        for (x, &c) in v.iter_mut().zip(&self.constrained) {
            if c {
                *x = 0.0;
            }
        }
    }

    pub fn is_constrained(&self, dof: usize) -> bool {
        self.constrained[dof]
    }

    /// Global dofs of cell `c`.
    pub fn cell_dofs(&self, c: usize) -> &[usize] {
        let nloc = self.dofs.local_len();
        &self.cell_dofs[c * nloc..(c + 1) * nloc]
    }

    fn context<'a>(&'a self, c: usize, old: &'a [f64], terms: Terms) -> CellContext<'a> {
        CellContext {
            cell: c,
            points: self.geometry.cell(c),
            q2_values: &self.geometry.tables.values,
            centre: self.geometry.centres[c],
            old,
            terms,
        }
    }

    /// Gathers x and `old` for cell `c` into the scratch vectors and evaluates the kernel's
    /// `terms` into `r_loc` (and `j_loc`), both zeroed first.
    #[allow(clippy::too_many_arguments)]
    fn evaluate_cell(
        &self,
        kernel: &dyn CellKernel,
        c: usize,
        x: &[f64],
        old: &[f64],
        terms: Terms,
        x_loc: &mut Vec<f64>,
        old_loc: &mut Vec<f64>,
        r_loc: &mut [f64],
        j_loc: Option<&mut [f64]>,
    ) {
        self.gather(c, x, x_loc);
        self.gather(c, old, old_loc);
        r_loc.iter_mut().for_each(|v| *v = 0.0);
        let mut jac = j_loc;
        if let Some(j) = jac.as_deref_mut() {
            j.iter_mut().for_each(|v| *v = 0.0);
        }
        kernel.evaluate(&self.context(c, old_loc, terms), x_loc, r_loc, jac);
    }

    /// Gathers the local values of `global` for cell `c` (nothing when `global` is empty).
    fn gather(&self, c: usize, global: &[f64], local: &mut Vec<f64>) {
        local.clear();
        if !global.is_empty() {
            local.extend(self.cell_dofs(c).iter().map(|&g| global[g]));
        }
    }

    /// The global residual R(x) (constrained rows are zero).
    pub fn residual(&self, kernel: &dyn CellKernel, x: &[f64], r: &mut [f64]) {
        self.residual_with_old(kernel, x, &[], r)
    }

    /// R(x) for a kernel that also reads a previous state `old` (a θ-step).
    pub fn residual_with_old(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        r: &mut [f64],
    ) {
        self.residual_unconstrained(kernel, x, old, r);
        for (i, &c) in self.constrained.iter().enumerate() {
            if c {
                r[i] = 0.0;
            }
        }
    }

    /// R(x) with the rows of constrained dofs kept: tested with a discrete function that is
    /// one on a boundary part, it gives the force on that part (the volume formulation of
    /// drag and lift, Babuška & Miller 1984; John 2004 for the DFG benchmark).
    pub fn residual_unconstrained(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        r: &mut [f64],
    ) {
        self.residual_terms(kernel, x, old, Terms::All, r);
    }

    /// [`Self::residual_unconstrained`] from the cells `cells` alone (in increasing order):
    /// the rows of the dofs whose cells are all among them are the whole residual's, bit for
    /// bit (the same contributions in the same order); the others are partial.
    pub fn residual_unconstrained_on_cells(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        cells: &[usize],
        r: &mut [f64],
    ) {
        let nloc = self.dofs.local_len();
        assert_eq!(kernel.local_len(), nloc);
        debug_assert!(
            cells.windows(2).all(|w| w[0] < w[1]),
            "cells in increasing order"
        );
        r.iter_mut().for_each(|v| *v = 0.0);
        let (mut x_loc, mut old_loc) = (Vec::with_capacity(nloc), Vec::with_capacity(nloc));
        let mut r_loc = vec![0.0; nloc];
        for &c in cells {
            let (xl, ol) = (&mut x_loc, &mut old_loc);
            self.evaluate_cell(kernel, c, x, old, Terms::All, xl, ol, &mut r_loc, None);
            for (&g, v) in self.cell_dofs(c).iter().zip(&r_loc) {
                r[g] += v;
            }
        }
    }

    /// The terms of R that do not depend on the unknowns ([`Terms::Explicit`]), with the rows
    /// of constrained dofs kept, for [`Self::residual_with_explicit`] and
    /// [`Self::residual_and_jacobian_with_explicit`]; `None` if the kernel does not split
    /// its terms.
    pub fn explicit_residual(&self, kernel: &dyn CellKernel, old: &[f64]) -> Option<Vec<f64>> {
        if !kernel.splits_explicit_terms() {
            return None;
        }
        assert_eq!(old.len(), self.n_dofs(), "the old state of every dof");
        let mut r = vec![0.0; self.n_dofs()];
        // the kernel reads no unknowns for these terms: `old` stands in for x
        self.residual_terms(kernel, old, old, Terms::Explicit, &mut r);
        Some(r)
    }

    /// R(x) = R_impl(x) + `explicit` (from [`Self::explicit_residual`]), constrained rows zero:
    /// the same as [`Self::residual_with_old`] with the old state's terms assembled once.
    pub fn residual_with_explicit(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        explicit: &[f64],
        r: &mut [f64],
    ) {
        self.residual_terms(kernel, x, &[], Terms::Implicit, r);
        r.iter_mut().zip(explicit).for_each(|(a, b)| *a += b);
        self.zero_constrained(r);
    }

    /// Σ over the cells of the kernel's `terms`, every row kept.
    fn residual_terms(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        terms: Terms,
        r: &mut [f64],
    ) {
        r.iter_mut().for_each(|v| *v = 0.0);
        self.cell_loop(kernel, x, old, terms, false, |_, ld, r_loc, _| {
            for (k, &g) in ld.iter().enumerate() {
                r[g] += r_loc[k];
            }
        });
    }

    /// Gathers x (and `old`) for every cell, evaluates the kernel, and hands the local
    /// residual (and Jacobian, when `want_jacobian`) to `sink` with the cell's global dofs,
    /// in cell order whatever the number of threads.
    fn cell_loop(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        terms: Terms,
        want_jacobian: bool,
        mut sink: impl FnMut(usize, &[usize], &[f64], &[f64]),
    ) {
        let nloc = self.dofs.local_len();
        assert_eq!(kernel.local_len(), nloc);
        let nc = self.dofs.n_cells;
        let threads = self.threads.unwrap_or_else(crate::threads::count);
        let jlen = if want_jacobian { nloc * nloc } else { 0 };
        if threads > 1 && nc >= 2 * CELLS_PER_THREAD {
            // rounds of `round` cells: kernels in parallel, then the serial, ordered sink
            let round = (threads * CELLS_PER_THREAD).min(nc);
            let mut r_buf = vec![0.0; round * nloc];
            let mut j_buf = vec![0.0; round * jlen];
            for first in (0..nc).step_by(round) {
                let cells = round.min(nc - first);
                let evaluate = |(k, (r_loc, j_loc)): (usize, (&mut [f64], &mut [f64])),
                                x_loc: &mut Vec<f64>,
                                old_loc: &mut Vec<f64>| {
                    let jac = want_jacobian.then_some(j_loc);
                    self.evaluate_cell(
                        kernel,
                        first + k,
                        x,
                        old,
                        terms,
                        x_loc,
                        old_loc,
                        r_loc,
                        jac,
                    );
                };
                let scratch = || (Vec::with_capacity(nloc), Vec::with_capacity(nloc));
                let r_cells = r_buf[..cells * nloc].par_chunks_mut(nloc);
                if want_jacobian {
                    r_cells
                        .zip(j_buf[..cells * jlen].par_chunks_mut(jlen))
                        .enumerate()
                        .with_min_len(CELLS_PER_THREAD / 4)
                        .for_each_init(scratch, |(xl, ol), item| evaluate(item, xl, ol));
                } else {
                    r_cells
                        .enumerate()
                        .with_min_len(CELLS_PER_THREAD / 4)
                        .for_each_init(scratch, |(xl, ol), (k, r_loc)| {
                            evaluate((k, (r_loc, &mut [])), xl, ol)
                        });
                }
                for k in 0..cells {
                    let c = first + k;
                    sink(
                        c,
                        self.cell_dofs(c),
                        &r_buf[k * nloc..(k + 1) * nloc],
                        &j_buf[k * jlen..(k + 1) * jlen],
                    );
                }
            }
            return;
        }
        let (mut x_loc, mut old_loc) = (Vec::with_capacity(nloc), Vec::with_capacity(nloc));
        let mut r_loc = vec![0.0; nloc];
        let mut j_loc = vec![0.0; jlen];
        for c in 0..nc {
            let jac = want_jacobian.then_some(j_loc.as_mut_slice());
            let (xl, ol) = (&mut x_loc, &mut old_loc);
            self.evaluate_cell(kernel, c, x, old, terms, xl, ol, &mut r_loc, jac);
            sink(c, self.cell_dofs(c), &r_loc, &j_loc);
        }
    }

    /// The global residual R(x) and Jacobian ∂R/∂x, written into `jac` (whose pattern must
    /// be `self.pattern`).
    pub fn residual_and_jacobian(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        r: &mut [f64],
        jac: &mut CscMatrix,
    ) {
        self.residual_and_jacobian_with_old(kernel, x, &[], r, jac)
    }

    /// Residual and Jacobian for a kernel that also reads a previous state `old`.
    pub fn residual_and_jacobian_with_old(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        r: &mut [f64],
        jac: &mut CscMatrix,
    ) {
        self.residual_and_jacobian_terms(kernel, x, old, Terms::All, None, r, jac);
    }

    /// [`Self::residual_with_explicit`] and the Jacobian (which the explicit terms do not
    /// enter).
    pub fn residual_and_jacobian_with_explicit(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        explicit: &[f64],
        r: &mut [f64],
        jac: &mut CscMatrix,
    ) {
        self.residual_and_jacobian_terms(kernel, x, &[], Terms::Implicit, Some(explicit), r, jac);
    }

    /// The kernel's `terms` and Jacobian, plus `explicit` if given, in the constrained form.
    #[allow(clippy::too_many_arguments)]
    fn residual_and_jacobian_terms(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        terms: Terms,
        explicit: Option<&[f64]>,
        r: &mut [f64],
        jac: &mut CscMatrix,
    ) {
        let nloc = self.dofs.local_len();
        assert!(Arc::ptr_eq(&jac.pattern, &self.pattern));
        r.iter_mut().for_each(|v| *v = 0.0);
        jac.values.iter_mut().for_each(|v| *v = 0.0);
        let values = &mut jac.values;
        self.cell_loop(kernel, x, old, terms, true, |c, ld, r_loc, j_loc| {
            let sc = &self.scatter[c * nloc * nloc..(c + 1) * nloc * nloc];
            for (i, &gi) in ld.iter().enumerate() {
                if self.constrained[gi] {
                    continue;
                }
                r[gi] += r_loc[i];
                let row = &j_loc[i * nloc..(i + 1) * nloc];
                let pos = &sc[i * nloc..(i + 1) * nloc];
                for (v, &p) in row.iter().zip(pos) {
                    values[p as usize] += v;
                }
            }
        });
        // added after the cells, as in `residual_with_explicit`: the two give the same bits
        if let Some(e) = explicit {
            r.iter_mut().zip(e).for_each(|(a, b)| *a += b);
        }
        for (i, &c) in self.constrained.iter().enumerate() {
            if c {
                r[i] = 0.0;
                jac.values[self.diagonal[i]] = 1.0;
            }
        }
    }

    /// A zero matrix on this assembler's pattern.
    pub fn new_matrix(&self) -> CscMatrix {
        CscMatrix::zeros(self.pattern.clone())
    }
}

/// The largest difference between a kernel's analytic local Jacobian at `x` and the central
/// finite differences of its residual (thesis eq. (2.8.4), step `eps`), relative to the
/// largest Jacobian entry; with the residual at `x`. For the kernels' own tests.
#[cfg(test)]
pub(crate) fn relative_fd_mismatch(
    kernel: &dyn CellKernel,
    ctx: &CellContext,
    x: &[f64],
    eps: f64,
) -> (f64, Vec<f64>) {
    let n = kernel.local_len();
    let mut r = vec![0.0; n];
    let mut jac = vec![0.0; n * n];
    kernel.evaluate(ctx, x, &mut r, Some(&mut jac));
    let scale = jac.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut worst: f64 = 0.0;
    for j in 0..n {
        let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
        xp[j] += eps;
        xm[j] -= eps;
        let (mut rp, mut rm) = (vec![0.0; n], vec![0.0; n]);
        kernel.evaluate(ctx, &xp, &mut rp, None);
        kernel.evaluate(ctx, &xm, &mut rm, None);
        for i in 0..n {
            let fd = (rp[i] - rm[i]) / (2.0 * eps);
            worst = worst.max((fd - jac[i * n + j]).abs());
        }
    }
    (worst / scale, r)
}

/// A non-trivial state x and old state of `n` unknowns for the assembly tests (values of
/// both signs, no pattern that a kernel could cancel).
#[cfg(test)]
pub(crate) fn sample_states(n: usize) -> (Vec<f64>, Vec<f64>) {
    let x = (0..n)
        .map(|i| ((i * 37 % 101) as f64 - 50.0) * 0.013)
        .collect();
    let old = (0..n)
        .map(|i| ((i * 11 % 29) as f64 - 14.0) * 0.07)
        .collect();
    (x, old)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::dofmap::FieldSet;
    use crate::flow::navier_stokes::{NavierStokes, ViscousForm};

    /// The parallel cell loop adds the same contributions in the same order as the serial
    /// one, so residual and Jacobian agree bit for bit, with and without an old state, and
    /// with a number of cells that is not a multiple of a round.
    #[test]
    fn parallel_assembly_is_bit_identical_to_the_serial_one() {
        crate::threads::set(2).unwrap();
        // level 5: 1024 cells, more than two rounds of 2 × 128 cells and a partial one
        // (distorted, so that every cell's kernel differs)
        let (mut asm, x, old) = flow_assembler(5);
        let n = asm.n_dofs();
        let f = |p: [f64; 2]| [p[0].sin(), p[1] * p[0]];
        let steady = NavierStokes::steady(0.01, true, ViscousForm::Symmetric, Some(&f));
        let theta_step = NavierStokes {
            theta: 0.5,
            inv_dt: 3.0,
            ..NavierStokes::steady(0.01, true, ViscousForm::Symmetric, Some(&f))
        };
        let assemble = |asm: &Assembler, kernel: &NavierStokes, old: &[f64]| {
            let mut r = vec![0.0; n];
            let mut jac = asm.new_matrix();
            asm.residual_and_jacobian_with_old(kernel, &x, old, &mut r, &mut jac);
            let mut r_only = vec![0.0; n];
            asm.residual_with_old(kernel, &x, old, &mut r_only);
            (r, jac.values, r_only)
        };
        // a θ-step (reads the old state) and the steady operator (no old state)
        for (kernel, old) in [(&theta_step, &old[..]), (&steady, &[])] {
            asm.set_threads(Some(1));
            let serial = assemble(&asm, kernel, old);
            asm.set_threads(Some(2));
            let parallel = assemble(&asm, kernel, old);
            asm.set_threads(Some(3));
            let three = assemble(&asm, kernel, old);
            // the residual of the Jacobian pass is the residual pass' (same kernel calls)
            assert_eq!(serial.0, serial.2);
            assert!(serial.1.iter().any(|&v| v != 0.0 && v != 1.0));
            for other in [&parallel, &three] {
                assert!(serial
                    .0
                    .iter()
                    .zip(&other.0)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                assert!(serial
                    .1
                    .iter()
                    .zip(&other.1)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
                assert!(serial
                    .2
                    .iter()
                    .zip(&other.2)
                    .all(|(a, b)| a.to_bits() == b.to_bits()));
            }
        }
    }

    /// The flow's assembler on the distorted unit square at `level` (every cell's kernel
    /// differs) with three constrained dofs, and the sample states.
    fn flow_assembler(level: usize) -> (Assembler, Vec<f64>, Vec<f64>) {
        let mesh = QuadMesh::distorted_unit_square(level);
        let dofs = DofMap::new(&mesh, &FieldSet::flow());
        let mut asm = Assembler::new(&mesh, dofs, QuadratureRule::gauss_square(3));
        let n = asm.n_dofs();
        asm.set_constrained(&[0, 7, n / 2]);
        let (x, old) = sample_states(n);
        (asm, x, old)
    }

    /// A θ-step's residual from its implicit terms and the explicit ones assembled once
    /// (the old state's, the data's) equals the whole residual evaluated at once, up to the
    /// rounding of the different order of the sums, and the Jacobian is the same bit for bit
    /// (the explicit terms have none); the explicit part is independent of x.
    #[test]
    fn explicit_terms_assembled_once_give_the_whole_residual() {
        let (asm, x, old) = flow_assembler(3);
        let n = asm.n_dofs();
        let f = |p: [f64; 2]| [p[0].sin(), p[1] * p[0]];
        let g = |p: [f64; 2]| [p[1].cos(), -p[0]];
        for (theta, inv_dt, viscous, convection) in [
            (0.5, 3.0, ViscousForm::Symmetric, true),
            (1.0, 200.0, ViscousForm::Symmetric, true),
            (1.0, 0.0, ViscousForm::Symmetric, true),
            (0.5, 3.0, ViscousForm::Gradient, true),
            (0.5, 3.0, ViscousForm::Gradient, false),
        ] {
            let kernel = NavierStokes {
                theta,
                inv_dt,
                rho: 1.3,
                forcing_old: Some(&g),
                ..NavierStokes::steady(0.01, convection, viscous, Some(&f))
            };
            let explicit = asm
                .explicit_residual(&kernel, &old)
                .expect("the flow splits");
            let mut whole = vec![0.0; n];
            let mut split = vec![0.0; n];
            asm.residual_with_old(&kernel, &x, &old, &mut whole);
            asm.residual_with_explicit(&kernel, &x, &explicit, &mut split);
            let scale = whole.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = whole
                .iter()
                .zip(&split)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                worst <= 1e-13 * scale && scale > 1e-2,
                "θ = {theta}, 1/k = {inv_dt}, {viscous:?}, convection {convection}: {worst:.1e} \
                 against |R| = {scale:.1e}"
            );
            assert!(asm.is_constrained(7) && split[7] == 0.0);
            let (mut jac_whole, mut jac_split) = (asm.new_matrix(), asm.new_matrix());
            let mut r_jac = vec![0.0; n];
            asm.residual_and_jacobian_with_old(&kernel, &x, &old, &mut whole, &mut jac_whole);
            asm.residual_and_jacobian_with_explicit(
                &kernel,
                &x,
                &explicit,
                &mut r_jac,
                &mut jac_split,
            );
            assert_eq!(jac_whole.values, jac_split.values);
            assert_eq!(r_jac, split, "the same sums in the same order");
            // the explicit part reads no unknowns: the same from another x
            let mut moved = vec![0.0; n];
            let y: Vec<f64> = x.iter().map(|v| 2.0 * v - 0.3).collect();
            asm.residual_with_old(&kernel, &y, &old, &mut whole);
            asm.residual_with_explicit(&kernel, &y, &explicit, &mut moved);
            let worst = whole
                .iter()
                .zip(&moved)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(worst <= 1e-13 * scale, "at another x: {worst:.1e}");
        }
    }
}
