//! faer's sparse LU (supernodal, partial pivoting) with a choice of fill-reducing ordering.
//!
//! faer's high-level `SymbolicLu` always orders the columns with COLAMD (Davis, Gilbert,
//! Larimore, Ng 2004). This module drives faer 0.24's lower-level building blocks instead
//! (`sparse::linalg::lu::{supernodal, simplicial}`, `qr::{col_etree, postorder,
//! column_counts_ata}`), which take an explicit column permutation, so the ordering can be
//! chosen ([`Ordering`]): COLAMD as faer does, AMD on A + Aᵀ (Amestoy, Davis, Duff 1996; the
//! ordering of UMFPACK's symmetric strategy), AMD on AᵀA, METIS on AᵀA (vendored METIS,
//! `metis.rs`), a nested dissection of the mesh (`node_ordering.rs`: the default when the
//! dof layout is known), or a permutation supplied by the caller. The pipeline
//! after the ordering is the one of faer's `factorize_symbolic_lu`: column elimination
//! tree of A·Q, its postorder, column counts of the Cholesky factor of (AQ)ᵀ(AQ) (the
//! George–Ng bound on the LU structure under any row pivoting), then the
//! simplicial/supernodal choice with faer's own flop-per-entry rule.
//!
//! Which ordering wins is decided by that bound: faer pivots strictly by magnitude, and in
//! a saddle-point matrix the zero pressure block makes it leave the diagonal, so orderings
//! for the symmetric structure (AMD on A + Aᵀ) lose badly; orderings for AᵀA win, nested
//! dissection most. See [`default_ordering`] and [`Ordering::Nodes`].
//!
//! The symbolic analysis is kept while the matrix' pattern is the same `Arc` (pointer
//! identity, see `sparse.rs`), so a Newton loop pays the ordering once per mesh.
//!
//! Singular input: faer's numeric LU reports structural rank deficiency but divides by an
//! exact zero pivot silently (`lu_in_place_recursion` has no pivot check). A zero pivot
//! always produces a non-finite value in the triangular solves, so after each numeric
//! factorisation one probe solve with a ones vector is run and a non-finite result is
//! reported as [`LinearSolverError::Singular`]; `solve_in_place` checks its result the same
//! way. Any panic inside faer is caught and reported as a back-end error.
//!
//! The factors can be kept in single precision ([`Precision::Single`], solver name
//! `faer32`) for the chord steps of a time-dependent run, where the triangular solves are
//! most of the time: on the dfg-2d2 suite at level 3 (Δt = 0.005, 1,010 steps, 6,647 chord
//! iterations, 87 factorisations, run side by side with the double-precision factors) the
//! solves took 203 s instead of 321 s, the factorisations 61 s instead of 92 s, the peak
//! memory 0.91 instead of 1.31 GB, and C_D,max, C_L,max and St agreed to 5e-9. In single
//! precision the condition estimate cannot tell a pivot that is zero up to f32 rounding
//! (an estimate of 1/ε₃₂ ≈ 1.7e7) from a regular FEM matrix, so the probe checks in f64
//! that the factors reduce its residual, ‖1 − A x‖₂ < ‖1‖₂, which the refinement needs.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;
use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::lu::partial_pivoting::factor::PartialPivLuParams;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::simplicial::EliminationTreeRef;
use faer::sparse::linalg::lu::{simplicial, supernodal};
use faer::sparse::linalg::{amd, colamd, qr, LuError, SymbolicSupernodalParams};
use faer::sparse::{FaerError, SparseColMatRef, SymbolicSparseColMatRef};
use faer::traits::ComplexField;
use faer::{Conj, MatMut, Par, Spec};

use super::node_ordering::{DofNodes, NodeGraph};
use super::{LinearSolver, LinearSolverError, SolverTimings};
use crate::sparse::{ata_pattern, transpose_pattern, CscMatrix, SparsityPattern};

const NAME: &str = "faer";

/// Condition estimate from the probe solve at or above which the matrix is reported
/// singular. A rank-deficient matrix factored in floating point gets pivots of rounding
/// size, so its estimate is O(1/ε) ≈ 4.5e15 or infinite; at 1e14 a double-precision
/// solution has at most a digit or two left. Regular FEM matrices stay orders below (the
/// L7 Stokes matrix: see the `lu_orderings` example output).
const SINGULAR_COND: f64 = 1e14;

/// faer's rule for choosing the supernodal factorisation: estimated flops per factor entry
/// above this value (`LU_SUPERNODAL_RATIO_FACTOR` × default threshold 1.0 in faer 0.24,
/// `sparse/linalg/mod.rs`).
const SUPERNODAL_FLOPS_PER_ENTRY: f64 = 40.0;

/// Fill-reducing column ordering for [`FaerLu`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ordering {
    /// COLAMD on the columns of A (faer's and SuperLU's default; orders for the Cholesky
    /// factor of AᵀA, which bounds LU fill under any row pivoting).
    Colamd,
    /// AMD on the pattern of A + Aᵀ (Amestoy, Davis, Duff 1996), postordered on the column
    /// elimination tree. Suited to (nearly) structurally symmetric matrices such as FEM
    /// saddle-point systems.
    AmdSym,
    /// AMD on the explicitly formed pattern of AᵀA: the matrix whose Cholesky factor
    /// bounds the LU factors under partial pivoting (George & Ng 1987), ordered by the
    /// minimum-degree heuristic COLAMD approximates without forming it.
    AmdAtA,
    /// METIS nested dissection on the pattern of AᵀA (Karypis & Kumar 1998), from the
    /// vendored METIS (`linsolve::metis`), in every build.
    Metis,
    /// METIS nested dissection on the node graph (one vertex per mesh node, weighted by its
    /// dofs), expanded to the dofs (`linsolve::node_ordering`).
    Nodes {
        nodes: Arc<DofNodes>,
        graph: NodeGraph,
    },
    /// A caller-supplied column permutation: `perm[k]` is the original column eliminated
    /// k-th. It is postordered on the column elimination tree (an equivalent reordering of
    /// the same elimination, done so supernodes are contiguous).
    Given(Vec<usize>),
}

