//! Static condensation of cell-interior dofs in front of any direct solver.
//!
//! The Q2 centre node's basis function vanishes on the cell boundary, so its dofs couple only
//! with the dofs of their own cell (`element::Q2_CENTRE`). Writing a cell's dofs as interior
//! `c` and exterior `r`, the system splits cell by cell and the interior unknowns can be
//! eliminated before the global factorisation (Wilson 1974, "The static condensation
//! algorithm", IJNME 8):
//!
//! ```text
//!   S = A_rr − Σ_cells A_rc A_cc⁻¹ A_cr,     S x_r = b_r − Σ_cells A_rc A_cc⁻¹ b_c,
//!   x_c = A_cc⁻¹ (b_c − A_cr x_r)            (per cell).
//! ```
//!
//! The wrapper takes the full matrix, so Newton and the assembly stay unaware of it; the
//! interior blocks are small (2×2 for the flow, 6×6 for the full model) and inverted densely.

use std::sync::Arc;
use std::time::Instant;

use nalgebra::DMatrix;

use super::{LinearSolver, LinearSolverError, SolverTimings};
use crate::sparse::{CscMatrix, SparsityPattern};

/// Interior and exterior dofs of every cell.
#[derive(Debug, Clone)]
pub struct CellBlocks {
    pub n_interior: usize,
    pub n_exterior: usize,
    /// `interior[c * n_interior + k]`
    pub interior: Vec<usize>,
    /// `exterior[c * n_exterior + k]`
    pub exterior: Vec<usize>,
}

impl CellBlocks {
    pub fn n_cells(&self) -> usize {
        self.interior.len() / self.n_interior.max(1)
    }

    /// The dofs of an `n`-dof system that the condensed system keeps (every dof that is not
    /// cell-interior), in increasing order: `kept[k]` is the full dof of condensed dof `k`.
    pub fn kept_dofs(&self, n: usize) -> Vec<usize> {
        let mut interior = vec![false; n];
        for &i in &self.interior {
            interior[i] = true;
        }
        (0..n).filter(|&d| !interior[d]).collect()
    }
}

/// The positions built once per sparsity pattern.
struct Plan {
    full: Arc<SparsityPattern>,
    /// full dof → reduced dof (usize::MAX for interior dofs)
    reduced_of: Vec<usize>,
    reduced: Arc<SparsityPattern>,
    /// (full value position, reduced value position) for every entry of A_rr
    copy: Vec<(usize, usize)>,
    /// per cell: positions of A_cc (ni·ni), A_cr (ni·ne), A_rc (ne·ni) in the full values
    cc: Vec<usize>,
    cr: Vec<usize>,
    rc: Vec<usize>,
    /// per cell: positions of the ne·ne Schur update in the reduced values
    s: Vec<usize>,
}

pub struct StaticCondensation {
    inner: Box<dyn LinearSolver>,
    blocks: Arc<CellBlocks>,
    plan: Option<Plan>,
    /// per cell: A_cc⁻¹ (ni·ni, row-major), A_cr (ni·ne), W = A_rc A_cc⁻¹ (ne·ni)
    cc_inv: Vec<f64>,
    cr: Vec<f64>,
    w: Vec<f64>,
    reduced: Option<CscMatrix>,
    timings: SolverTimings,
}

impl StaticCondensation {
    pub fn new(inner: Box<dyn LinearSolver>, blocks: Arc<CellBlocks>) -> Self {
        Self {
            inner,
            blocks,
            plan: None,
            cc_inv: Vec::new(),
            cr: Vec::new(),
            w: Vec::new(),
            reduced: None,
            timings: SolverTimings::default(),
        }
    }

    /// The condensed matrix S of the last factorisation.
    pub fn reduced_matrix(&self) -> Option<&CscMatrix> {
        self.reduced.as_ref()
    }

    /// Size of the condensed system of the last factorisation.
    pub fn reduced_n(&self) -> Option<usize> {
        self.reduced.as_ref().map(|m| m.n())
    }

