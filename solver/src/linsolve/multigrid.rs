//! Geometric multigrid for the monolithic Q2/P1disc systems, with a Vanka smoother.
//!
//! The level hierarchy is the one the meshes are built with: `QuadMesh::refine` numbers the
//! children of cell c as 4c..4c+4, child k in quadrant k of the parent with the parent's
//! orientation, and the Q2 nodes of a parent (vertices, edge midpoints, centre) are vertices
//! of its children. So the coarse levels can be read off the finest dof map alone
//! ([`Hierarchy::from_dofmap`]) as long as that structure holds, down to a coarsest level of
//! at most [`MultigridSettings::coarsest_cells`] cells (or the coarse mesh the refinement
//! started from).
//!
//! * Prolongation: the interpolation of the coarse function at the fine nodes. For Q2 the
//!   fine node's reference coordinates in the parent cell are found by inverting the
//!   parent's Q2 (isoparametric) map at the node's position, so the prolongation is exact on
//!   curved boundary cells too, whatever the fine node placement (the transfinite
//!   re-placement of `QuadMesh::refined` moves them off the parent's Q2 map by O(h³)). For
//!   the non-parametric P1disc pressure (1, x − x_c, y − y_c) a linear function of the parent
//!   is one of each child, re-expanded about the child's centre: exact.
//! * Coarse operators: Galerkin products Pᵀ A P of the fine Jacobian. With nested spaces
//!   (Q2 on straight cells, P1disc always) this is the rediscretised coarse operator of the
//!   same bilinear form; it differs from rediscretisation in the nonlinear terms (the fine
//!   velocity instead of its restriction in the convection, and the exact Newton
//!   linearisation of whatever kernel assembled A). It needs nothing but the matrix, so the
//!   multigrid is a [`LinearSolver`] like the direct back ends and serves every model.
//! * Constrained rows (Dirichlet and the pinned pressure: identity rows in A) are found from
//!   the matrix; the prolongation is truncated there, and a coarse dof is constrained when its
//!   fine counterpart is (for P1disc: any child's; see `prolongation` for what the pinned
//!   pressure costs the plain cycles).
//! * Smoother: multiplicative (cell-by-cell Gauss–Seidel) Vanka, the local saddle-point
//!   block of all a cell's dofs (18 velocity + 3 pressure for the flow, + 27 B for the
//!   elastic model, + the centre dofs) solved exactly and damped (Vanka 1986, "Block-implicit
//!   multigrid solution of Navier–Stokes equations in primitive variables", J. Comput. Phys.
//!   65; for Q2/P1disc Turek 1999, "Efficient solvers for incompressible flow problems",
//!   §3.2, the "full" Vanka variant). Forward sweeps before the coarse correction, backward
//!   ones after.
//! * Numbering: every level's dofs in the order the forward sweep first visits them
//!   ([`Hierarchy::renumbered`]), so that a cell's rows gather x from nearby memory. The
//!   caller's matrix and vectors stay in the caller's numbering: the level operators are
//!   built renumbered from it, and each cycle renumbers its right-hand side and its result.
//! * Coarsest level: sparse LU (faer).
//! * Cycle: V or W; used stand-alone ([`MgMode::Cycles`]) or as the preconditioner of
//!   restarted FGMRES ([`MgMode::Fgmres`], `linsolve::krylov`).
//!
//! The local inverses are dense (Gauss–Jordan, [`gauss_jordan_inverse`]); the local blocks are
//! at most 48 × 48.

use std::time::Instant;

use super::faer_lu::FaerLu;
use super::krylov::{fgmres, GmresSettings};
use super::{LinearSolver, LinearSolverError, SolverTimings};
use crate::fem::dofmap::{DofMap, FieldKind};
use crate::fem::element::{q2, Q2_NODES};
use crate::sparse::{CscMatrix, SparsityPattern};
use std::sync::Arc;

const NAME: &str = "multigrid";

/// How the multigrid solves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MgMode {
    /// Multigrid cycles alone until the relative residual is reached.
    Cycles,
    /// Restarted FGMRES with one cycle as the preconditioner.
    Fgmres,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MultigridSettings {
    pub mode: MgMode,
    /// Coarse-grid corrections per level: 1 = V-cycle, 2 = W-cycle.
    pub gamma: usize,
    pub pre_smoothing: usize,
    pub post_smoothing: usize,
    /// Damping ω of the Vanka update.
    pub damping: f64,
    /// Coarsen while a level has more cells than this.
    ///
    /// 256 (the unit square's level 4, h = 1/16) by default, not fewer: the Galerkin
    /// operators of convection-dominated flow on coarser grids no longer resolve it, and
    /// their corrections spoil the cycle. Navier–Stokes at ν = 0.01 (`examples/multigrid.rs
    /// --ns`, Re ≈ 100, V(2,2), FGMRES to 1e-8, levels 5–8): 85, 71, 88 FGMRES iterations at
    /// levels 5–7 coarsened to 16 cells, 18, 17, 19, 23 to 64, 10, 10, 11, 13 to 256. The
    /// MMS at ν = 0.01 likewise (`eulerfsi scaling-cell --problem mms-ns --solver mg`, each
    /// Newton step to 1e-8): 9.8, 10.8, 12.2 per step at levels 5–7 to 16 cells, 6.6, 6.8,
    /// 7.4, 7.8 at levels 5–8 to 256, in 0.6 of the time, and both W-cycles, which did not
    /// converge there at all, do (W(2,2) 6.6 and 6.0 at levels 5, 6). Stokes is indifferent
    /// (W(1,1), levels 5–8: 10, 10, 10, 10 iterations to 16 cells, 9, 10, 10, 10 to 256, the
    /// same solve times within noise). Below 256 cells the multigrid is that LU.
    pub coarsest_cells: usize,
    /// Converged when ‖b − A x‖₂ ≤ `rel_tol` ‖b‖₂.
    pub rel_tol: f64,
    /// Cycles (stand-alone) or FGMRES iterations before giving up.
    pub max_iterations: usize,
}

impl Default for MultigridSettings {
    fn default() -> Self {
        Self {
            mode: MgMode::Fgmres,
            gamma: 1,
            pre_smoothing: 2,
            post_smoothing: 2,
            damping: 1.0,
            // see the field's documentation
            coarsest_cells: 256,
            // a Newton step's solve: the MMS Stokes errors (levels 2-5) differ from faer+sc
            // by at most 3.0e-8 (trapezoid L5 p_l2), as much as two LU orderings differ
            // there (faer-metis+sc: 2.8e-8); 1e-12 changes nothing of that
            rel_tol: 1e-10,
            max_iterations: 200,
        }
    }
}

/// The solver names of the multigrid (`crate::discretisation::linear_solver`): `mg` is FGMRES
/// preconditioned by one V(2,2)-cycle, `mg-w` by one W(2,2)-cycle, `mg-w1` by one
/// W(1,1)-cycle, `mg-cycles` the V-cycles alone, `mg-elastic` by one damped W(2,2)-cycle
/// (below).
///
/// The W-cycle is what keeps the iteration count level-independent on the all-Dirichlet
/// Stokes problem, whose pinned pressure the V-cycle corrects ever worse (FGMRES to 1e-8,
/// `examples/multigrid.rs`: V(2,2) 7, 8, 9, 10, 12 iterations at levels 3–7, W(2,2) 7, 7,
/// 7, 8, 8 and 8 at level 8). On the unit square one smoothing step either side is enough:
/// W(1,1) 9, 9, 10, 10, 10, 10 at levels 3–8, at 0.6 of W(2,2)'s time per solve (level 7:
/// 1.15 s against 2.14 s, level 8: 5.7 s against 7.4 s, one thread, `--gamma 2 --smooth
/// 1|2`). Not around the DFG cylinder, whose cells are stretched: on the DFG 2D-1 Newton
/// steps W(1,1) takes 27 and 43 FGMRES iterations per solve at levels 2 and 3 and does not
/// reach the tolerance in 200 at level 4, where W(2,2) takes 13.6, 12.1 and 11.7 (`eulerfsi verify
/// dfg-2d1 --levels 2..4 --solver mg-w1|mg-w`). So `mg-w` is the two-step cycle and
/// `mg-w1` the cheaper one for smooth problems on regular meshes. Coarsened to 16 cells,
/// neither W-cycle converged on the Navier–Stokes MMS at ν = 0.01 (no 1e-10 in 200
/// iterations), W(2,2) from level 5, W(1,1) from level 6: a W-cycle applies the corrections
/// of the coarsest levels, whose Galerkin convection is the least resolved, 2^l times. With
/// the coarsest level at 256 cells ([`MultigridSettings::coarsest_cells`]) both converge
/// there (`eulerfsi scaling-cell --problem mms-ns --solver mg-w|mg-w1 --level 5|6`: 6.6, 6.0
/// and 8.8, 8.2 FGMRES iterations per Newton step), the V(2,2) `mg` in 6.6–7.8 up to
/// level 8.
///
/// `mg-elastic` is the elastic model's (u, p, B, φ in one system): a W(2,2)-cycle whose
/// Vanka steps are damped by ω = 0.6, coarsened to 1024 cells. Undamped, a second sweep makes
/// the cycle worse there, not better, and the cycle of the coarse Galerkin operators of the
/// B transport fails from level 7. One cylinder-shear Crank–Nicolson step, exact Newton,
/// FGMRES iterations over its 3 Newton steps (`eulerfsi scaling-cell --problem
/// cylinder-shear --level L --solver mg`, with γ, the smoothing steps, ω and the coarsest
/// level set by a temporary override in `settings_by_name`; `examples/multigrid.rs` has these
/// options for the flow problems only):
///
/// | cycle | ω | coarsest cells | level 5 | level 6 | level 7 |
/// |---|---|---|---|---|---|
/// | V(2,2) (`mg`) | 1 | 256 | 38 | 58 | no convergence |
/// | V(2,2) | 0.8 / 0.6 | 256 | 45 / 21 | — / 24 | — / no convergence |
/// | W(1,1) (`mg-w1`) | 1 / 0.8 | 256 | 27 / 25 | 39 / 45 | — |
/// | W(2,2) (`mg-w`) | 1 | 256 | 51 | 109 | — |
/// | W(2,2) | 0.8 / 0.7 / 0.6 / 0.5 | 256 | 38 / — / 21 / — | — / 17 / 17 / 23 | — / — / no convergence / — |
/// | W(2,2) | 1 / 0.7 / 0.6 / 0.5 | 1024 | (the LU) | — / — / 15 / — | no convergence / no convergence / 25 / 27 |
///
/// ("no convergence": FGMRES did not reach the tolerance in 200 iterations at the second
/// Newton step; at level 5 a coarsest level of 1024 cells is the whole mesh.)
/// At level 8 (1.5M unknowns, four levels) `mg-elastic` fails at the second Newton step:
/// the first restart cycle of FGMRES takes the relative residual to 0.23, the next ones
/// gain 0.4 % and less each, and FGMRES stops on that stagnation after 90 iterations
/// (where running out the 200 took about 12 min): the coarse-level limit remains.
pub const NAMES: [&str; 5] = ["mg", "mg-w", "mg-w1", "mg-cycles", "mg-elastic"];

