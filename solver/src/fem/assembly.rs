//! Global assembly of residuals and Jacobians from cell kernels.
//!
//! The sparsity pattern is built once per mesh and dof map, together with a scatter table
//! that gives, for every cell and every local (row, column) pair, the position of that entry
//! in the CSC value array: filling the matrix then needs no search.
//!
//! Constrained dofs (Dirichlet values, the pinned pressure) are handled by row replacement:
//! their rows receive no cell contributions, a one on the diagonal, and a zero residual —
//! Newton starts from a vector that already satisfies the constraints, so every correction
//! keeps them.

use std::sync::Arc;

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
}

/// A term of the weak form restricted to one cell: it gives its local residual and, when
/// asked, its local Jacobian ∂R_i/∂x_j (row-major, `local_len()²`).
pub trait CellKernel: Sync {
    fn local_len(&self) -> usize;
    fn evaluate(&self, ctx: &CellContext, x: &[f64], r: &mut [f64], jac: Option<&mut [f64]>);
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
}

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
        }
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

    pub fn is_constrained(&self, dof: usize) -> bool {
        self.constrained[dof]
    }

    /// Global dofs of cell `c`.
    pub fn cell_dofs(&self, c: usize) -> &[usize] {
        let nloc = self.dofs.local_len();
        &self.cell_dofs[c * nloc..(c + 1) * nloc]
    }

    fn context<'a>(&'a self, c: usize, old: &'a [f64]) -> CellContext<'a> {
        CellContext {
            cell: c,
            points: self.geometry.cell(c),
            q2_values: &self.geometry.tables.values,
            centre: self.geometry.centres[c],
            old,
        }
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
        r.iter_mut().for_each(|v| *v = 0.0);
        self.cell_loop(kernel, x, old, false, |_, ld, r_loc, _| {
            for (k, &g) in ld.iter().enumerate() {
                r[g] += r_loc[k];
            }
        });
    }

    /// Gathers x (and `old`) for every cell, evaluates the kernel, and hands the local
    /// residual (and Jacobian, when `want_jacobian`) to `sink` with the cell's global dofs.
    fn cell_loop(
        &self,
        kernel: &dyn CellKernel,
        x: &[f64],
        old: &[f64],
        want_jacobian: bool,
        mut sink: impl FnMut(usize, &[usize], &[f64], &[f64]),
    ) {
        let nloc = self.dofs.local_len();
        assert_eq!(kernel.local_len(), nloc);
        let mut x_loc = vec![0.0; nloc];
        let mut r_loc = vec![0.0; nloc];
        let mut j_loc = vec![0.0; if want_jacobian { nloc * nloc } else { 0 }];
        let mut old_loc = Vec::with_capacity(nloc);
        for c in 0..self.dofs.n_cells {
            let ld = self.cell_dofs(c);
            for (k, &g) in ld.iter().enumerate() {
                x_loc[k] = x[g];
            }
            self.gather(c, old, &mut old_loc);
            r_loc.iter_mut().for_each(|v| *v = 0.0);
            j_loc.iter_mut().for_each(|v| *v = 0.0);
            let jac = want_jacobian.then_some(j_loc.as_mut_slice());
            kernel.evaluate(&self.context(c, &old_loc), &x_loc, &mut r_loc, jac);
            sink(c, ld, &r_loc, &j_loc);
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
        let nloc = self.dofs.local_len();
        assert!(Arc::ptr_eq(&jac.pattern, &self.pattern));
        r.iter_mut().for_each(|v| *v = 0.0);
        jac.values.iter_mut().for_each(|v| *v = 0.0);
        let values = &mut jac.values;
        self.cell_loop(kernel, x, old, true, |c, ld, r_loc, j_loc| {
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