/// The ordering [`FaerLu::new`] uses when it knows only the matrix: METIS on AᵀA, in every
/// build (vendored METIS). When the dof layout is known ([`FaerLu::for_layout`], what every
/// suite and scene uses) the default is [`Ordering::Nodes`] with [`NodeGraph::Cells`]: less
/// fill and a tenth of the ordering time (`linsolve::node_ordering`).
///
/// Measured on the Stokes Q2/P1disc matrices L5–L7 (one thread, numeric
/// factorisation with the symbolic analysis reused) METIS gives the least fill of L+U and the
/// fastest numeric factorisation (L6 ≈ 0.65×, L7 ≈ 0.55× the COLAMD time), at the price of a
/// slower symbolic analysis that a Newton loop pays once per mesh; on the DFG 2D-1 level-3
/// Newton solve (5 factorisations, symbolic included) with static condensation: 3.7 s
/// against COLAMD's 5.5 s, same run. COLAMD (`faer-colamd`) is the best of the orderings
/// without METIS: AMD on A + Aᵀ more than doubles the fill (partial pivoting on the zero
/// pressure block leaves the diagonal, so the symmetric structure AMD orders for is not the
/// one the LU produces), AMD on AᵀA and a pure-Rust level-structure nested dissection
/// (since removed) were 5–15% worse than COLAMD.
pub fn default_ordering() -> Ordering {
    Ordering::Metis
}

impl Ordering {
    /// Short name for tables.
    pub fn label(&self) -> &'static str {
        match self {
            Ordering::Colamd => "colamd",
            Ordering::AmdSym => "amd(A+At)",
            Ordering::AmdAtA => "amd(AtA)",
            Ordering::Metis => "metis(AtA)",
            Ordering::Nodes {
                graph: NodeGraph::Cells,
                ..
            } => "cells",
            Ordering::Nodes {
                graph: NodeGraph::QuotientAtA,
                ..
            } => "metis(nodes AtA)",
            Ordering::Given(_) => "given",
        }
    }
}

/// Sizes of the current factorisation, for fill and memory reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FactorStats {
    pub n: usize,
    pub nnz_a: usize,
    /// Whether faer's supernodal (dense-block) variant is used.
    pub supernodal: bool,
    /// Number of supernodes (0 for the simplicial variant).
    pub n_supernodes: usize,
    /// Upper bound on nnz(L) + nnz(U) − n from the column counts of chol((AQ)ᵀ(AQ))
    /// (George & Ng 1987), independent of the row pivoting.
    pub nnz_lu_bound: usize,
}

enum SymbolicKind {
    Simplicial,
    Supernodal(supernodal::SymbolicSupernodalLu<usize>),
}

/// Everything that depends only on the pattern (and the ordering).
struct Symbolic {
    pattern: Arc<SparsityPattern>,
    col_perm: Vec<usize>,
    col_perm_inv: Vec<usize>,
    /// Pattern of Aᵀ and, for each of its entries, the position of the entry in A's value
    /// array: the supernodal numeric phase needs Aᵀ with values.
    at_col_ptr: Vec<usize>,
    at_row_idx: Vec<usize>,
    at_src: Vec<usize>,
    kind: SymbolicKind,
    nnz_lu_bound: usize,
}

/// The numeric factors in the working precision `T`.
enum Factors<T> {
    None,
    Simplicial(simplicial::SimplicialLu<usize, T>),
    Supernodal(supernodal::SupernodalLu<usize, T>),
}

type Numeric = Factors<f64>;

/// The precision the factors are computed and stored in.
///
/// `Single`: A is rounded to f32, factored and solved in f32, the right-hand side and the
/// solution stay f64 at the interface. Half the bytes per factor entry and twice the SIMD
/// width: the triangular solves (memory bound) and the dense supernode kernels ran 1.6× and
/// 1.5× faster on the dfg-2d2 level-3 matrices (module docs), in 0.7× the memory. The
/// solution is then only an approximate inverse, ‖x − A⁻¹b‖ ≲ κ(A)·ε₃₂·‖x‖ up to the
/// growth factor (ε₃₂ = 6e-8; Higham 2002, ch. 9), so it is meant for an outer iteration
/// that computes its residuals in f64: the chord steps of Newton (a stale Jacobian is
/// already an approximate one) and FGMRES on a kept factorisation. That is mixed-precision
/// iterative refinement (Moler 1967; Higham 2002, ch. 12; Langou et al. 2006, "Exploiting
/// the performance of 32 bit floating point arithmetic"). It does not pay where the outer
/// iteration is sensitive to the preconditioner's quality: on the elastic cylinder-shear
/// scene with Krylov acceleration it made FGMRES refactorise 8× as often.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Precision {
    Double,
    Single,
}

/// Sparse LU from faer, on [`crate::threads::count`] threads when built (one by default;
/// [`FaerLu::with_threads`] overrides it, the benchmarks compare one thread against one).
pub struct FaerLu {
    ordering: Ordering,
    par: Par,
    probe: bool,
    relax: Option<Vec<(usize, f64)>>,
    /// Test hook: force the supernodal (`Some(true)`) or simplicial variant.
    force_supernodal: Option<bool>,
    symbolic: Option<Symbolic>,
    precision: Precision,
    numeric: Numeric,
    numeric32: Factors<f32>,
    values32: Vec<f32>,
    at_values32: Vec<f32>,
    rhs32: Vec<f32>,
    factored: bool,
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    at_values: Vec<f64>,
    numeric_mem: MemBuffer,
    solve_mem: MemBuffer,
    probe_buf: Vec<f64>,
    cond_estimate: f64,
    timings: SolverTimings,
}

impl FaerLu {
    /// The default ordering ([`default_ordering`]), one thread.
    pub fn new() -> Self {
        Self::with_ordering(default_ordering())
    }

    /// The default ordering for a matrix whose dofs are described by `nodes`: the
    /// nested dissection of the mesh's cells ([`NodeGraph::Cells`]), computed once per
    /// layout.
    pub fn for_layout(nodes: Arc<DofNodes>) -> Self {
        Self::with_ordering(Ordering::Nodes {
            nodes,
            graph: NodeGraph::Cells,
        })
    }