    fn build_plan(&self, full: &Arc<SparsityPattern>) -> Result<Plan, LinearSolverError> {
        let b = &self.blocks;
        let n = full.n();
        let mut reduced_of = vec![0usize; n];
        for &i in &b.interior {
            reduced_of[i] = usize::MAX;
        }
        let mut nr = 0;
        for r in reduced_of.iter_mut() {
            if *r != usize::MAX {
                *r = nr;
                nr += 1;
            }
        }
        let (cp, ri) = (full.col_ptr(), full.row_idx());
        let mut col_ptr = Vec::with_capacity(nr + 1);
        let mut row_idx = Vec::new();
        let mut copy = Vec::new();
        col_ptr.push(0);
        for j in 0..n {
            if reduced_of[j] == usize::MAX {
                continue;
            }
            for k in cp[j]..cp[j + 1] {
                let r = reduced_of[ri[k]];
                if r != usize::MAX {
                    copy.push((k, row_idx.len()));
                    row_idx.push(r);
                }
            }
            col_ptr.push(row_idx.len());
        }
        let reduced = SparsityPattern::from_raw(nr, col_ptr, row_idx);
        let missing = || LinearSolverError::Backend {
            solver: "condensation",
            detail: "cell blocks do not match the matrix pattern".into(),
        };
        // full value position → reduced value position (for the Schur update)
        let mut reduced_pos = vec![usize::MAX; full.nnz()];
        for &(f, r) in &copy {
            reduced_pos[f] = r;
        }
        let (ni, ne) = (b.n_interior, b.n_exterior);
        let nc = b.n_cells();
        let mut cc = Vec::with_capacity(nc * ni * ni);
        let mut cr = Vec::with_capacity(nc * ni * ne);
        let mut rc = Vec::with_capacity(nc * ne * ni);
        let mut s = Vec::with_capacity(nc * ne * ne);
        // positions of a cell's entries: each of its columns scattered into `slot` (row →
        // position), which is cheaper than a binary search per entry
        let mut slot = vec![usize::MAX; n];
        let mut pos = vec![0usize; (ni + ne) * (ni + ne)];
        for c in 0..nc {
            let int = &b.interior[c * ni..(c + 1) * ni];
            let ext = &b.exterior[c * ne..(c + 1) * ne];
            let dofs = || int.iter().chain(ext);
            for (jl, &j) in dofs().enumerate() {
                for k in cp[j]..cp[j + 1] {
                    slot[ri[k]] = k;
                }
                for (il, &i) in dofs().enumerate() {
                    let k = slot[i];
                    if k < cp[j] || k >= cp[j + 1] || ri[k] != i {
                        return Err(missing());
                    }
                    pos[il * (ni + ne) + jl] = k;
                }
            }
            let at = |il: usize, jl: usize| pos[il * (ni + ne) + jl];
            for il in 0..ni {
                cc.extend((0..ni).map(|jl| at(il, jl)));
                cr.extend((0..ne).map(|jl| at(il, ni + jl)));
            }
            for il in 0..ne {
                rc.extend((0..ni).map(|jl| at(ni + il, jl)));
                for jl in 0..ne {
                    let r = reduced_pos[at(ni + il, ni + jl)];
                    if r == usize::MAX {
                        return Err(missing());
                    }
                    s.push(r);
                }
            }
        }
        Ok(Plan {
            full: full.clone(),
            reduced_of,
            reduced: Arc::new(reduced),
            copy,
            cc,
            cr,
            rc,
            s,
        })
    }
}