/// The settings a multigrid solver name stands for ([`NAMES`]).
pub fn settings_by_name(name: &str) -> Option<MultigridSettings> {
    match name {
        "mg" => Some(MultigridSettings::default()),
        "mg-w" => Some(MultigridSettings {
            gamma: 2,
            ..MultigridSettings::default()
        }),
        "mg-w1" => Some(MultigridSettings {
            gamma: 2,
            pre_smoothing: 1,
            post_smoothing: 1,
            ..MultigridSettings::default()
        }),
        "mg-cycles" => Some(MultigridSettings {
            mode: MgMode::Cycles,
            ..MultigridSettings::default()
        }),
        "mg-elastic" => Some(MultigridSettings {
            gamma: 2,
            damping: 0.6,
            coarsest_cells: 1024,
            ..MultigridSettings::default()
        }),
        _ => None,
    }
}

/// A sparse matrix by rows, with values of type `T`: f64 for the transfer operators, f32
/// for the level matrices the cycle streams (see [`LevelOperator::a`]).
#[derive(Debug, Clone, Default)]
struct Csr<T = f64> {
    n_cols: usize,
    ptr: Vec<usize>,
    /// Column indices as u32: the smoother and the residuals stream the rows of A once or
    /// more per sweep and are bound by memory traffic, which 4-byte indices cut by a quarter
    /// (12 instead of 16 bytes per entry); a level has far fewer than 2³² dofs.
    idx: Vec<u32>,
    val: Vec<T>,
}

impl<T: Copy + Into<f64>> Csr<T> {
    fn n_rows(&self) -> usize {
        self.ptr.len() - 1
    }
    fn row(&self, i: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.ptr[i]..self.ptr[i + 1];
        self.idx[r.clone()]
            .iter()
            .zip(&self.val[r])
            .map(|(&j, &v)| (j as usize, v.into()))
    }
    /// bᵢ − (A x)ᵢ. With four partial sums: one running sum is a chain of dependent
    /// additions, bound by the latency of each (the sweeps are made of such rows), where four
    /// independent chains let the core overlap them and the gathers of x.
    ///
    /// The gathers of x skip the bounds checks, which were a fifth of the sweep's
    /// instructions: every column index is below `n_cols` (`from_rows` and `to_csr_single` build
    /// them from a matrix of that many columns) and x has `n_cols` entries (asserted).
    fn residual_row(&self, i: usize, x: &[f64], b: f64) -> f64 {
        assert!(
            x.len() >= self.n_cols,
            "x has {} of {} entries",
            x.len(),
            self.n_cols
        );
        let r = self.ptr[i]..self.ptr[i + 1];
        let (idx, val) = (&self.idx[r.clone()], &self.val[r]);
        // SAFETY: j < n_cols <= x.len() for every stored index j (see above)
        let xj = |j: u32| unsafe { *x.get_unchecked(j as usize) };
        let mut s = [0.0f64; 4];
        let (ic, vc) = (idx.chunks_exact(4), val.chunks_exact(4));
        let (ir, vr) = (ic.remainder(), vc.remainder());
        for (j4, v4) in ic.zip(vc) {
            for k in 0..4 {
                s[k] += v4[k].into() * xj(j4[k]);
            }
        }
        for (j, v) in ir.iter().zip(vr) {
            s[0] += (*v).into() * xj(*j);
        }
        b - ((s[0] + s[1]) + (s[2] + s[3]))
    }
}

impl Csr<f64> {
    /// The matrix with row i moved to `rows[i]` and column j to `cols[j]`.
    fn permuted(&self, rows: &[u32], cols: &[u32]) -> Self {
        let mut out = vec![Vec::new(); self.n_rows()];
        for (i, &ni) in rows.iter().enumerate() {
            out[ni as usize] = self.row(i).map(|(j, v)| (cols[j] as usize, v)).collect();
        }
        Csr::from_rows(self.n_cols, out)
    }

    fn from_rows(n_cols: usize, rows: Vec<Vec<(usize, f64)>>) -> Self {
        assert!(u32::try_from(n_cols).is_ok(), "{n_cols} columns");
        let mut m = Csr {
            n_cols,
            ptr: vec![0],
            ..Default::default()
        };
        for mut r in rows {
            r.sort_by_key(|e| e.0);
            for (j, v) in r {
                // `residual_row` relies on it
                assert!(j < n_cols, "column {j} of {n_cols}");
                m.idx.push(j as u32);
                m.val.push(v);
            }
            m.ptr.push(m.idx.len());
        }
        m
    }
    fn transpose(&self) -> Csr {
        let mut rows = vec![Vec::new(); self.n_cols];
        for i in 0..self.n_rows() {
            for (j, v) in self.row(i) {
                rows[j].push((i, v));
            }
        }
        Csr::from_rows(self.n_rows(), rows)
    }
}

/// The structure of one level: cells, their Q2 nodes and positions, the dofs of each cell.
#[derive(Debug, Clone)]
struct LevelLayout {
    n_dofs: usize,
    /// Q2 nodes of each cell in local Q2 order.
    cell_q2: Vec<[usize; 9]>,
    coords: Vec<[f64; 2]>,
    /// The dofs of every cell, `nloc` each.
    cell_dofs: Vec<usize>,
    /// Field kinds with their global offsets.
    fields: Vec<(FieldKind, usize)>,
}

impl LevelLayout {
    /// The layout of a dof map's own numbering (the finest level of its hierarchy).
    fn from_dofmap(dofs: &DofMap) -> Self {
        let kinds: Vec<FieldKind> = dofs.fields.iter().map(|f| f.kind).collect();
        Self::new(dofs.cell_q2_nodes.clone(), dofs.q2_coords.clone(), &kinds)
    }

    fn new(cell_q2: Vec<[usize; 9]>, coords: Vec<[f64; 2]>, kinds: &[FieldKind]) -> Self {
        let n_q2 = coords.len();
        let nc = cell_q2.len();
        let mut fields = Vec::new();
        let mut off = 0;
        for &k in kinds {
            fields.push((k, off));
            off += match k {
                FieldKind::Q2 => n_q2,
                FieldKind::P1Disc => 3 * nc,
            };
        }
        let mut cell_dofs = Vec::new();
        for (c, q) in cell_q2.iter().enumerate() {
            for &(k, o) in &fields {
                match k {
                    FieldKind::Q2 => cell_dofs.extend(q.iter().map(|n| o + n)),
                    FieldKind::P1Disc => cell_dofs.extend((0..3).map(|j| o + 3 * c + j)),
                }
            }
        }
        Self {
            n_dofs: off,
            cell_q2,
            coords,
            cell_dofs,
            fields,
        }
    }
    fn n_cells(&self) -> usize {
        self.cell_q2.len()
    }
    fn nloc(&self) -> usize {
        self.cell_dofs.len() / self.n_cells().max(1)
    }
}

/// The new index of each dof of a level when numbered in the order of first visit by a
/// forward sweep over its cells: a cell's Q2 nodes in their local order, all Q2 fields of
/// a node together, then the cell's P1disc dofs (see [`Hierarchy::renumbered`]).
fn sweep_order(lay: &LevelLayout) -> Vec<u32> {
    assert!(u32::try_from(lay.n_dofs).is_ok(), "{} dofs", lay.n_dofs);
    let mut order = vec![u32::MAX; lay.n_dofs];
    let mut next = 0u32;
    let mut visit = |d: usize| {
        if order[d] == u32::MAX {
            order[d] = next;
            next += 1;
        }
    };
    for (c, q) in lay.cell_q2.iter().enumerate() {
        for &n in q {
            for &(kind, o) in &lay.fields {
                if kind == FieldKind::Q2 {
                    visit(o + n);
                }
            }
        }
        for &(kind, o) in &lay.fields {
            if kind == FieldKind::P1Disc {
                (0..3).for_each(|j| visit(o + 3 * c + j));
            }
        }
    }
    assert_eq!(next as usize, lay.n_dofs, "every dof belongs to a cell");
    order
}

/// The coarse cells of `fine` (groups of four children, `QuadMesh::refine`'s numbering), the
/// coarse Q2 nodes as fine nodes; `None` where the structure does not hold.
fn coarsen(fine: &LevelLayout) -> Option<(Vec<[usize; 9]>, Vec<usize>)> {
    let nf = fine.n_cells();
    if nf < 4 || !nf.is_multiple_of(4) {
        return None;
    }
    let f = &fine.cell_q2;
    let mut uses = vec![0u32; fine.coords.len()];
    for q in f {
        for &v in &q[..4] {
            uses[v] += 1;
        }
    }
    let mut cells = Vec::with_capacity(nf / 4);
    for c in 0..nf / 4 {
        let ch = |k: usize| &f[4 * c + k];
        let z = ch(0)[2];
        let ok = ch(1)[3] == z
            && ch(2)[0] == z
            && ch(3)[1] == z
            && uses[z] == 4
            && ch(0)[1] == ch(1)[0]
            && ch(1)[2] == ch(2)[1]
            && ch(2)[3] == ch(3)[2]
            && ch(3)[0] == ch(0)[3];
        if !ok {
            return None;
        }
        cells.push([
            ch(0)[0],
            ch(1)[1],
            ch(2)[2],
            ch(3)[3],
            ch(0)[1],
            ch(1)[2],
            ch(2)[3],
            ch(3)[0],
            z,
        ]);
    }
    // compact numbering of the coarse nodes
    let mut map = vec![usize::MAX; fine.coords.len()];
    let mut to_fine = Vec::new();
    for q in cells.iter_mut() {
        for v in q.iter_mut() {
            if map[*v] == usize::MAX {
                map[*v] = to_fine.len();
                to_fine.push(*v);
            }
            *v = map[*v];
        }
    }
    Some((cells, to_fine))
}

/// Reference coordinates in [−1, 1]² of the physical point `x` in the Q2 cell with nodes `g`,
/// by Newton's method from `guess`.
fn invert_q2_map(g: &[[f64; 2]; 9], x: [f64; 2], guess: [f64; 2]) -> [f64; 2] {
    let mut xi = guess;
    for _ in 0..20 {
        let phi = q2::values(xi);
        let dphi = q2::gradients(xi);
        let (mut f, mut j) = ([-x[0], -x[1]], [[0.0; 2]; 2]);
        for k in 0..9 {
            for d in 0..2 {
                f[d] += phi[k] * g[k][d];
                j[d][0] += dphi[k][0] * g[k][d];
                j[d][1] += dphi[k][1] * g[k][d];
            }
        }
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        let ds = (j[1][1] * f[0] - j[0][1] * f[1]) / det;
        let dt = (-j[1][0] * f[0] + j[0][0] * f[1]) / det;
        xi = [xi[0] - ds, xi[1] - dt];
        if ds.abs().max(dt.abs()) < 1e-14 {
            break;
        }
    }
    xi
}