    pub fn with_ordering(ordering: Ordering) -> Self {
        Self {
            ordering,
            par: crate::threads::faer_par(),
            probe: true,
            relax: None,
            force_supernodal: None,
            symbolic: None,
            precision: Precision::Double,
            numeric: Numeric::None,
            numeric32: Factors::None,
            values32: Vec::new(),
            at_values32: Vec::new(),
            rhs32: Vec::new(),
            factored: false,
            row_perm: Vec::new(),
            row_perm_inv: Vec::new(),
            at_values: Vec::new(),
            numeric_mem: MemBuffer::new(StackReq::EMPTY),
            solve_mem: MemBuffer::new(StackReq::EMPTY),
            probe_buf: Vec::new(),
            cond_estimate: f64::NAN,
            timings: SolverTimings::default(),
        }
    }

    /// Runs faer's dense kernels on `threads` rayon threads (0: rayon's global pool size).
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.par = if threads == 1 {
            Par::Seq
        } else {
            Par::rayon(threads)
        };
        self
    }

    /// Factors in `precision` ([`Precision::Single`]: f32 factors for an outer iteration
    /// in f64).
    pub fn with_precision(mut self, precision: Precision) -> Self {
        self.precision = precision;
        self.numeric = Factors::None;
        self.numeric32 = Factors::None;
        self.factored = false;
        self
    }

    pub fn precision(&self) -> Precision {
        self.precision
    }

    /// Disables the probe solve after each factorisation (see the module docs). Singular
    /// matrices are then only detected by `solve_in_place`.
    pub fn without_singularity_probe(mut self) -> Self {
        self.probe = false;
        self
    }

    /// Supernode amalgamation thresholds (faer's `SymbolicSupernodalParams::relax`: two
    /// adjacent supernodes of `n` columns in total are merged if `n <= relax[k].0` and the
    /// fraction of explicit zeros stays below `relax[k].1` for some k). `None`: faer's
    /// default `[(4, 1.0), (16, 0.8), (48, 0.1), (usize::MAX, 0.05)]`.
    pub fn with_supernode_relax(mut self, relax: Option<Vec<(usize, f64)>>) -> Self {
        self.relax = relax;
        self.symbolic = None;
        self
    }

    pub fn ordering(&self) -> &Ordering {
        &self.ordering
    }

    /// Changes the ordering; the next `factor` redoes the symbolic analysis.
    pub fn set_ordering(&mut self, ordering: Ordering) {
        if ordering != self.ordering {
            self.ordering = ordering;
            self.symbolic = None;
            self.factored = false;
        }
    }

    /// Sizes of the current symbolic analysis, if any.
    pub fn stats(&self) -> Option<FactorStats> {
        let s = self.symbolic.as_ref()?;
        Some(FactorStats {
            n: s.pattern.n(),
            nnz_a: s.pattern.nnz(),
            supernodal: matches!(s.kind, SymbolicKind::Supernodal(_)),
            n_supernodes: match (&self.numeric, &self.numeric32) {
                (Factors::Supernodal(lu), _) if self.factored => lu.n_supernodes(),
                (_, Factors::Supernodal(lu)) if self.factored => lu.n_supernodes(),
                _ => 0,
            },
            nnz_lu_bound: s.nnz_lu_bound,
        })
    }

    /// ‖A‖₁·‖A⁻¹·1‖∞ from the probe solve of the last `factor` (a cheap lower estimate of
    /// the condition number κ₁-type growth); NaN when the probe is disabled.
    pub fn condition_estimate(&self) -> f64 {
        self.cond_estimate
    }

    /// The column permutation in use (`perm[k]` = original column eliminated k-th).
    pub fn col_perm(&self) -> Option<&[usize]> {
        self.symbolic.as_ref().map(|s| s.col_perm.as_slice())
    }

    /// Entries of the current simplicial factors: `(stored, nonzero)`, where `stored`
    /// counts every value faer keeps for L and U and `nonzero` those that are not exactly
    /// zero, comparable to UMFPACK's `lnz + unz − n`. The unit diagonal of L is not counted.
    ///
    /// `None` for a supernodal factorisation: faer 0.24 gives the simplicial factors
    /// (`SimplicialLu::{l,u}_factor_unsorted`) but no accessor for the supernodal storage
    /// (`SupernodalLu` has only `nrows`, `ncols`, `n_supernodes` and the solves). The
    /// symbolic bound [`FactorStats::nnz_lu_bound`] is there for both. `None` also for
    /// single-precision factors.
    pub fn factor_entries(&self) -> Option<(usize, usize)> {
        if !self.factored {
            return None;
        }
        match &self.numeric {
            Numeric::None => None,
            Numeric::Simplicial(lu) => {
                let l = lu.l_factor_unsorted();
                let u = lu.u_factor_unsorted();
                let nz = |v: &[f64]| v.iter().filter(|x| **x != 0.0).count();
                let n = lu.nrows();
                // L is stored with its unit diagonal.
                Some((
                    l.compute_nnz() + u.compute_nnz() - n,
                    nz(l.val()) + nz(u.val()) - n,
                ))
            }
            Numeric::Supernodal(_) => None,
        }
    }

    fn analyse(&self, a: &CscMatrix) -> Result<Symbolic, LinearSolverError> {
        let pat = &a.pattern;
        let n = pat.n();
        validate_pattern(pat)?;
        let a_sym = SymbolicSparseColMatRef::new_checked(n, n, pat.col_ptr(), None, pat.row_idx());
        let nnz = pat.nnz();

        let mut fwd = vec![0usize; n];
        let mut inv = vec![0usize; n];
        match &self.ordering {
            Ordering::Colamd => {
                let mut mem = MemBuffer::try_new(colamd::order_scratch::<usize>(n, n, nnz))
                    .map_err(|_| oom(n))?;
                colamd::order(
                    &mut fwd,
                    &mut inv,
                    a_sym,
                    colamd::Control::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(|e| faer_err(e, n))?;
            }
            Ordering::AmdSym => {
                // `amd::order` forms the pattern of A + Aᵀ itself; its workspace bound is
                // written for the upper triangle, nnz(A) covers the full pattern.
                let mut mem =
                    MemBuffer::try_new(amd::order_scratch::<usize>(n, nnz)).map_err(|_| oom(n))?;
                amd::order(
                    &mut fwd,
                    &mut inv,
                    a_sym,
                    amd::Control::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(|e| faer_err(e, n))?;
            }
            Ordering::AmdAtA => {
                let (cp, ri) = ata_pattern(pat);
                let ata = SymbolicSparseColMatRef::new_checked(n, n, &cp, None, &ri);
                let mut mem = MemBuffer::try_new(amd::order_scratch::<usize>(n, ri.len()))
                    .map_err(|_| oom(n))?;
                amd::order(
                    &mut fwd,
                    &mut inv,
                    ata,
                    amd::Control::default(),
                    MemStack::new(&mut mem),
                )
                .map_err(|e| faer_err(e, n))?;
            }
            Ordering::Metis => {
                fwd = super::metis::metis_column_ordering(pat)?;
                for (k, &j) in fwd.iter().enumerate() {
                    inv[j] = k;
                }
            }
            Ordering::Nodes { nodes, graph } => {
                fwd = super::node_ordering::node_ordering(pat, nodes, *graph)?;
                for (k, &j) in fwd.iter().enumerate() {
                    inv[j] = k;
                }
            }
            Ordering::Given(p) => {
                if p.len() != n {
                    return Err(backend(format!(
                        "given ordering has length {}, matrix has {n} columns",
                        p.len()
                    )));
                }
                inv.fill(usize::MAX);
                for (k, &j) in p.iter().enumerate() {
                    if j >= n || inv[j] != usize::MAX {
                        return Err(backend("given ordering is not a permutation".into()));
                    }
                    fwd[k] = j;
                    inv[j] = k;
                }
            }
        }

        let scratch = StackReq::any_of(&[
            qr::col_etree_scratch::<usize>(n, n),
            qr::postorder_scratch::<usize>(n),
            qr::column_counts_aat_scratch::<usize>(n, n),
            supernodal::factorize_supernodal_symbolic_lu_scratch::<usize>(n, n),
        ]);
        let mut mem = MemBuffer::try_new(scratch).map_err(|_| oom(n))?;
        let stack = MemStack::new(&mut mem);
        let mut etree = vec![0usize; n];
        let mut post = vec![0usize; n];

        // Postorder the column elimination tree of A·Q (COLAMD's output already is; for AMD
        // on A + Aᵀ and given orderings this makes supernodes contiguous).
        if !matches!(self.ordering, Ordering::Colamd) {
            let perm = PermRef::new_checked(&fwd, &inv, n);
            let et = qr::col_etree(a_sym, Some(perm), &mut etree, stack);
            qr::postorder(&mut post, et, stack);
            let old = fwd.clone();
            for k in 0..n {
                fwd[k] = old[post[k]];
            }
            for k in 0..n {
                inv[fwd[k]] = k;
            }
        }

        let (at_col_ptr, at_row_idx, at_src) = transpose_pattern(pat);
        let at_sym = SymbolicSparseColMatRef::new_checked(n, n, &at_col_ptr, None, &at_row_idx);
        let perm = PermRef::new_checked(&fwd, &inv, n);
        let mut col_counts = vec![0usize; n];
        let mut min_col = vec![0usize; n];
        let et = qr::col_etree(a_sym, Some(perm), &mut etree, stack);
        qr::postorder(&mut post, et, stack);
        qr::column_counts_ata(
            &mut col_counts,
            &mut min_col,
            at_sym,
            Some(perm),
            et,
            &post,
            stack,
        );

        // faer's simplicial/supernodal choice (`factorize_symbolic_lu`): estimated flops
        // per factor entry from the column counts of R (U's bound) and of the Householder-
        // like L bound `h`.
        let parent = et.into_inner();
        let mut h = vec![0usize; n];
        for &mc in &min_col {
            if mc != usize::MAX && mc < n {
                h[mc] += 1;
            }
        }
        for j in 0..n {
            if parent[j] >= 0 {
                let p = parent[j] as usize;
                h[p] += h[j].saturating_sub(1);
            }
        }
        let (mut flops, mut entries) = (0.0f64, 0.0f64);
        let mut bound = 0usize;
        for j in 0..n {
            let (hj, rj) = (h[j] as f64, col_counts[j] as f64);
            flops += hj + hj * rj;
            entries += hj + rj;
            bound += 2 * col_counts[j] - 1;
        }
        let nnz_lu_bound = bound.saturating_sub(n);
        let supernodal = self
            .force_supernodal
            .unwrap_or(n > 0 && flops / entries > SUPERNODAL_FLOPS_PER_ENTRY);
        let kind = if supernodal {
            let et = etree_ref(parent);
            let sym = supernodal::factorize_supernodal_symbolic_lu::<usize>(
                a_sym,
                Some(perm),
                &min_col,
                et,
                &col_counts,
                stack,
                SymbolicSupernodalParams {
                    relax: self
                        .relax
                        .as_deref()
                        .or(SymbolicSupernodalParams::default().relax),
                },
            )
            .map_err(|e| faer_err(e, n))?;
            SymbolicKind::Supernodal(sym)
        } else {
            SymbolicKind::Simplicial
        };
        Ok(Symbolic {
            pattern: pat.clone(),
            col_perm: fwd,
            col_perm_inv: inv,
            at_col_ptr,
            at_row_idx,
            at_src,
            kind,
            nnz_lu_bound,
        })
    }

    fn numeric(&mut self, a: &CscMatrix) -> Result<(), LinearSolverError> {
        let sym = self.symbolic.as_ref().expect("symbolic analysis present");
        let (rp, rpi) = (&mut self.row_perm, &mut self.row_perm_inv);
        let (numeric_mem, solve_mem) = (&mut self.numeric_mem, &mut self.solve_mem);
        match self.precision {
            Precision::Double => numeric_factors(
                sym,
                &a.values,
                &mut self.at_values,
                &mut self.numeric,
                (rp, rpi),
                self.par,
                (numeric_mem, solve_mem),
            ),
            Precision::Single => {
                self.values32.clear();
                self.values32.extend(a.values.iter().map(|&v| v as f32));
                if let Some(k) = (0..a.values.len())
                    .find(|&k| a.values[k].is_finite() && !self.values32[k].is_finite())
                {
                    return Err(backend(format!(
                        "matrix entry {:e} exceeds the single-precision range; use faer",
                        a.values[k]
                    )));
                }
                numeric_factors(
                    sym,
                    &self.values32,
                    &mut self.at_values32,
                    &mut self.numeric32,
                    (rp, rpi),
                    self.par,
                    (numeric_mem, solve_mem),
                )
            }
        }
    }

    /// Triangular solves with the current factors, no timing or checks.
    fn raw_solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        let sym = self.symbolic.as_ref().expect("factored");
        let perms = (sym, self.row_perm.as_slice(), self.row_perm_inv.as_slice());
        let stack = MemStack::new(&mut self.solve_mem);
        match self.precision {
            Precision::Double => solve_factors(&self.numeric, perms, rhs, self.par, stack),
            Precision::Single => {
                self.rhs32.clear();
                self.rhs32.extend(rhs.iter().map(|&v| v as f32));
                solve_factors(&self.numeric32, perms, &mut self.rhs32, self.par, stack)?;
                for (x, &y) in rhs.iter_mut().zip(&self.rhs32) {
                    *x = y as f64;
                }
                Ok(())
            }
        }
    }
}