impl LinearSolver for StaticCondensation {
    fn name(&self) -> &'static str {
        "condensed"
    }

    fn factor(&mut self, a: &CscMatrix) -> Result<(), LinearSolverError> {
        let t = Instant::now();
        let fresh = !matches!(&self.plan, Some(p) if Arc::ptr_eq(&p.full, &a.pattern));
        if fresh {
            let plan = self.build_plan(&a.pattern)?;
            self.reduced = Some(CscMatrix::zeros(plan.reduced.clone()));
            self.plan = Some(plan);
        }
        let plan_s = if fresh {
            t.elapsed().as_secs_f64()
        } else {
            0.0
        };
        let t = Instant::now();
        let plan = self.plan.as_ref().unwrap();
        let red = self.reduced.as_mut().unwrap();
        for &(f, r) in &plan.copy {
            red.values[r] = a.values[f];
        }
        let (ni, ne) = (self.blocks.n_interior, self.blocks.n_exterior);
        let nc = self.blocks.n_cells();
        self.cc_inv.resize(nc * ni * ni, 0.0);
        self.cr.resize(nc * ni * ne, 0.0);
        self.w.resize(nc * ne * ni, 0.0);
        for c in 0..nc {
            let acc = DMatrix::from_fn(ni, ni, |i, j| a.values[plan.cc[c * ni * ni + i * ni + j]]);
            let inv = acc
                .try_inverse()
                .ok_or_else(|| LinearSolverError::Singular {
                    solver: "condensation",
                    detail: format!("interior block of cell {c} is singular"),
                })?;
            for i in 0..ni {
                for j in 0..ni {
                    self.cc_inv[c * ni * ni + i * ni + j] = inv[(i, j)];
                }
                for j in 0..ne {
                    self.cr[c * ni * ne + i * ne + j] = a.values[plan.cr[c * ni * ne + i * ne + j]];
                }
            }
            // W = A_rc A_cc⁻¹, then S −= W A_cr
            let w = &mut self.w[c * ne * ni..(c + 1) * ne * ni];
            for i in 0..ne {
                for j in 0..ni {
                    let mut v = 0.0;
                    for k in 0..ni {
                        v += a.values[plan.rc[c * ne * ni + i * ni + k]] * inv[(k, j)];
                    }
                    w[i * ni + j] = v;
                }
            }
            let cr = &self.cr[c * ni * ne..(c + 1) * ni * ne];
            let s = &plan.s[c * ne * ne..(c + 1) * ne * ne];
            for i in 0..ne {
                for j in 0..ne {
                    let mut v = 0.0;
                    for k in 0..ni {
                        v += w[i * ni + k] * cr[k * ne + j];
                    }
                    red.values[s[i * ne + j]] -= v;
                }
            }
        }
        let condense_s = t.elapsed().as_secs_f64();
        self.inner.factor(red)?;
        let inner = self.inner.timings();
        self.timings.symbolic_s = plan_s + inner.symbolic_s;
        self.timings.numeric_s = condense_s + inner.numeric_s;
        Ok(())
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        let t = Instant::now();
        let plan = self.plan.as_ref().ok_or(LinearSolverError::NotFactored {
            solver: "condensation",
        })?;
        let b = &self.blocks;
        let (ni, ne) = (b.n_interior, b.n_exterior);
        let nr = plan.reduced.n();
        let mut xr = vec![0.0; nr];
        for (i, &r) in plan.reduced_of.iter().enumerate() {
            if r != usize::MAX {
                xr[r] = rhs[i];
            }
        }
        for c in 0..b.n_cells() {
            let int = &b.interior[c * ni..(c + 1) * ni];
            let ext = &b.exterior[c * ne..(c + 1) * ne];
            let w = &self.w[c * ne * ni..(c + 1) * ne * ni];
            for (i, &e) in ext.iter().enumerate() {
                let mut v = 0.0;
                for (k, &ik) in int.iter().enumerate() {
                    v += w[i * ni + k] * rhs[ik];
                }
                xr[plan.reduced_of[e]] -= v;
            }
        }
        self.inner.solve_in_place(&mut xr)?;
        let mut bc = vec![0.0; ni];
        for c in 0..b.n_cells() {
            let int = &b.interior[c * ni..(c + 1) * ni];
            let ext = &b.exterior[c * ne..(c + 1) * ne];
            let cr = &self.cr[c * ni * ne..(c + 1) * ni * ne];
            for (k, &ik) in int.iter().enumerate() {
                let mut v = rhs[ik];
                for (j, &e) in ext.iter().enumerate() {
                    v -= cr[k * ne + j] * xr[plan.reduced_of[e]];
                }
                bc[k] = v;
            }
            let inv = &self.cc_inv[c * ni * ni..(c + 1) * ni * ni];
            for (k, &ik) in int.iter().enumerate() {
                rhs[ik] = (0..ni).map(|j| inv[k * ni + j] * bc[j]).sum();
            }
        }
        for (i, &r) in plan.reduced_of.iter().enumerate() {
            if r != usize::MAX {
                rhs[i] = xr[r];
            }
        }
        self.timings.solve_s = t.elapsed().as_secs_f64();
        Ok(())
    }

    fn timings(&self) -> SolverTimings {
        self.timings
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::mesh::QuadMesh;
    use crate::flow::boundary::dirichlet_everywhere;
    use crate::flow::navier_stokes::ViscousForm;
    use crate::flow::steady::SteadyFlow;
    use crate::linsolve::faer_lu::FaerLu;
    use crate::newton::NewtonSettings;

    #[test]
    fn condensed_solve_equals_the_direct_solve() {
        let mesh = QuadMesh::distorted_unit_square(3);
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]), 0.3 * p[0]];
        let f = |p: [f64; 2]| [p[0].cos(), p[0] * p[1]];
        let problem = SteadyFlow {
            nu: 0.05,
            convection: true,
            viscous: ViscousForm::Gradient,
            forcing: Some(&f),
            boundary: dirichlet_everywhere(&mesh, &g),
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let (disc, mut x) = problem.discretise(&mesh).unwrap();
        // a non-trivial state so the convective Jacobian is non-symmetric
        for (i, v) in x.iter_mut().enumerate() {
            *v += 0.1 * ((i * 13 % 7) as f64 - 3.0);
        }
        let asm = &disc.assembler;
        let mut jac = asm.new_matrix();
        let mut r = vec![0.0; asm.n_dofs()];
        asm.residual_and_jacobian(&problem.kernel(), &x, &mut r, &mut jac);
        let mut direct = FaerLu::new();
        direct.factor(&jac).unwrap();
        let mut x_direct = r.clone();
        direct.solve_in_place(&mut x_direct).unwrap();
        let blocks = Arc::new(crate::discretisation::cell_blocks(&asm.dofs));
        let mut sc = StaticCondensation::new(Box::new(FaerLu::new()), blocks);
        // factor twice: the second reuses the plan and the inner symbolic analysis
        for _ in 0..2 {
            sc.factor(&jac).unwrap();
            let mut x_sc = r.clone();
            sc.solve_in_place(&mut x_sc).unwrap();
            let diff: f64 = x_sc
                .iter()
                .zip(&x_direct)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt();
            let norm: f64 = x_direct.iter().map(|a| a * a).sum::<f64>().sqrt();
            assert!(diff / norm < 1e-11, "relative difference {}", diff / norm);
        }
        assert_eq!(sc.reduced_n(), Some(asm.n_dofs() - 2 * mesh.n_cells()));
    }
}