/// Lower-left corner of child k in the parent's reference square [−1, 1]².
const CHILD_ORIGIN: [[f64; 2]; 4] = [[-1.0, -1.0], [0.0, -1.0], [0.0, 0.0], [-1.0, 0.0]];

/// Interpolation of the coarse fields at the fine dofs: P (fine × coarse), and for every
/// coarse dof the fine dofs whose constraint makes it constrained: for Q2 the co-located
/// fine dof (Dirichlet data), for P1disc the same dof of any child (a pinned pressure pins
/// the parent's).
///
/// The pinned pressure is where the plain cycles are weak: the fine operator's near-null
/// vector (the constant pressure but for the pinned cell) is not in the range of P (which
/// leaves out all four children of the pinned parent), and the stand-alone V(2,2) cycle
/// contracts by 0.59, 0.85, 0.93 per cycle at levels 3, 4, 5 of the all-Dirichlet Stokes
/// problem, against 0.06–0.09 with a do-nothing side and no pin (`examples/multigrid.rs
/// --cycles [--outflow]`). Not passing the pin on (a coarse operator that inherits the fine
/// gauge) diverges: its near-singular coarse mode amplifies residuals near the pin. FGMRES
/// removes the one slow mode (7–9 iterations to 1e-8 at levels 3–5); the standard remedy
/// for the cycles alone, singular operators on the fine levels with the pressure filtered
/// to zero mean and the pin on the coarsest level only, needs the pinned row's divergence
/// equation, which the assembled matrix no longer has.
fn prolongation(fine: &LevelLayout, coarse: &LevelLayout, to_fine: &[usize]) -> (Csr, Csr) {
    let rows = prolongation_rows(fine, coarse);
    let mut sources: Vec<Vec<(usize, f64)>> = vec![Vec::new(); coarse.n_dofs];
    for (&(kind, of), &(_, oc)) in fine.fields.iter().zip(&coarse.fields) {
        match kind {
            FieldKind::Q2 => {
                for (nc, &nf) in to_fine.iter().enumerate() {
                    sources[oc + nc].push((of + nf, 1.0));
                }
            }
            FieldKind::P1Disc => {
                for c in 0..coarse.n_cells() {
                    for m in 0..4 {
                        let (a, b) = (of + 3 * (4 * c + m), oc + 3 * c);
                        for k in 0..3 {
                            sources[b + k].push((a + k, 1.0));
                        }
                    }
                }
            }
        }
    }
    (
        Csr::from_rows(coarse.n_dofs, rows),
        Csr::from_rows(fine.n_dofs, sources),
    )
}

/// The rows of P (see [`prolongation`]): a fine Q2 node's values at it of the coarse cell's
/// basis, a fine cell's P1disc dofs from its parent's linear function.
fn prolongation_rows(fine: &LevelLayout, coarse: &LevelLayout) -> Vec<Vec<(usize, f64)>> {
    let n_q2f = fine.coords.len();
    // Q2 node weights
    let mut node_rows: Vec<Option<Vec<(usize, f64)>>> = vec![None; n_q2f];
    for (c, gc) in coarse.cell_q2.iter().enumerate() {
        let g: [[f64; 2]; 9] = std::array::from_fn(|k| coarse.coords[gc[k]]);
        for (m, o) in CHILD_ORIGIN.iter().enumerate() {
            for (j, xi) in Q2_NODES.iter().enumerate() {
                let nf = fine.cell_q2[4 * c + m][j];
                if node_rows[nf].is_some() {
                    continue;
                }
                let guess = [o[0] + 0.5 * (xi[0] + 1.0), o[1] + 0.5 * (xi[1] + 1.0)];
                let s = invert_q2_map(&g, fine.coords[nf], guess);
                let phi = q2::values(s);
                node_rows[nf] = Some(
                    (0..9)
                        .filter(|&k| phi[k].abs() > 1e-13)
                        .map(|k| (gc[k], phi[k]))
                        .collect(),
                );
            }
        }
    }
    let mut rows: Vec<Vec<(usize, f64)>> = vec![Vec::new(); fine.n_dofs];
    for (&(kind, of), &(_, oc)) in fine.fields.iter().zip(&coarse.fields) {
        match kind {
            FieldKind::Q2 => {
                for (nf, r) in node_rows.iter().enumerate() {
                    let r = r.as_ref().expect("every fine node lies in a coarse cell");
                    rows[of + nf] = r.iter().map(|&(nc, w)| (oc + nc, w)).collect();
                }
            }
            FieldKind::P1Disc => {
                for (c, gc) in coarse.cell_q2.iter().enumerate() {
                    let xc = coarse.coords[gc[8]];
                    for m in 0..4 {
                        let f = 4 * c + m;
                        let xf = fine.coords[fine.cell_q2[f][8]];
                        let (a, b) = (of + 3 * f, oc + 3 * c);
                        rows[a] = vec![(b, 1.0), (b + 1, xf[0] - xc[0]), (b + 2, xf[1] - xc[1])];
                        rows[a + 1] = vec![(b + 1, 1.0)];
                        rows[a + 2] = vec![(b + 2, 1.0)];
                    }
                }
            }
        }
    }
    rows
}

/// A function of the discrete space of `coarse` on the once refined mesh of `fine`
/// (`QuadMesh::refined`: cell 4c + m is child m of cell c) by the multigrid's prolongation,
/// exact for that space, on isoparametric boundary cells too: the start of a nested
/// iteration, where Newton on the fine mesh starts from the coarse mesh's solution.
/// `None` where the meshes are not so related (other cell counts or fields) or periodic
/// (whose identified nodes sit on one side only).
pub fn prolongate(coarse: &DofMap, fine: &DofMap, xc: &[f64]) -> Option<Vec<f64>> {
    let kinds = |d: &DofMap| d.fields.iter().map(|f| f.kind).collect::<Vec<FieldKind>>();
    if fine.n_cells != 4 * coarse.n_cells
        || kinds(coarse) != kinds(fine)
        || coarse.periodic.is_some()
        || fine.periodic.is_some()
        || xc.len() != coarse.n_dofs
    {
        return None;
    }
    let rows = prolongation_rows(
        &LevelLayout::from_dofmap(fine),
        &LevelLayout::from_dofmap(coarse),
    );
    Some(
        rows.iter()
            .map(|r| r.iter().map(|&(j, w)| w * xc[j]).sum())
            .collect(),
    )
}

/// The level hierarchy of a dof map, finest first.
#[derive(Debug, Clone)]
pub struct Hierarchy {
    levels: Vec<LevelLayout>,
    /// `p[l]`: from level l + 1 to level l; `pt[l]` its transpose.
    p: Vec<Csr>,
    pt: Vec<Csr>,
    sources: Vec<Csr>,
}

impl Hierarchy {
    /// Coarsens `dofs`' mesh while it has more than `coarsest_cells` cells and the children
    /// structure of `QuadMesh::refine` holds.
    pub fn from_dofmap(dofs: &DofMap, coarsest_cells: usize) -> Self {
        let finest = LevelLayout::from_dofmap(dofs);
        let kinds: Vec<FieldKind> = finest.fields.iter().map(|&(k, _)| k).collect();
        debug_assert_eq!(finest.n_dofs, dofs.n_dofs);
        let mut levels = vec![finest];
        let (mut p, mut pt, mut sources) = (Vec::new(), Vec::new(), Vec::new());
        loop {
            let fine = levels.last().expect("a level");
            if fine.n_cells() <= coarsest_cells {
                break;
            }
            let Some((cells, to_fine)) = coarsen(fine) else {
                break;
            };
            let coords = to_fine.iter().map(|&v| fine.coords[v]).collect();
            let coarse = LevelLayout::new(cells, coords, &kinds);
            let (pl, src) = prolongation(fine, &coarse, &to_fine);
            pt.push(pl.transpose());
            p.push(pl);
            sources.push(src);
            levels.push(coarse);
        }
        Self {
            levels,
            p,
            pt,
            sources,
        }
    }

    /// The same hierarchy with every level's dofs in the order the Vanka sweep visits them
    /// ([`sweep_order`]), and for each dof of the finest level its new index.
    ///
    /// A dof map numbers the dofs field by field and the nodes vertices first, then edges,
    /// then cell centres, each in the order refinement made them: the dofs of one cell of a
    /// fine mesh lie far apart in x, and the rows of a sweep gather x from all over it,
    /// which misses the caches once x outgrows them. Numbered by first visit, a cell's dofs
    /// and its neighbours' are mostly neighbours in x (the cell order is that of the
    /// refinement, a quadtree order): the cache-aware numbering of hardware-oriented
    /// multigrid (Douglas, Hu, Kowarschik, Rüde & Weiss 2000, "Cache optimization for
    /// structured and unstructured grid multigrid", ETNA 10; Turek, Becker & Kilian 2006,
    /// "Hardware-oriented numerics and concepts for PDE software", Future Gener. Comput.
    /// Syst. 22). A single level is the coarse LU alone, which orders itself: it is not
    /// renumbered ([`Multigrid::new`]).
    ///
    /// Only the dof indices move (`cell_dofs`, P, Pᵀ and the sources): each level's `fields`
    /// offsets, `cell_q2` and `coords` still describe the dof map's numbering, and nothing
    /// after this may derive dof indices from them.
    fn renumbered(mut self) -> (Self, Vec<u32>) {
        let orders: Vec<Vec<u32>> = self.levels.iter().map(sweep_order).collect();
        for (lay, order) in self.levels.iter_mut().zip(&orders) {
            for d in lay.cell_dofs.iter_mut() {
                *d = order[*d] as usize;
            }
        }
        for l in 0..self.p.len() {
            let (fine, coarse) = (&orders[l], &orders[l + 1]);
            self.p[l] = self.p[l].permuted(fine, coarse);
            self.pt[l] = self.p[l].transpose();
            self.sources[l] = self.sources[l].permuted(coarse, fine);
        }
        let fine = orders.into_iter().next().expect("a finest level");
        (self, fine)
    }

    /// Number of levels (1: no coarsening possible, the multigrid is the coarse LU).
    pub fn n_levels(&self) -> usize {
        self.levels.len()
    }

    /// Unknowns per level, finest first.
    pub fn n_dofs(&self) -> Vec<usize> {
        self.levels.iter().map(|l| l.n_dofs).collect()
    }
}

/// One level's operator: the matrix by rows, its constrained rows, the Vanka inverses.
struct LevelOperator {
    /// The level matrix in single precision, for the smoother's and the cycle's residuals
    /// (as the local inverses, [`Levels::local_inverses`]: streaming the matrix rows is the
    /// rest of a sweep's time, 8 instead of 12 bytes an entry). A cycle applied to a vector
    /// from a zero start is then accurate to about 1e-7 relative, enough for a
    /// preconditioner of FGMRES, whose products with A are in double precision; the
    /// stand-alone cycles correct the double-precision defect (iterative refinement).
    a: Csr<f32>,
    constrained: Vec<bool>,
    /// Column-major inverses of the cells' local blocks, nloc² each (empty on the coarsest),
    /// in single precision (see [`Levels::local_inverses`]).
    local_inv: Vec<f32>,
    /// The CSC pattern `a` was built from, and for each entry of `a` its position in the CSC
    /// values: while a new matrix has the same pattern (`Arc` identity: every Newton step's
    /// Jacobian, and the Galerkin products of it) its values are gathered into `a` and the
    /// inverses are overwritten in place. Transposing afresh took 0.19 s of a 1.12 s
    /// level-4 DFG setup; with the refill and the kept buffers five setups took 5.6–6.8 s
    /// instead of 6.7–8.5 s, with half the page faults (739k → 353k), alternating runs.
    pattern: Arc<SparsityPattern>,
    source: Vec<u32>,
}