/// faer's numeric LU of the matrix with pattern `sym.pattern` and `values` (in the
/// working precision `T`) into `factors`, with the row pivoting written to `perm`.
fn numeric_factors<T: ComplexField + Copy>(
    sym: &Symbolic,
    values: &[T],
    at_values: &mut Vec<T>,
    factors: &mut Factors<T>,
    perm: (&mut Vec<usize>, &mut Vec<usize>),
    par: Par,
    mem: (&mut MemBuffer, &mut MemBuffer),
) -> Result<(), LinearSolverError> {
    let n = sym.pattern.n();
    let pat = &sym.pattern;
    let a_ref = SparseColMatRef::new(
        SymbolicSparseColMatRef::new_checked(n, n, pat.col_ptr(), None, pat.row_idx()),
        values,
    );
    let col_perm = PermRef::new_checked(&sym.col_perm, &sym.col_perm_inv, n);
    let (rp, rpi) = perm;
    rp.resize(n, 0);
    rpi.resize(n, 0);
    let params: Spec<PartialPivLuParams, T> = Default::default();
    let (need, solve_need) = match &sym.kind {
        SymbolicKind::Simplicial => (
            simplicial::factorize_simplicial_numeric_lu_scratch::<usize, T>(n, n),
            simplicial::solve_in_place_scratch::<usize, T>(n, 1, par),
        ),
        SymbolicKind::Supernodal(s) => (
            supernodal::factorize_supernodal_numeric_lu_scratch::<usize, T>(s, params),
            supernodal::solve_in_place_scratch::<usize, T>(n, 1, par),
        ),
    };
    let (numeric_mem, solve_mem) = mem;
    ensure_mem(numeric_mem, need, n)?;
    ensure_mem(solve_mem, solve_need, n)?;
    let stack = MemStack::new(numeric_mem);
    let result = match &sym.kind {
        SymbolicKind::Simplicial => {
            if !matches!(factors, Factors::Simplicial(_)) {
                *factors = Factors::Simplicial(simplicial::SimplicialLu::new());
            }
            let Factors::Simplicial(lu) = factors else {
                unreachable!()
            };
            catch_unwind(AssertUnwindSafe(|| {
                simplicial::factorize_simplicial_numeric_lu(rp, rpi, lu, a_ref, col_perm, stack)
            }))
        }
        SymbolicKind::Supernodal(s) => {
            if !matches!(factors, Factors::Supernodal(_)) {
                *factors = Factors::Supernodal(supernodal::SupernodalLu::new());
            }
            let Factors::Supernodal(lu) = factors else {
                unreachable!()
            };
            at_values.clear();
            at_values.extend(sym.at_src.iter().map(|&k| values[k]));
            let at_ref = SparseColMatRef::new(
                SymbolicSparseColMatRef::new_checked(n, n, &sym.at_col_ptr, None, &sym.at_row_idx),
                at_values.as_slice(),
            );
            catch_unwind(AssertUnwindSafe(|| {
                supernodal::factorize_supernodal_numeric_lu(
                    rp, rpi, lu, a_ref, at_ref, col_perm, s, par, stack, params,
                )
            }))
        }
    };
    match result {
        Err(_) => Err(backend(
            "faer panicked during the numeric factorisation".into(),
        )),
        Ok(Err(LuError::SymbolicSingular { index })) => Err(LinearSolverError::Singular {
            solver: NAME,
            detail: format!("structurally rank deficient at pivot {index} of {n}"),
        }),
        Ok(Err(LuError::Generic(e))) => Err(faer_err(e, n)),
        Ok(Ok(())) => Ok(()),
    }
}

/// The triangular solves with `factors` in place on `rhs`.
fn solve_factors<T: ComplexField>(
    factors: &Factors<T>,
    (sym, row_perm, row_perm_inv): (&Symbolic, &[usize], &[usize]),
    rhs: &mut [T],
    par: Par,
    stack: &mut MemStack,
) -> Result<(), LinearSolverError> {
    let n = sym.pattern.n();
    let col_perm = PermRef::new_checked(&sym.col_perm, &sym.col_perm_inv, n);
    let row_perm = PermRef::new_checked(row_perm, row_perm_inv, n);
    let x = MatMut::from_column_major_slice_mut(rhs, n, 1);
    let r = match factors {
        Factors::None => return Err(LinearSolverError::NotFactored { solver: NAME }),
        Factors::Simplicial(lu) => catch_unwind(AssertUnwindSafe(|| {
            lu.solve_in_place_with_conj(row_perm, col_perm, Conj::No, x, par, stack)
        })),
        Factors::Supernodal(lu) => catch_unwind(AssertUnwindSafe(|| {
            lu.solve_in_place_with_conj(row_perm, col_perm, Conj::No, x, par, stack)
        })),
    };
    r.map_err(|_| backend("faer panicked during the triangular solves".into()))
}

impl Default for FaerLu {
    fn default() -> Self {
        Self::new()
    }
}