/// A renumbering of the unknowns ([`Hierarchy::renumbered`]), applied to a matrix' rows and
/// columns alike.
#[derive(Debug, Clone)]
struct Renumbering {
    /// The new index of each old one.
    new: Vec<u32>,
    /// The old index of each new one.
    old: Vec<u32>,
}

impl Renumbering {
    fn new(new: Vec<u32>) -> Self {
        let mut old = vec![0u32; new.len()];
        for (i, &n) in new.iter().enumerate() {
            old[n as usize] = i as u32;
        }
        Self { new, old }
    }
}

/// The new index of `i` (`i` itself without a renumbering).
fn new_index(r: Option<&Renumbering>, i: usize) -> usize {
    r.map_or(i, |r| r.new[i] as usize)
}

/// The old index of `i` (`i` itself without a renumbering).
fn old_index(r: Option<&Renumbering>, i: usize) -> usize {
    r.map_or(i, |r| r.old[i] as usize)
}

/// CSC → CSR with the values rounded to single precision and the stored zeros left out: the
/// level matrices the cycle streams ([`LevelOperator::a`]), built straight from the CSC so
/// that no double-precision copy of the (largest, finest) matrix is made only to be rounded.
///
/// The assembled pattern is that of the Navier–Stokes Jacobian, whatever the kernel: for
/// Stokes (and wherever the convection's Newton term vanishes) the u₁–u₂ blocks are stored
/// zeros, two fifths of a velocity row, and so are the P1disc–P1disc blocks; their Galerkin
/// products are exactly zero again. A Vanka sweep streams every velocity row about 2.25
/// times (once per cell of its node), and it is bound by memory traffic, so skipping them is
/// most of the saving. W(1,1) on the Stokes Jacobian (`examples/multigrid.rs --gamma 2
/// --smooth 1`, one thread), setup and solve with the zeros and without: level 7 0.52 and
/// 1.41 s against 0.41 and 1.08 s, level 8 2.09 and 5.73 s against 1.74 and 4.53 s, the same
/// 10 iterations.
///
/// With a renumbering the CSR is of A with its rows and columns renumbered alike, its
/// columns in increasing (new) order.
fn to_csr_single(a: &CscMatrix, renumbering: Option<&Renumbering>) -> (Csr<f32>, Vec<u32>) {
    let n = a.n();
    let (cp, ri) = (a.pattern.col_ptr(), a.pattern.row_idx());
    let mut ptr = vec![0usize; n + 1];
    for (&i, &v) in ri.iter().zip(&a.values) {
        if v != 0.0 {
            ptr[new_index(renumbering, i) + 1] += 1;
        }
    }
    for i in 0..n {
        ptr[i + 1] += ptr[i];
    }
    let nnz = ptr[n];
    let mut next = ptr.clone();
    assert!(u32::try_from(n).is_ok(), "{n} columns");
    assert!(u32::try_from(ri.len()).is_ok(), "{} entries", ri.len());
    let mut idx = vec![0u32; nnz];
    let mut val = vec![0.0f32; nnz];
    let mut source = vec![0u32; nnz];
    for jn in 0..n {
        let j = old_index(renumbering, jn);
        for k in cp[j]..cp[j + 1] {
            if a.values[k] == 0.0 {
                continue;
            }
            let i = new_index(renumbering, ri[k]);
            idx[next[i]] = jn as u32;
            val[next[i]] = a.values[k] as f32;
            source[next[i]] = k as u32;
            next[i] += 1;
        }
    }
    let csr = Csr {
        n_cols: n,
        ptr,
        idx,
        val,
    };
    (csr, source)
}

/// The values of `a` (same pattern as the one `csr` was built from) into `csr`, rounded;
/// `false`, with `csr` unchanged, when `a` has a nonzero where the old matrix had a stored
/// zero that [`to_csr_single`] left out (a Newton term that was zero at the last iterate),
/// so that the caller builds it afresh.
fn refill_single(csr: &mut Csr<f32>, source: &[u32], a: &CscMatrix) -> bool {
    // every nonzero of `a` is among the kept entries iff as many of those are nonzero
    let nonzero = a.values.iter().filter(|v| **v != 0.0).count();
    let kept_nonzero = source
        .iter()
        .filter(|&&k| a.values[k as usize] != 0.0)
        .count();
    if nonzero != kept_nonzero {
        return false;
    }
    for (v, &k) in csr.val.iter_mut().zip(source) {
        *v = a.values[k as usize] as f32;
    }
    true
}

/// Rows that are identity rows (constraints): diagonal 1, every other entry 0, read off the
/// double-precision matrix.
fn constrained_rows(a: &CscMatrix) -> Vec<bool> {
    let n = a.n();
    let (cp, ri) = (a.pattern.col_ptr(), a.pattern.row_idx());
    let mut unit_diagonal = vec![false; n];
    let mut off_diagonal = vec![false; n];
    for j in 0..n {
        for k in cp[j]..cp[j + 1] {
            let (i, v) = (ri[k], a.values[k]);
            if i == j {
                unit_diagonal[i] = v == 1.0;
            } else if v != 0.0 {
                off_diagonal[i] = true;
            }
        }
    }
    unit_diagonal
        .iter()
        .zip(&off_diagonal)
        .map(|(&d, &o)| d && !o)
        .collect()
}

/// Pᵀ A P with the prolongation truncated at constrained fine rows and coarse columns;
/// identity rows and columns for the constrained coarse dofs. With a renumbering, A is read
/// as the renumbered matrix (the numbering of P, `cf`, `cc` and the product).
///
/// The structural product and its values come in one pass (a symbolic pass and then a
/// numeric one would stream A and P twice). Masked products are kept as explicit zeros, so
/// the pattern does not depend on which dofs are constrained: it is `pattern`'s `Arc` when
/// one is given and equal, so that it stays the same across factorisations and the coarse
/// LU keeps its symbolic analysis.
fn galerkin(
    a: &CscMatrix,
    renumbering: Option<&Renumbering>,
    cf: &[bool],
    p: &Csr,
    pt: &Csr,
    cc: &[bool],
    pattern: Option<&Arc<SparsityPattern>>,
) -> CscMatrix {
    let (nf, nc) = (a.n(), p.n_cols);
    let (acp, ari) = (a.pattern.col_ptr(), a.pattern.row_idx());
    let mut acc = vec![0.0; nf];
    let mut mark = vec![usize::MAX; nf];
    let mut touched = Vec::new();
    let mut cacc = vec![0.0; nc];
    let mut cmark = vec![usize::MAX; nc];
    let mut ctouched: Vec<usize> = Vec::new();
    let mut col_ptr = Vec::with_capacity(nc + 1);
    col_ptr.push(0);
    // the kept pattern's size, which the product almost always has again: no regrowth
    let nnz = pattern.map_or(0, |p| p.row_idx().len());
    let (mut row_idx, mut values) = (Vec::with_capacity(nnz), Vec::with_capacity(nnz));
    for j in 0..nc {
        // column j of A P (fine rows), zero where masked
        for (i_f, w) in pt.row(j) {
            let w = if cf[i_f] || cc[j] { 0.0 } else { w };
            let col = old_index(renumbering, i_f);
            for k in acp[col]..acp[col + 1] {
                let r = new_index(renumbering, ari[k]);
                if mark[r] != j {
                    mark[r] = j;
                    acc[r] = 0.0;
                    touched.push(r);
                }
                if !cf[r] {
                    acc[r] += w * a.values[k];
                }
            }
        }
        // column j of Pᵀ (A P), with the diagonal always in the pattern
        cmark[j] = j;
        cacc[j] = 0.0;
        ctouched.push(j);
        for r in touched.drain(..) {
            let v = acc[r];
            for (jc, w2) in p.row(r) {
                if cmark[jc] != j {
                    cmark[jc] = j;
                    cacc[jc] = 0.0;
                    ctouched.push(jc);
                }
                if !cc[jc] {
                    cacc[jc] += w2 * v;
                }
            }
        }
        if cc[j] {
            cacc[j] = 1.0;
        }
        ctouched.sort_unstable();
        for jc in ctouched.drain(..) {
            row_idx.push(jc);
            values.push(cacc[jc]);
        }
        col_ptr.push(row_idx.len());
    }
    let pattern = match pattern {
        Some(p) if p.col_ptr() == col_ptr.as_slice() && p.row_idx() == row_idx.as_slice() => {
            p.clone()
        }
        _ => Arc::new(SparsityPattern::from_raw(nc, col_ptr, row_idx)),
    };
    CscMatrix { pattern, values }
}

/// The levels' operators and what a cycle needs of them.
struct Levels {
    hierarchy: Hierarchy,
    settings: MultigridSettings,
    ops: Vec<LevelOperator>,
}

impl Levels {
    /// Forward (or backward) multiplicative Vanka sweep on level `l`.
    fn vanka(&self, l: usize, x: &mut [f64], b: &[f64], backward: bool) {
        let lay = &self.hierarchy.levels[l];
        let op = &self.ops[l];
        let nloc = lay.nloc();
        let omega = self.settings.damping;
        let mut r = vec![0.0; nloc];
        let mut d = vec![0.0; nloc];
        let nc = lay.n_cells();
        for step in 0..nc {
            let c = if backward { nc - 1 - step } else { step };
            let idx = &lay.cell_dofs[c * nloc..(c + 1) * nloc];
            for (ra, &i) in r.iter_mut().zip(idx) {
                *ra = op.a.residual_row(i, x, b[i]);
            }
            // d = A_c⁻¹ r as a sum of the inverse's columns (contiguous, column-major): the
            // updates of d's entries are independent and vectorise, a row-times-vector
            // product would be one chain of dependent additions per entry
            let inv = &op.local_inv[c * nloc * nloc..(c + 1) * nloc * nloc];
            d.iter_mut().for_each(|v| *v = 0.0);
            for (col, &rb) in inv.chunks_exact(nloc).zip(&r) {
                for (dv, &m) in d.iter_mut().zip(col) {
                    *dv += f64::from(m) * rb;
                }
            }
            for (&i, dv) in idx.iter().zip(&d) {
                x[i] += omega * dv;
            }
        }
    }

    fn residual(&self, l: usize, x: &[f64], b: &[f64], r: &mut [f64]) {
        let a = &self.ops[l].a;
        for (i, ri) in r.iter_mut().enumerate() {
            *ri = a.residual_row(i, x, b[i]);
        }
    }