impl LinearSolver for FaerLu {
    fn name(&self) -> &'static str {
        match self.precision {
            Precision::Double => NAME,
            Precision::Single => "faer32",
        }
    }

    fn factor(&mut self, a: &CscMatrix) -> Result<(), LinearSolverError> {
        self.factored = false;
        self.timings = SolverTimings::default();
        if a.values.len() != a.nnz() {
            return Err(backend(format!(
                "{} values for a pattern with {} entries",
                a.values.len(),
                a.nnz()
            )));
        }
        let reuse = self
            .symbolic
            .as_ref()
            .is_some_and(|s| Arc::ptr_eq(&s.pattern, &a.pattern));
        if !reuse {
            let t = Instant::now();
            self.symbolic = None;
            self.symbolic = Some(self.analyse(a)?);
            self.timings.symbolic_s = t.elapsed().as_secs_f64();
        }
        let t = Instant::now();
        self.numeric(a)?;
        self.timings.numeric_s = t.elapsed().as_secs_f64();
        self.factored = true;
        if self.probe {
            let mut probe = std::mem::take(&mut self.probe_buf);
            probe.clear();
            probe.resize(a.n(), 1.0);
            let r = self.raw_solve(&mut probe);
            // (`f64::max` would skip NaN, so non-finite entries are mapped to ∞ first.)
            let xmax = probe.iter().fold(0.0f64, |m, v| {
                m.max(if v.is_finite() {
                    v.abs()
                } else {
                    f64::INFINITY
                })
            });
            // single precision: the factors must at least reduce the residual of the probe,
            // ‖1 − A x‖₂ < ‖1‖₂, or the refinement that corrects them cannot converge
            // (κ·ε₃₂ ≳ 1)
            let refinable = self.precision == Precision::Double || {
                let mut ax = vec![0.0; a.n()];
                a.mul_vec(&probe, &mut ax);
                let r2: f64 = ax.iter().map(|v| (1.0 - v) * (1.0 - v)).sum();
                r2 < a.n() as f64
            };
            self.probe_buf = probe;
            r?;
            if !refinable {
                self.factored = false;
                return Err(LinearSolverError::Singular {
                    solver: "faer32",
                    detail: "too ill-conditioned for single-precision factors: they do not \
                             reduce the probe's residual (condition number ≳ 1/ε₃₂ = 1.7e7); \
                             use faer"
                        .into(),
                });
            }
            // ‖A‖₁·‖x‖∞/‖b‖∞ with b = 1 is a lower bound on κ∞-like growth; NaN/∞ come
            // from exact zero pivots, values ≥ 1/ε from pivots that are zero up to rounding.
            self.cond_estimate = norm1(a) * xmax;
            if self.cond_estimate.is_nan() || self.cond_estimate >= SINGULAR_COND {
                self.factored = false;
                return Err(LinearSolverError::Singular {
                    solver: NAME,
                    detail: format!(
                        "probe solve gives condition estimate {:.1e} (zero pivot)",
                        self.cond_estimate
                    ),
                });
            }
        }
        Ok(())
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        if !self.factored {
            return Err(LinearSolverError::NotFactored { solver: NAME });
        }
        let n = self.symbolic.as_ref().map_or(0, |s| s.pattern.n());
        if rhs.len() != n {
            return Err(backend(format!(
                "right-hand side has length {}, matrix is {n}×{n}",
                rhs.len()
            )));
        }
        let t = Instant::now();
        self.raw_solve(rhs)?;
        self.timings.solve_s = t.elapsed().as_secs_f64();
        if rhs.iter().any(|v| !v.is_finite()) {
            return Err(LinearSolverError::Singular {
                solver: NAME,
                detail: "non-finite solution".into(),
            });
        }
        Ok(())
    }

    fn timings(&self) -> SolverTimings {
        self.timings
    }
}

/// The elimination tree reference faer's supernodal symbolic routine wants.
fn etree_ref(parent: &[isize]) -> EliminationTreeRef<'_, usize> {
    // SAFETY: `parent` is the output of `qr::col_etree` (the column elimination tree that
    // faer's own `factorize_symbolic_lu` passes here), not a hand-made array.
    unsafe { EliminationTreeRef::from_inner(parent) }
}

fn ensure_mem(buf: &mut MemBuffer, req: StackReq, n: usize) -> Result<(), LinearSolverError> {
    // `MemStack` aligns each sub-buffer itself, so an existing buffer is large enough if
    // it holds the unaligned requirement.
    if buf.len() < req.unaligned_bytes_required() {
        *buf = MemBuffer::try_new(req).map_err(|_| oom(n))?;
    }
    Ok(())
}

/// Largest column sum of |a_ij|.
fn norm1(a: &CscMatrix) -> f64 {
    let cp = a.pattern.col_ptr();
    (0..a.n())
        .map(|j| {
            a.values[cp[j]..cp[j + 1]]
                .iter()
                .map(|v| v.abs())
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

fn validate_pattern(p: &SparsityPattern) -> Result<(), LinearSolverError> {
    let (n, cp, ri) = (p.n(), p.col_ptr(), p.row_idx());
    for j in 0..n {
        if cp[j] > cp[j + 1] {
            return Err(backend(format!("column pointers decrease at column {j}")));
        }
        let rows = &ri[cp[j]..cp[j + 1]];
        if rows.windows(2).any(|w| w[0] >= w[1]) || rows.last().is_some_and(|&r| r >= n) {
            return Err(backend(format!(
                "column {j}: row indices unsorted, repeated or out of range"
            )));
        }
    }
    Ok(())
}

fn oom(n: usize) -> LinearSolverError {
    LinearSolverError::OutOfMemory { solver: NAME, n }
}

fn backend(detail: String) -> LinearSolverError {
    LinearSolverError::Backend {
        solver: NAME,
        detail,
    }
}

fn faer_err(e: FaerError, n: usize) -> LinearSolverError {
    match e {
        FaerError::OutOfMemory => oom(n),
        FaerError::IndexOverflow => backend("index overflow".into()),
        _ => backend(format!("{e:?}")),
    }
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)] // index loops mirror the matrix notation
pub(crate) mod tests {
    use super::*;
    use crate::linsolve::testmat::{q2p1_saddle_point, SaddleOptions};

    /// Dense LU solve (nalgebra, partial pivoting) as the reference.
    pub(crate) fn dense_solve(a: &CscMatrix, b: &[f64]) -> Vec<f64> {
        let n = a.n();
        let d = a.to_dense();
        let m = nalgebra::DMatrix::from_fn(n, n, |i, j| d[i][j]);
        let x = m
            .lu()
            .solve(&nalgebra::DVector::from_column_slice(b))
            .expect("dense reference is regular");
        x.as_slice().to_vec()
    }

    pub(crate) fn rel_diff(x: &[f64], y: &[f64]) -> f64 {
        let num = x.iter().zip(y).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
        let den = y.iter().map(|b| b * b).sum::<f64>();
        (num / den).sqrt()
    }

    /// A small nonsymmetric matrix with a nonsymmetric pattern and a couple of zero
    /// diagonal entries (rows need pivoting).
    pub(crate) fn small_unsymmetric() -> CscMatrix {
        let n = 9;
        let mut cols = vec![Vec::new(); n];
        let mut entries = Vec::new();
        for j in 0..n {
            for i in 0..n {
                let keep = (i == j && j % 4 != 1) || (i + 2 * j) % 5 == 0 || i == (j + 1) % n;
                if keep {
                    cols[j].push(i);
                    let v = if i == j {
                        4.0 + j as f64
                    } else {
                        ((i * 7 + j * 3) % 11) as f64 - 5.0
                    };
                    entries.push((i, j, v));
                }
            }
        }
        let pat = Arc::new(SparsityPattern::from_columns(n, cols));
        let mut a = CscMatrix::zeros(pat.clone());
        for (i, j, v) in entries {
            a.values[pat.position(i, j).unwrap()] = v;
        }
        a
    }

    fn rhs(n: usize) -> Vec<f64> {
        (0..n).map(|i| 1.0 + (i as f64 * 0.7).sin()).collect()
    }

    fn all_orderings(n: usize) -> Vec<Ordering> {
        vec![
            Ordering::Colamd,
            Ordering::AmdSym,
            Ordering::AmdAtA,
            Ordering::Metis,
            Ordering::Given((0..n).rev().collect()),
        ]
    }

    fn check_against_dense(a: &CscMatrix, s: &mut FaerLu, tol: f64) {
        let b = rhs(a.n());
        let xd = dense_solve(a, &b);
        s.factor(a).unwrap();
        let mut x = b.clone();
        s.solve_in_place(&mut x).unwrap();
        let d = rel_diff(&x, &xd);
        assert!(
            d < tol,
            "{:?}: relative difference to dense {d:e}",
            s.ordering()
        );
        let r = a.residual_norm(&x, &b) / b.iter().map(|v| v * v).sum::<f64>().sqrt();
        assert!(r < 1e-13, "{:?}: relative residual {r:e}", s.ordering());
    }

    #[test]
    fn small_unsymmetric_matches_dense_all_orderings_both_variants() {
        let a = small_unsymmetric();
        for o in all_orderings(a.n()) {
            for sn in [false, true] {
                let mut s = FaerLu::with_ordering(o.clone());
                s.force_supernodal = Some(sn);
                check_against_dense(&a, &mut s, 1e-12);
                assert_eq!(s.stats().unwrap().supernodal, sn);
            }
        }
    }

    #[test]
    fn saddle_point_with_zero_block_matches_dense() {
        // 6×6 cells: 2·13² + 3·36 = 446 unknowns, 108 of them with a zero diagonal.
        for opt in [
            SaddleOptions::stokes(),
            SaddleOptions::navier_stokes_jacobian(),
        ] {
            let a = q2p1_saddle_point(6, opt);
            for o in all_orderings(a.n()) {
                for sn in [false, true] {
                    let mut s = FaerLu::with_ordering(o.clone());
                    s.force_supernodal = Some(sn);
                    check_against_dense(&a, &mut s, 1e-9);
                }
            }
        }
    }

    /// Single-precision factors: one solve is accurate to what f32 allows (κ·ε₃₂, far
    /// above the double-precision residual), and refinement with f64 residuals,
    /// x ← x + M⁻¹(b − A x), contracts by that much per step down to the double-precision
    /// solution (Moler 1967), on both factorisation variants.
    #[test]
    fn single_precision_factors_refine_to_the_double_precision_solution() {
        let a = q2p1_saddle_point(6, SaddleOptions::navier_stokes_jacobian());
        let n = a.n();
        let b = rhs(n);
        let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
        let xd = dense_solve(&a, &b);
        for sn in [false, true] {
            let mut s = FaerLu::new().with_precision(Precision::Single);
            s.force_supernodal = Some(sn);
            assert_eq!(s.name(), "faer32");
            s.factor(&a).unwrap();
            let mut x = b.clone();
            s.solve_in_place(&mut x).unwrap();
            let first = a.residual_norm(&x, &b) / bn;
            assert!(
                first > 1e-12 && first < 1e-3,
                "supernodal {sn}: one f32 solve gives |r|/|b| = {first:e}"
            );
            let mut res = first;
            for _ in 0..4 {
                let mut r = vec![0.0; n];
                a.mul_vec(&x, &mut r);
                r.iter_mut().zip(&b).for_each(|(r, b)| *r = b - *r);
                s.solve_in_place(&mut r).unwrap();
                x.iter_mut().zip(&r).for_each(|(x, d)| *x += d);
                let next = a.residual_norm(&x, &b) / bn;
                assert!(
                    next < 1e-2 * res || next < 1e-13,
                    "supernodal {sn}: refinement {res:e} → {next:e}"
                );
                res = next;
            }
            assert!(
                rel_diff(&x, &xd) < 1e-10,
                "supernodal {sn}: refined solution"
            );
        }
        // an entry beyond f32's range is an error naming it, not an infinite factor
        let mut big = a.clone();
        big.values[0] = 1e39;
        let mut s = FaerLu::new().with_precision(Precision::Single);
        let e = s
            .factor(&big)
            .expect_err("1e39 does not fit f32")
            .to_string();
        assert!(
            e.contains("1e39") && e.contains("single-precision range"),
            "{e}"
        );
    }

    #[test]
    fn symbolic_analysis_is_reused_for_the_same_pattern_arc() {
        let a = q2p1_saddle_point(6, SaddleOptions::navier_stokes_jacobian());
        let mut s = FaerLu::new();
        s.factor(&a).unwrap();
        assert!(s.timings().symbolic_s > 0.0);
        let perm = s.col_perm().unwrap().to_vec();
        // Same Arc, other values (a different Newton iterate).
        let mut a2 = a.clone();
        for (k, v) in a2.values.iter_mut().enumerate() {
            *v *= 1.0 + 0.25 * ((k % 7) as f64 / 7.0);
        }
        check_against_dense(&a2, &mut s, 1e-9);
        assert_eq!(s.timings().symbolic_s, 0.0, "symbolic analysis redone");
        assert!(s.timings().numeric_s > 0.0);
        assert_eq!(s.col_perm().unwrap(), perm.as_slice());
        // An equal pattern in a different Arc is analysed again.
        let a3 = CscMatrix {
            pattern: Arc::new((*a.pattern).clone()),
            values: a.values.clone(),
        };
        s.factor(&a3).unwrap();
        assert!(s.timings().symbolic_s > 0.0);
    }

    #[test]
    fn singular_matrices_return_err() {
        let n = 6;
        // (1) Full pattern, rank-deficient values: column 3 = column 1 + column 2 of a
        // well-conditioned matrix, so the last pivot is zero only up to rounding.
        let cols: Vec<Vec<usize>> = (0..n).map(|_| (0..n).collect()).collect();
        let pat = Arc::new(SparsityPattern::from_columns(n, cols));
        let mut a = CscMatrix::zeros(pat.clone());
        let w = |i: usize, j: usize| {
            if i == j {
                3.0
            } else {
                0.1 * (1 + (i * 5 + j * 3) % 7) as f64
            }
        };
        for j in 0..n {
            for i in 0..n {
                let v = if j == 3 { w(i, 1) + w(i, 2) } else { w(i, j) };
                a.values[pat.position(i, j).unwrap()] = v;
            }
        }
        // (2) All values zero.
        let z = CscMatrix::zeros(pat.clone());
        // (3) Structurally singular: an empty column and an empty row.
        let mut cols: Vec<Vec<usize>> = (0..n).map(|j| vec![j]).collect();
        cols[2].clear();
        cols[4] = vec![1, 4];
        let pat3 = Arc::new(SparsityPattern::from_columns(n, cols));
        let mut e = CscMatrix::zeros(pat3);
        e.values.iter_mut().for_each(|v| *v = 1.0);
        // (4) Saddle point whose pressure is not fixed: every velocity row Dirichlet except
        // none -> constant pressure in the kernel? Use a zero B instead: zero pressure rows.
        let mut s4 = q2p1_saddle_point(3, SaddleOptions::stokes());
        let nq2 = 49;
        let (cp, ri) = (s4.pattern.col_ptr().to_vec(), s4.pattern.row_idx().to_vec());
        for j in 0..s4.n() {
            for k in cp[j]..cp[j + 1] {
                if ri[k] >= 2 * nq2 {
                    s4.values[k] = 0.0;
                }
            }
        }
        for (name, m) in [
            ("rank-deficient", &a),
            ("zero", &z),
            ("structural", &e),
            ("saddle", &s4),
        ] {
            for o in all_orderings(m.n()) {
                for sn in [false, true] {
                    let mut s = FaerLu::with_ordering(o.clone());
                    s.force_supernodal = Some(sn);
                    match s.factor(m) {
                        Err(LinearSolverError::Singular { .. }) => {}
                        other => panic!("{name} {o:?} supernodal={sn}: expected Singular, got {other:?} (cond est {:e})", s.condition_estimate()),
                    }
                    let mut x = vec![1.0; m.n()];
                    assert!(
                        s.solve_in_place(&mut x).is_err(),
                        "{name}: solve after failed factor"
                    );
                }
            }
        }
    }

    #[test]
    fn errors_instead_of_panics_on_bad_input() {
        let a = small_unsymmetric();
        let mut s = FaerLu::new();
        let mut x = vec![0.0; a.n()];
        assert!(matches!(
            s.solve_in_place(&mut x),
            Err(LinearSolverError::NotFactored { .. })
        ));
        s.factor(&a).unwrap();
        let mut short = vec![0.0; a.n() - 1];
        assert!(s.solve_in_place(&mut short).is_err());
        let mut g = FaerLu::with_ordering(Ordering::Given(vec![0; a.n()]));
        assert!(g.factor(&a).is_err());
        let mut g = FaerLu::with_ordering(Ordering::Given(vec![0, 1]));
        assert!(g.factor(&a).is_err());
    }

    #[test]
    fn factor_entries_counts_the_simplicial_factors() {
        // Diagonal matrix: L = I, U = D, so exactly n stored entries, n nonzero ones.
        let n = 5;
        let pat = Arc::new(SparsityPattern::from_columns(
            n,
            (0..n).map(|j| vec![j]).collect(),
        ));
        let mut a = CscMatrix::zeros(pat);
        a.values
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v = 1.0 + k as f64);
        let mut s = FaerLu::with_ordering(Ordering::Colamd);
        s.force_supernodal = Some(false);
        assert_eq!(s.factor_entries(), None, "nothing factored yet");
        s.factor(&a).unwrap();
        assert_eq!(s.factor_entries(), Some((n, n)));
        // A dense 4×4: L+U holds all 16 entries.
        let n = 4;
        let pat = Arc::new(SparsityPattern::from_columns(
            n,
            (0..n).map(|_| (0..n).collect()).collect(),
        ));
        let mut a = CscMatrix::zeros(pat);
        a.values
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v = 1.0 + (k * k % 7) as f64);
        let mut s = FaerLu::with_ordering(Ordering::Colamd);
        s.force_supernodal = Some(false);
        s.factor(&a).unwrap();
        assert_eq!(s.factor_entries().unwrap().0, 16);
        // the supernodal storage is not public in faer 0.24
        let mut s = FaerLu::with_ordering(Ordering::Colamd);
        s.force_supernodal = Some(true);
        s.factor(&a).unwrap();
        assert!(s.stats().unwrap().supernodal);
        assert_eq!(s.factor_entries(), None);
    }
}