    /// One cycle on level `l` for A_l x = b, from the x given. `work` holds the buffers of
    /// level l and the coarser ones (`work[0]` is level l's), kept from one cycle to the next
    /// so that a cycle touches no fresh memory (vectors of this size come from the system
    /// one page fault per page).
    fn cycle(
        &self,
        coarse_lu: &mut FaerLu,
        work: &mut [CycleWork],
        l: usize,
        x: &mut [f64],
        b: &[f64],
    ) -> Result<(), LinearSolverError> {
        if l + 1 == self.hierarchy.n_levels() {
            x.copy_from_slice(b);
            return coarse_lu.solve_in_place(x);
        }
        for _ in 0..self.settings.pre_smoothing {
            self.vanka(l, x, b, false);
        }
        let (w, deeper) = work.split_first_mut().expect("one buffer set per level");
        let (cf, cc) = (&self.ops[l].constrained, &self.ops[l + 1].constrained);
        let (p, pt) = (&self.hierarchy.p[l], &self.hierarchy.pt[l]);
        w.r.resize(x.len(), 0.0);
        for _ in 0..self.settings.gamma {
            self.residual(l, x, b, &mut w.r);
            w.bc.clear();
            w.bc.resize(pt.n_rows(), 0.0);
            for (j, v) in w.bc.iter_mut().enumerate() {
                if !cc[j] {
                    *v = pt
                        .row(j)
                        .filter(|&(i, _)| !cf[i])
                        .map(|(i, wt)| wt * w.r[i])
                        .sum();
                }
            }
            w.xc.clear();
            w.xc.resize(pt.n_rows(), 0.0);
            self.cycle(coarse_lu, deeper, l + 1, &mut w.xc, &w.bc)?;
            for (i, xi) in x.iter_mut().enumerate() {
                if !cf[i] {
                    *xi += p
                        .row(i)
                        .filter(|&(j, _)| !cc[j])
                        .map(|(j, wt)| wt * w.xc[j])
                        .sum::<f64>();
                }
            }
        }
        for _ in 0..self.settings.post_smoothing {
            self.vanka(l, x, b, true);
        }
        Ok(())
    }

    /// v ← C v: one cycle on the finest level from a zero start, for the right-hand side v
    /// and with the result in the caller's numbering; `b` and `x` are the buffers of the
    /// renumbered right-hand side and result.
    fn apply_cycle(
        &self,
        coarse_lu: &mut FaerLu,
        work: &mut [CycleWork],
        renumbering: Option<&Renumbering>,
        v: &mut [f64],
        b: &mut Vec<f64>,
        x: &mut Vec<f64>,
    ) -> Result<(), LinearSolverError> {
        b.clear();
        match renumbering {
            Some(r) => b.extend(r.old.iter().map(|&i| v[i as usize])),
            None => b.extend_from_slice(v),
        }
        x.clear();
        x.resize(v.len(), 0.0);
        self.cycle(coarse_lu, work, 0, x, b)?;
        match renumbering {
            Some(r) => v
                .iter_mut()
                .zip(&r.new)
                .for_each(|(e, &n)| *e = x[n as usize]),
            None => v.copy_from_slice(x),
        }
        Ok(())
    }

    /// The inverses of the cells' local blocks of a level's matrix.
    ///
    /// Stored in single precision: applying them is most of a sweep's time and is bound by
    /// streaming them from memory (nloc² values a cell, each used once per sweep; the level
    /// matrix rows are shared by neighbouring cells and mostly come from cache), so half
    /// the bytes is nearly half the time. The smoother is then a perturbation of relative
    /// size 6e-8 of the exact Vanka step, while every residual stays in double precision,
    /// so the cycle, stand-alone or as FGMRES' preconditioner, still converges to the double
    /// precision solution: the mixed-precision iterative refinement of Göddeke, Strzodka &
    /// Turek 2007 ("Performance and accuracy of hardware-oriented native-, emulated- and
    /// mixed-precision solvers in FEM simulations", Int. J. Parallel Emergent Distrib.
    /// Syst. 22), the FEAST multigrid's.
    fn local_inverses(
        lay: &LevelLayout,
        a: &Csr<f32>,
        out: &mut Vec<f32>,
    ) -> Result<(), LinearSolverError> {
        let nloc = lay.nloc();
        // every entry is overwritten below: a kept buffer of the right size is reused as it is
        out.resize(lay.n_cells() * nloc * nloc, 0.0);
        let mut loc = vec![usize::MAX; a.n_rows()];
        // the block, column-major (the sweep's layout)
        let mut block = vec![0.0f64; nloc * nloc];
        let (mut col, mut swaps) = (Vec::new(), Vec::new());
        for c in 0..lay.n_cells() {
            let idx = &lay.cell_dofs[c * nloc..(c + 1) * nloc];
            for (k, &i) in idx.iter().enumerate() {
                loc[i] = k;
            }
            block.iter_mut().for_each(|v| *v = 0.0);
            for (ra, &i) in idx.iter().enumerate() {
                for (j, v) in a.row(i) {
                    if loc[j] != usize::MAX {
                        block[loc[j] * nloc + ra] = v;
                    }
                }
            }
            for &i in idx {
                loc[i] = usize::MAX;
            }
            if !gauss_jordan_inverse(&mut block, nloc, &mut col, &mut swaps) {
                return Err(LinearSolverError::Singular {
                    solver: NAME,
                    detail: format!("the Vanka block of cell {c} is singular"),
                });
            }
            for (o, &v) in out[c * nloc * nloc..(c + 1) * nloc * nloc]
                .iter_mut()
                .zip(&block)
            {
                *o = v as f32;
            }
        }
        Ok(())
    }
}

/// Overwrites the column-major n × n matrix `a` with its inverse by Gauss–Jordan elimination
/// with partial pivoting, in place (Golub & Van Loan, "Matrix Computations", §3.4; the
/// in-place form of Press et al., "Numerical Recipes", §2.1): each step turns the pivot
/// column into the inverse's column where [A | I] would keep a second n × n half, so the
/// work is n³ instead of 2n³. The row interchanges are undone at the end as column
/// interchanges, last first. `false` if a pivot column is zero (A singular); `a` is then
/// left part-way.
///
/// Hand-written because this is the multigrid setup's inner loop, one small inverse per cell
/// and level: for a 21 × 21 Stokes block nalgebra's `try_inverse` took 8.9 µs and faer's
/// `partial_piv_lu().inverse()` 42 µs (allocation and dispatch sized for large matrices).
/// This one, whose every update is a contiguous column axpy, takes 3.4 µs for it and 23 µs
/// for the 48 × 48 block of the elastic model (u, p, B), against 4.0 and 37 µs for the
/// augmented [A | I] form it replaced (each with a copy of the block; alternated rounds in
/// one process, one thread, this project's 2-core AMD EPYC machine). `col` and `swaps` are
/// buffers.
fn gauss_jordan_inverse(
    a: &mut [f64],
    n: usize,
    col: &mut Vec<f64>,
    swaps: &mut Vec<usize>,
) -> bool {
    debug_assert_eq!(a.len(), n * n);
    swaps.clear();
    for k in 0..n {
        // the pivot: the largest entry of column k at or below the diagonal
        let (p, &pv) = a[k * n + k..(k + 1) * n]
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.abs().total_cmp(&y.1.abs()))
            .expect("n > 0");
        let p = p + k;
        if pv == 0.0 || !pv.is_finite() {
            return false;
        }
        if p != k {
            for j in 0..n {
                a.swap(j * n + k, j * n + p);
            }
        }
        swaps.push(p);
        let inv_pivot = 1.0 / a[k * n + k];
        // the multipliers m = column k without its pivot row: row k is divided by the
        // pivot, and every other row i loses mᵢ times it
        col.clear();
        col.extend_from_slice(&a[k * n..(k + 1) * n]);
        col[k] = 0.0;
        for (j, cj) in a.chunks_exact_mut(n).enumerate() {
            if j == k {
                continue;
            }
            let g = cj[k] * inv_pivot;
            cj[k] = g;
            if g != 0.0 {
                for (x, &m) in cj.iter_mut().zip(col.iter()) {
                    *x -= g * m;
                }
            }
        }
        // column k becomes that of the inverse: −m / pivot, and 1 / pivot on the diagonal
        let ck = &mut a[k * n..(k + 1) * n];
        for (x, &m) in ck.iter_mut().zip(col.iter()) {
            *x = -m * inv_pivot;
        }
        ck[k] = inv_pivot;
    }
    for (k, &p) in swaps.iter().enumerate().rev() {
        if p != k {
            for i in 0..n {
                a.swap(k * n + i, p * n + i);
            }
        }
    }
    true
}

/// The buffers of one level of a cycle: its residual, the restricted residual and the
/// coarse correction.
#[derive(Debug, Clone, Default)]
struct CycleWork {
    r: Vec<f64>,
    bc: Vec<f64>,
    xc: Vec<f64>,
}

/// Geometric multigrid as a linear solver (see the module documentation).
pub struct Multigrid {
    levels: Levels,
    /// One buffer set per level but the coarsest, reused by every cycle.
    work: Vec<CycleWork>,
    /// The fine matrix, for FGMRES' products.
    fine: Option<CscMatrix>,
    coarse_patterns: Vec<Arc<SparsityPattern>>,
    coarse_lu: FaerLu,
    timings: SolverTimings,
    /// Iterations (cycles or FGMRES iterations) of the last solve.
    pub last_iterations: usize,
    /// Relative residual after each cycle of the last stand-alone solve.
    pub last_history: Vec<f64>,
    /// [`LinearSolver::set_target_residual`].
    target_residual: Option<f64>,
    /// A cycle's right-hand side and result in the levels' numbering ([`Levels::apply_cycle`]),
    /// kept for every cycle of `solve_in_place` and `precondition`.
    cycle_rhs: Vec<f64>,
    cycle_x: Vec<f64>,
    /// From the caller's numbering of the unknowns to the levels' ([`Hierarchy::renumbered`]);
    /// `None` for a single level. The caller's matrix and vectors stay in theirs: the level
    /// operators are built renumbered, and every cycle renumbers its right-hand side and its
    /// result.
    renumbering: Option<Renumbering>,
}

/// The smallest relative residual a solve is asked for, whatever the caller's target: about
/// what double-precision products with the matrix can resolve.
const MIN_REL_TOL: f64 = 1e-13;

impl Multigrid {
    pub fn new(dofs: &DofMap, settings: MultigridSettings) -> Self {
        Self::with_numbering(dofs, settings, true)
    }

    /// With the levels renumbered in the sweep order ([`Hierarchy::renumbered`]) or in the
    /// dof map's numbering (to compare the two).
    fn with_numbering(dofs: &DofMap, settings: MultigridSettings, renumber: bool) -> Self {
        let hierarchy = Hierarchy::from_dofmap(dofs, settings.coarsest_cells);
        let (hierarchy, renumbering) = if renumber && hierarchy.n_levels() > 1 {
            let (h, order) = hierarchy.renumbered();
            (h, Some(Renumbering::new(order)))
        } else {
            (hierarchy, None)
        };
        Self {
            levels: Levels {
                hierarchy,
                settings,
                ops: Vec::new(),
            },
            fine: None,
            coarse_patterns: Vec::new(),
            coarse_lu: FaerLu::new(),
            work: Vec::new(),
            timings: SolverTimings::default(),
            last_iterations: 0,
            last_history: Vec::new(),
            target_residual: None,
            cycle_rhs: Vec::new(),
            cycle_x: Vec::new(),
            renumbering,
        }
    }

    pub fn hierarchy(&self) -> &Hierarchy {
        &self.levels.hierarchy
    }

    pub fn settings(&self) -> &MultigridSettings {
        &self.levels.settings
    }

    /// Changes the cycle, smoothing, damping or tolerance between solves; the coarsest level
    /// stays the one the hierarchy was built with. The damping takes effect at once, the
    /// rest too (nothing of the factorisation depends on them).
    pub fn set_settings(&mut self, settings: MultigridSettings) {
        self.levels.settings = MultigridSettings {
            coarsest_cells: self.levels.settings.coarsest_cells,
            ..settings
        };
    }
}

impl LinearSolver for Multigrid {
    fn name(&self) -> &'static str {
        NAME
    }

    fn factor(&mut self, a: &CscMatrix) -> Result<(), LinearSolverError> {
        let t = Instant::now();
        let h = &self.levels.hierarchy;
        let nl = h.n_levels();
        if a.n() != h.levels[0].n_dofs {
            return Err(LinearSolverError::Backend {
                solver: NAME,
                detail: format!(
                    "matrix of {} unknowns for a hierarchy of {}",
                    a.n(),
                    h.levels[0].n_dofs
                ),
            });
        }
        // each level's matrix rounded to single precision, and the Vanka inverses of its
        // blocks as rounded: each local solve is then exact for the operator whose residuals
        // the sweep computes
        // the last setup's operators, whose buffers are reused where the pattern is the same;
        // until this one succeeds there is none (a failed setup leaves no solver)
        let mut old = std::mem::take(&mut self.levels.ops).into_iter();
        let old_fine = self.fine.take();
        // the fine matrix in the levels' numbering (the coarse ones are made in it)
        let renumbering = self.renumbering.as_ref();
        let mut level_operator = |l: usize, m: &CscMatrix, constrained: Vec<bool>| {
            let r = if l == 0 { renumbering } else { None };
            let (a, source, mut local_inv) = match old.next() {
                Some(mut op) => {
                    if Arc::ptr_eq(&op.pattern, &m.pattern)
                        && refill_single(&mut op.a, &op.source, m)
                    {
                        (op.a, op.source, op.local_inv)
                    } else {
                        let (a, source) = to_csr_single(m, r);
                        // the inverses' buffer serves whatever the matrix' structure
                        (a, source, op.local_inv)
                    }
                }
                None => {
                    let (a, source) = to_csr_single(m, r);
                    (a, source, Vec::new())
                }
            };
            if l + 1 < nl {
                Levels::local_inverses(&h.levels[l], &a, &mut local_inv)?;
            } else {
                local_inv = Vec::new();
            }
            Ok::<_, LinearSolverError>(LevelOperator {
                a,
                constrained,
                local_inv,
                pattern: m.pattern.clone(),
                source,
            })
        };
        let mut constrained = constrained_rows(a);
        if let Some(r) = renumbering {
            constrained = (0..a.n()).map(|i| constrained[r.old[i] as usize]).collect();
        }
        let mut ops = vec![level_operator(0, a, constrained)?];
        let mut coarse_csc: Option<CscMatrix> = None;
        for l in 0..nl - 1 {
            let src = &h.sources[l];
            let cf = &ops[l].constrained;
            let cc: Vec<bool> = (0..src.n_rows())
                .map(|j| src.row(j).any(|(i, _)| cf[i]))
                .collect();
            let m = galerkin(
                coarse_csc.as_ref().unwrap_or(a),
                if l == 0 { renumbering } else { None },
                cf,
                &h.p[l],
                &h.pt[l],
                &cc,
                self.coarse_patterns.get(l),
            );
            if self.coarse_patterns.len() == l {
                self.coarse_patterns.push(m.pattern.clone());
            } else {
                self.coarse_patterns[l] = m.pattern.clone();
            }
            ops.push(level_operator(l + 1, &m, cc)?);
            coarse_csc = Some(m);
        }
        self.coarse_lu.factor(coarse_csc.as_ref().unwrap_or(a))?;
        self.levels.ops = ops;
        // FGMRES' fine matrix, into the old one's buffer when the pattern is the same
        self.fine = Some(match old_fine {
            Some(mut f) if Arc::ptr_eq(&f.pattern, &a.pattern) => {
                f.values.copy_from_slice(&a.values);
                f
            }
            _ => a.clone(),
        });
        self.timings = SolverTimings {
            symbolic_s: 0.0,
            numeric_s: t.elapsed().as_secs_f64(),
            solve_s: 0.0,
        };
        Ok(())
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        let Some(fine) = self.fine.as_ref() else {
            return Err(LinearSolverError::NotFactored { solver: NAME });
        };
        let t = Instant::now();
        let b = rhs.to_vec();
        let bnorm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let mut x = vec![0.0; b.len()];
        self.last_history.clear();
        let settings = self.levels.settings;
        // the caller's target instead of rel_tol, but no tighter than rounding allows
        let tol = match self.target_residual {
            Some(t) => t.max(MIN_REL_TOL * bnorm),
            None => settings.rel_tol * bnorm,
        };
        let levels = &self.levels;
        let renumbering = self.renumbering.as_ref();
        let (cycle_b, cycle_x) = (&mut self.cycle_rhs, &mut self.cycle_x);
        let lu = &mut self.coarse_lu;
        let work = &mut self.work;
        work.resize(levels.hierarchy.n_levels(), CycleWork::default());
        let history = &mut self.last_history;
        // Err: the iterations, and the residuals before and after the last restart cycle
        // where FGMRES stopped on stagnation
        let outcome: Result<usize, (usize, Option<(f64, f64)>)> = if bnorm == 0.0 {
            Ok(0)
        } else {
            match settings.mode {
                MgMode::Cycles => {
                    // x ← x + C(b − A x) with the defect in double precision and the
                    // cycle C from a zero start: the same iterates as cycling on x itself
                    // in exact arithmetic, and the single-precision level matrices then
                    // limit the accuracy of each correction, not of x
                    let mut r = b.clone();
                    let mut e = vec![0.0; b.len()];
                    let mut ax = vec![0.0; b.len()];
                    let mut k = 0;
                    loop {
                        if k == settings.max_iterations {
                            break Err((k, None));
                        }
                        e.copy_from_slice(&r);
                        levels.apply_cycle(lu, work, renumbering, &mut e, cycle_b, cycle_x)?;
                        x.iter_mut().zip(&e).for_each(|(x, e)| *x += e);
                        k += 1;
                        fine.mul_vec(&x, &mut ax);
                        r.iter_mut()
                            .zip(&b)
                            .zip(&ax)
                            .for_each(|((r, b), ax)| *r = b - ax);
                        let rn = r.iter().map(|v| v * v).sum::<f64>().sqrt();
                        history.push(rn / bnorm);
                        if !rn.is_finite() {
                            break Err((k, None));
                        }
                        if rn <= tol {
                            break Ok(k);
                        }
                    }
                }
                MgMode::Fgmres => {
                    let out = fgmres(
                        &|v, y| fine.mul_vec(v, y),
                        &mut |v: &mut [f64]| {
                            levels.apply_cycle(lu, work, renumbering, v, cycle_b, cycle_x)
                        },
                        &b,
                        &mut x,
                        &GmresSettings {
                            restart: 30,
                            max_iterations: settings.max_iterations,
                            tol,
                        },
                    )?;
                    if out.converged {
                        Ok(out.iterations)
                    } else {
                        Err((out.iterations, out.stagnated))
                    }
                }
            }
        };
        self.timings.solve_s = t.elapsed().as_secs_f64();
        match outcome {
            Ok(k) => {
                self.last_iterations = k;
                rhs.copy_from_slice(&x);
                Ok(())
            }
            Err((k, stagnated)) => {
                self.last_iterations = k;
                // the tolerance of this solve (the caller's target, if any), relative
                let mut detail = format!(
                    "no convergence to a relative residual of {:.1e} in {k} iterations",
                    tol / bnorm
                );
                if let Some((before, after)) = stagnated {
                    detail += &format!(
                        " (stagnated: the last restart cycle took it from {:.2e} to {:.2e})",
                        before / bnorm,
                        after / bnorm
                    );
                }
                Err(LinearSolverError::NotConverged {
                    solver: NAME,
                    detail,
                })
            }
        }
    }

    fn timings(&self) -> SolverTimings {
        self.timings
    }

    fn iterations(&self) -> usize {
        self.last_iterations
    }

    fn set_target_residual(&mut self, target: Option<f64>) {
        self.target_residual = target;
    }

    fn is_iterative(&self) -> bool {
        true
    }

    fn precondition(&mut self, v: &mut [f64]) -> Result<(), LinearSolverError> {
        if self.fine.is_none() {
            return Err(LinearSolverError::NotFactored { solver: NAME });
        }
        self.work
            .resize(self.levels.hierarchy.n_levels(), CycleWork::default());
        // the cycle's right-hand side and result in kept buffers: this runs once per FGMRES
        // iteration
        self.levels.apply_cycle(
            &mut self.coarse_lu,
            &mut self.work,
            self.renumbering.as_ref(),
            v,
            &mut self.cycle_rhs,
            &mut self.cycle_x,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fem::dofmap::{Field, FieldSet};
    use crate::fem::mesh::QuadMesh;
    use crate::flow::boundary::{dirichlet_everywhere, SpaceTimeVector, VelocityBc};
    use crate::flow::navier_stokes::ViscousForm;
    use crate::flow::steady::SteadyFlow;
    use crate::newton::NewtonSettings;

    /// The interpolant on `lay` of x²y² + xy (in Q2 on axis-parallel rectangles) in every Q2
    /// field and of 0.3 − 1.2x + 0.7y (in P1disc) in every P1disc field.
    fn interpolant(lay: &LevelLayout) -> Vec<f64> {
        let q = |p: [f64; 2]| p[0] * p[0] * p[1] * p[1] + p[0] * p[1];
        let lin = [0.3, -1.2, 0.7];
        let mut v = vec![0.0; lay.n_dofs];
        for &(kind, off) in &lay.fields {
            match kind {
                FieldKind::Q2 => {
                    for (k, p) in lay.coords.iter().enumerate() {
                        v[off + k] = q(*p);
                    }
                }
                FieldKind::P1Disc => {
                    for (c, g) in lay.cell_q2.iter().enumerate() {
                        let xc = lay.coords[g[8]];
                        v[off + 3 * c] = lin[0] + lin[1] * xc[0] + lin[2] * xc[1];
                        v[off + 3 * c + 1] = lin[1];
                        v[off + 3 * c + 2] = lin[2];
                    }
                }
            }
        }
        v
    }

    /// P maps the coarse interpolant of a function of the coarse space to its fine
    /// interpolant.
    #[test]
    fn prolongation_interpolates_q2_and_p1disc_functions_exactly() {
        let mesh = QuadMesh::rectangle([0.0, 2.0], [-1.0, 0.5], 2, 3).refined(3);
        let dofs = DofMap::new(&mesh, &FieldSet::flow());
        let h = Hierarchy::from_dofmap(&dofs, 6);
        // 6·64 cells → 6·16 → 6·4 → 6 cells
        assert_eq!(h.n_levels(), 4);
        for l in 0..h.n_levels() - 1 {
            let (fine, coarse) = (interpolant(&h.levels[l]), interpolant(&h.levels[l + 1]));
            let p = &h.p[l];
            for (i, want) in fine.iter().enumerate() {
                let got: f64 = p.row(i).map(|(j, w)| w * coarse[j]).sum();
                assert!(
                    (got - want).abs() < 1e-12,
                    "level {l}, dof {i}: {got} vs {want}"
                );
            }
        }
        // the same in the sweep order: the renumbered P is P with its rows and columns moved
        let orders: Vec<Vec<u32>> = h.levels.iter().map(sweep_order).collect();
        let (r, fine_order) = h.clone().renumbered();
        assert_eq!(fine_order, orders[0]);
        for l in 0..h.n_levels() - 1 {
            let (mut fine, mut coarse) = (
                vec![0.0; h.levels[l].n_dofs],
                vec![0.0; h.levels[l + 1].n_dofs],
            );
            for (i, v) in interpolant(&h.levels[l]).into_iter().enumerate() {
                fine[orders[l][i] as usize] = v;
            }
            for (i, v) in interpolant(&h.levels[l + 1]).into_iter().enumerate() {
                coarse[orders[l + 1][i] as usize] = v;
            }
            for (i, want) in fine.iter().enumerate() {
                let got: f64 = r.p[l].row(i).map(|(j, w)| w * coarse[j]).sum();
                assert!((got - want).abs() < 1e-12, "renumbered level {l}, dof {i}");
            }
        }
    }

    /// The renumbering changes the cycle by rounding only: one W(1,1) cycle and a whole
    /// FGMRES solve agree with those in the dof map's numbering, on Stokes and on
    /// Navier–Stokes.
    #[test]
    fn the_renumbered_levels_give_the_same_cycle_and_solution() {
        for (ns, outflow) in [(false, false), (false, true), (true, true)] {
            // without an outflow the pressure is pinned, and a coarse P1disc dof constrained
            // when any child's is (the sources)
            let (dofs, a, b) = system(4, ns, outflow);
            // three levels: 256, 64 and 16 cells
            let settings = MultigridSettings {
                coarsest_cells: 16,
                ..settings_by_name("mg-w1").unwrap()
            };
            let mut plain = Multigrid::with_numbering(&dofs, settings, false);
            let mut renumbered = Multigrid::new(&dofs, settings);
            assert!(plain.renumbering.is_none() && renumbered.renumbering.is_some());
            plain.factor(&a).unwrap();
            renumbered.factor(&a).unwrap();
            // the same single-precision values, summed in another order: the cycles 3.3e-15,
            // 1.1e-14 and 2.8e-15 apart (relative), the solutions 1.1e-15, 2.5e-14 and 2.5e-15
            type Apply = fn(&mut Multigrid, &mut [f64]) -> Result<(), LinearSolverError>;
            let applies: [(&str, Apply); 2] = [
                ("cycle", <Multigrid as LinearSolver>::precondition),
                ("solution", <Multigrid as LinearSolver>::solve_in_place),
            ];
            for (what, apply) in applies {
                let (mut v1, mut v2) = (b.clone(), b.clone());
                apply(&mut plain, &mut v1).unwrap();
                apply(&mut renumbered, &mut v2).unwrap();
                let d = rel_diff(&v1, &v2);
                assert!(
                    d < 1e-12,
                    "ns {ns}, outflow {outflow}: the {what}s differ by {d:e}"
                );
            }
            assert_eq!(
                plain.last_iterations, renumbered.last_iterations,
                "ns {ns}, outflow {outflow}"
            );
        }
    }

    /// A solve that does not converge says to which relative residual: the caller's
    /// target, not the settings' tolerance.
    #[test]
    fn no_convergence_names_the_tolerance_of_the_solve() {
        let (dofs, a, b) = system(4, false, true);
        let settings = MultigridSettings {
            coarsest_cells: 16,
            max_iterations: 1,
            ..MultigridSettings::default()
        };
        let mut mg = Multigrid::new(&dofs, settings);
        mg.factor(&a).unwrap();
        let bnorm = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        mg.set_target_residual(Some(3e-9 * bnorm));
        let mut x = b.clone();
        let err = mg.solve_in_place(&mut x).unwrap_err().to_string();
        assert!(
            err.contains("relative residual of 3.0e-9 in 1 iterations"),
            "{err}"
        );
    }

    /// The sweep order is a permutation that numbers the dofs of each cell, from the first,
    /// before any dof first met in a later cell.
    #[test]
    fn the_sweep_order_numbers_the_dofs_by_first_visit() {
        let mesh = QuadMesh::unit_square(3);
        let dofs = DofMap::new(&mesh, &FieldSet::fluid_solid(true));
        let lay = LevelLayout::from_dofmap(&dofs);
        let order = sweep_order(&lay);
        let mut seen = vec![false; lay.n_dofs];
        for &n in &order {
            assert!(!std::mem::replace(&mut seen[n as usize], true), "{n} twice");
        }
        let nloc = lay.nloc();
        let mut met = vec![false; lay.n_dofs];
        let mut distinct = 0;
        for c in 0..lay.n_cells() {
            let cell = &lay.cell_dofs[c * nloc..(c + 1) * nloc];
            for &d in cell {
                distinct += usize::from(!std::mem::replace(&mut met[d], true));
            }
            // the dofs met so far are exactly the first `distinct` new indices
            let numbered = (0..lay.n_dofs)
                .filter(|&d| met[d])
                .map(|d| order[d] as usize);
            assert_eq!(numbered.max(), Some(distinct - 1), "cell {c}");
        }
        let first: Vec<u32> = lay.cell_dofs[..nloc].iter().map(|&d| order[d]).collect();
        let mut sorted = first.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..nloc as u32).collect::<Vec<_>>());
        // a Q2 node's fields are neighbours: u1 and u2 of the first node
        assert_eq!((first[0], first[9]), (0, 1));
    }

    #[test]
    fn gauss_jordan_gives_the_inverse_and_detects_a_singular_block() {
        // a nonsymmetric 7 × 7 block with a zero leading entry (so the first step pivots)
        let n = 7;
        let a: Vec<f64> = (0..n * n)
            .map(|k| {
                let (i, j) = (k % n, k / n);
                if i == 0 && j == 0 {
                    0.0
                } else {
                    ((i * 5 + j * 3) % 7) as f64 - 2.5 + if i == j { 4.0 } else { 0.0 }
                }
            })
            .collect();
        let (mut col, mut swaps) = (Vec::new(), Vec::new());
        // max |M M⁻¹ − I| of the inverse Gauss–Jordan gives, for the column-major n × n `m`
        let mut inverse_defect = |m: &[f64], n: usize, swaps: &mut Vec<usize>| {
            let mut inv = m.to_vec();
            assert!(gauss_jordan_inverse(&mut inv, n, &mut col, swaps));
            let (mm, im) = (
                nalgebra::DMatrix::from_column_slice(n, n, m),
                nalgebra::DMatrix::from_column_slice(n, n, &inv),
            );
            (&mm * &im - nalgebra::DMatrix::<f64>::identity(n, n)).amax()
        };
        let defect = inverse_defect(&a, n, &mut swaps);
        assert!(defect < 1e-13, "A A⁻¹ − I = {defect:e}");
        // an anti-diagonal-dominant 21 × 21 block (the size of a Q2/P1disc cell's): every
        // step interchanges rows, so the interchanges are undone in the right order
        let n21 = 21;
        let b: Vec<f64> = (0..n21 * n21)
            .map(|k| {
                let (i, j) = (k % n21, k / n21);
                let anti = if i + j == n21 - 1 {
                    10.0 + i as f64
                } else {
                    0.0
                };
                anti + ((i * 7 + j * 11) % 13) as f64 / 13.0 - 0.5
            })
            .collect();
        let defect = inverse_defect(&b, n21, &mut swaps);
        assert!(swaps.iter().enumerate().filter(|(k, &p)| p != *k).count() >= 10);
        assert!(defect < 1e-13, "B B⁻¹ − I = {defect:e}");
        // two equal columns
        let mut singular = a.clone();
        singular.copy_within(0..n, n);
        assert!(!gauss_jordan_inverse(
            &mut singular,
            n,
            &mut col,
            &mut swaps
        ));
    }

    /// The steady flow Jacobian (Stokes, or Navier–Stokes ν = 0.02 at a swirling state) on
    /// the distorted unit square, Dirichlet everywhere (pinned pressure) or with a
    /// do-nothing right side; the right-hand side −R.
    fn system(level: usize, ns: bool, outflow: bool) -> (DofMap, CscMatrix, Vec<f64>) {
        let mesh = QuadMesh::distorted_unit_square(level);
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]) * p[0], 0.3 * p[0] * p[0]];
        let f = |p: [f64; 2]| [p[0].sin() * p[1], p[1].cos()];
        let boundary = mesh
            .boundary_parts
            .iter()
            .map(|p| {
                let bc = if outflow && p.name == "right" {
                    VelocityBc::DoNothing
                } else {
                    VelocityBc::Dirichlet(&g as &SpaceTimeVector)
                };
                (p.name.as_str(), bc)
            })
            .collect();
        let problem = SteadyFlow {
            nu: if ns { 0.02 } else { 1.0 },
            convection: ns,
            viscous: ViscousForm::Gradient,
            forcing: Some(&f),
            boundary: if outflow {
                boundary
            } else {
                dirichlet_everywhere(&mesh, &g)
            },
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let (disc, mut x) = problem.discretise(&mesh).unwrap();
        let asm = &disc.assembler;
        let dofs = disc.dofs().clone();
        if ns {
            let (u1, u2) = (dofs.offset(Field::U1), dofs.offset(Field::U2));
            for (k, p) in dofs.q2_coords.iter().enumerate() {
                if !asm.is_constrained(u1 + k) {
                    x[u1 + k] = p[1] - 0.5;
                    x[u2 + k] = 0.5 - p[0];
                }
            }
        }
        let mut jac = asm.new_matrix();
        let mut r = vec![0.0; asm.n_dofs()];
        asm.residual_and_jacobian(&problem.kernel(), &x, &mut r, &mut jac);
        (dofs, jac, r.iter().map(|v| -v).collect())
    }

    /// The multigrid `name` coarsened down to 16 cells (the unit square's level 2), not to
    /// the default's 256: the hierarchy of a level-5 problem then has four levels, as deep
    /// as the default's at level 7, at a size the tests can afford.
    fn deep(name: &str, dofs: &DofMap) -> Box<dyn LinearSolver> {
        let settings = MultigridSettings {
            coarsest_cells: 16,
            ..settings_by_name(name).expect("a multigrid name")
        };
        Box::new(Multigrid::new(dofs, settings))
    }

    fn rel_diff(a: &[f64], b: &[f64]) -> f64 {
        let d: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
        let n: f64 = b.iter().map(|y| y * y).sum();
        (d / n).sqrt()
    }

    /// The W-cycles (`mg-w` W(2,2), `mg-w1` W(1,1)) keep FGMRES' iteration count on the
    /// pinned Stokes Jacobian the same from level to level (the V-cycle's grows by one or two
    /// per level there, see [`NAMES`]), and reach the LU solution.
    #[test]
    fn a_w_cycle_keeps_the_pinned_stokes_iterations_level_independent() {
        for name in ["mg-w", "mg-w1"] {
            w_cycle_iterations_are_level_independent(name);
        }
    }

    fn w_cycle_iterations_are_level_independent(name: &str) {
        let (mut counts, mut v_counts) = (Vec::new(), Vec::new());
        for level in 3..=5 {
            let (dofs, jac, b) = system(level, false, false);
            let mut lu = crate::discretisation::linear_solver("faer", &dofs).unwrap();
            lu.factor(&jac).unwrap();
            let mut direct = b.clone();
            lu.solve_in_place(&mut direct).unwrap();
            let mut mg = deep(name, &dofs);
            mg.factor(&jac).unwrap();
            let mut x = b.clone();
            mg.solve_in_place(&mut x).unwrap();
            let d = rel_diff(&x, &direct);
            assert!(d < 1e-8, "level {level}: |x − x_LU|/|x_LU| = {d:e}");
            counts.push(mg.iterations());
            // the V-cycle beside it, for the message
            let mut v = deep("mg", &dofs);
            v.factor(&jac).unwrap();
            let mut xv = b.clone();
            v.solve_in_place(&mut xv).unwrap();
            v_counts.push(v.iterations());
        }
        let (lo, hi) = (counts.iter().min().unwrap(), counts.iter().max().unwrap());
        assert!(
            hi - lo <= 1 && *hi <= 15,
            "FGMRES iterations at levels 3–5: {name} {counts:?}, V-cycle {v_counts:?}"
        );
    }

    /// Newton asks an iterative solver for a residual below its own tolerance
    /// (`LinearSolver::set_target_residual`), so a linear problem ends in one Newton step;
    /// with the multigrid's relative tolerance alone (1e-10 of ‖R₀‖ ≫ 1) a second solve
    /// and a second setup followed.
    #[test]
    fn newton_solves_stokes_in_one_multigrid_step() {
        let mesh = QuadMesh::distorted_unit_square(4);
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]) * p[0], 0.3 * p[0] * p[0]];
        // a large right-hand side, so that the relative tolerance alone would not do
        let f = |p: [f64; 2]| [1e3 * p[0].sin() * p[1], 1e3 * p[1].cos()];
        let problem = SteadyFlow {
            nu: 1.0,
            convection: false,
            viscous: ViscousForm::Gradient,
            forcing: Some(&f),
            boundary: dirichlet_everywhere(&mesh, &g),
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let solve = |name: &str| {
            let (disc, mut x) = problem.discretise(&mesh).unwrap();
            let mut solver = if NAMES.contains(&name) {
                deep(name, disc.dofs())
            } else {
                crate::discretisation::linear_solver(name, disc.dofs()).unwrap()
            };
            let rep = problem.solve_on(&disc, &mut x, solver.as_mut()).unwrap();
            (x, rep)
        };
        let (x_lu, _) = solve("faer");
        for name in ["mg", "mg-w", "mg-w1"] {
            let (x, rep) = solve(name);
            // rel_tol ‖R₀‖ of the multigrid alone would be above abs_tol = 1e-10
            assert!(rep.residuals[0] > 10.0, "{name}: {rep:?}");
            assert_eq!(
                (rep.iterations, rep.factorisations),
                (1, 1),
                "{name}: {rep:?}"
            );
            let d = rel_diff(&x, &x_lu);
            assert!(d < 1e-10, "{name}: |x − x_LU|/|x_LU| = {d:e}");
        }
    }

    /// A setup on a matrix with the kept pattern (the same `Arc`: the next Newton step's
    /// Jacobian) refills the kept level matrices and inverses in place and solves as a fresh
    /// multigrid does. Stokes values after Navier–Stokes ones are refilled (their stored
    /// zeros kept: the same solution up to the summation order); Navier–Stokes values after
    /// Stokes ones have nonzeros where the single-precision copies left zeros out, so those
    /// are rebuilt, and the solution is the fresh one to the last bit.
    #[test]
    fn a_new_matrix_on_the_kept_pattern_gives_the_fresh_setups_solution() {
        let (dofs, jac_ns, b_ns) = system(4, true, false);
        let (_, jac_stokes, b_stokes) = system(4, false, false);
        assert_eq!(jac_ns.pattern.row_idx(), jac_stokes.pattern.row_idx());
        let on_kept = |values: &[f64]| CscMatrix {
            pattern: jac_ns.pattern.clone(),
            values: values.to_vec(),
        };
        let solve = |mg: &mut Box<dyn LinearSolver>, a: &CscMatrix, b: &[f64]| {
            mg.factor(a).unwrap();
            let mut x = b.to_vec();
            mg.solve_in_place(&mut x).unwrap();
            (x, mg.iterations())
        };
        for (first, then, b, bitwise) in [
            (&jac_ns, on_kept(&jac_stokes.values), &b_stokes, false),
            (&on_kept(&jac_stokes.values), jac_ns.clone(), &b_ns, true),
        ] {
            let mut kept = deep("mg-w", &dofs);
            kept.factor(first).unwrap();
            let (x, it) = solve(&mut kept, &then, b);
            let (y, it_fresh) = solve(&mut deep("mg-w", &dofs), &then, b);
            assert_eq!(it, it_fresh);
            let d = rel_diff(&x, &y);
            if bitwise {
                assert!(x == y, "rebuilt: |x − y|/|y| = {d:e}");
            } else {
                assert!(d < 1e-13, "refilled: |x − y|/|y| = {d:e}");
            }
        }
    }

    /// `prolongate` carries a function of the coarse mesh's Q2/P1disc space to the once
    /// refined mesh's dofs exactly (x²y² + xy is in Q2 on rectangles, a + bx + cy in P1disc),
    /// and declines meshes that are not so related.
    #[test]
    fn prolongate_carries_a_coarse_function_to_the_refined_mesh_exactly() {
        let base = QuadMesh::rectangle([0.0, 2.0], [-1.0, 0.5], 2, 3);
        let (mc, mf) = (base.refined(1), base.refined(2));
        let (dc, df) = (
            DofMap::new(&mc, &FieldSet::flow()),
            DofMap::new(&mf, &FieldSet::flow()),
        );
        let got = prolongate(&dc, &df, &interpolant(&LevelLayout::from_dofmap(&dc)))
            .expect("related meshes");
        let want = interpolant(&LevelLayout::from_dofmap(&df));
        let err = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(err < 1e-12, "largest error {err:e}");
        // twice refined is not once refined
        let dc0 = DofMap::new(&base, &FieldSet::flow());
        assert!(prolongate(&dc0, &df, &vec![0.0; dc0.n_dofs]).is_none());
    }

    /// Newton with the multigrid on a nonlinear problem (Navier–Stokes) solves each step only
    /// to its forcing term (Eisenstat–Walker): far fewer FGMRES iterations than steps solved
    /// to 1e-12 each, the same solution to Newton's tolerance.
    #[test]
    fn inexact_newton_steps_cost_fewer_multigrid_iterations() {
        let mesh = QuadMesh::distorted_unit_square(4);
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]) * p[0], 0.3 * p[0] * p[0]];
        let f = |p: [f64; 2]| [p[0].sin() * p[1], p[1].cos()];
        let solve = |forcing: crate::newton::Forcing| {
            let problem = SteadyFlow {
                nu: 0.05,
                convection: true,
                viscous: ViscousForm::Gradient,
                forcing: Some(&f),
                boundary: dirichlet_everywhere(&mesh, &g),
                time: 0.0,
                quadrature: 3,
                newton: NewtonSettings {
                    forcing,
                    ..NewtonSettings::default()
                },
            };
            let (disc, mut x) = problem.discretise(&mesh).unwrap();
            let mut mg = deep("mg-w", disc.dofs());
            let rep = problem.solve_on(&disc, &mut x, mg.as_mut()).unwrap();
            (x, rep)
        };
        let (x_ew, ew) = solve(crate::newton::Forcing::EisenstatWalker);
        let (x_tight, tight) = solve(crate::newton::Forcing::Fixed(1e-12));
        assert!(
            2 * ew.linear_iterations < tight.linear_iterations,
            "Eisenstat–Walker {ew:?}, η = 1e-12 {tight:?}"
        );
        let d = rel_diff(&x_ew, &x_tight);
        assert!(d < 1e-8, "|x_EW − x_tight|/|x_tight| = {d:e}");
    }

    /// FGMRES with a V(2,2)-cycle reaches the LU solution, with few iterations, on the
    /// pinned Stokes and Navier–Stokes Jacobians; the `mg` name builds it.
    #[test]
    fn fgmres_with_a_v_cycle_gives_the_direct_solution() {
        for ns in [false, true] {
            let (dofs, jac, b) = system(4, ns, false);
            let mut lu = crate::discretisation::linear_solver("faer", &dofs).unwrap();
            lu.factor(&jac).unwrap();
            let mut direct = b.clone();
            lu.solve_in_place(&mut direct).unwrap();
            let mut mg = deep("mg", &dofs);
            // twice: the second factorisation reuses the coarse patterns
            for _ in 0..2 {
                mg.factor(&jac).unwrap();
                let mut x = b.clone();
                mg.solve_in_place(&mut x).unwrap();
                let d = rel_diff(&x, &direct);
                assert!(d < 1e-8, "ns = {ns}: |x − x_LU|/|x_LU| = {d:e}");
                let it = mg.iterations();
                assert!((1..=15).contains(&it), "ns = {ns}: {it} iterations");
            }
        }
    }

    /// Without a pinned pressure the V(2,2)-cycle alone contracts fast and level-independently
    /// (measured 0.06–0.09 per cycle at levels 3–5).
    #[test]
    fn v_cycles_alone_contract_without_a_pinned_pressure() {
        for level in [3, 4] {
            let (dofs, jac, b) = system(level, false, true);
            let mut mg = Multigrid::new(
                &dofs,
                MultigridSettings {
                    mode: MgMode::Cycles,
                    rel_tol: 1e-8,
                    coarsest_cells: 16,
                    ..MultigridSettings::default()
                },
            );
            mg.factor(&jac).unwrap();
            let mut x = b.clone();
            mg.solve_in_place(&mut x).unwrap();
            let h = &mg.last_history;
            let factor = h.last().unwrap().powf(1.0 / h.len() as f64);
            assert!(
                factor < 0.25,
                "level {level}: factor {factor}, history {h:?}"
            );
        }
    }
}
