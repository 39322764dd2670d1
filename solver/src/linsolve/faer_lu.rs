//! faer's sparse LU (supernodal, partial pivoting) with a choice of fill-reducing ordering.
//!
//! faer's high-level `SymbolicLu` always orders the columns with COLAMD (Davis, Gilbert,
//! Larimore, Ng 2004). This module drives faer 0.24's lower-level building blocks instead
//! (`sparse::linalg::lu::{supernodal, simplicial}`, `qr::{col_etree, postorder,
//! column_counts_ata}`), which take an explicit column permutation, so the ordering can be
//! chosen: COLAMD as faer does, AMD on the pattern of A + Aᵀ (Amestoy, Davis, Duff 1996;
//! what UMFPACK's "symmetric strategy" does for matrices with a nearly symmetric pattern,
//! Davis 2004, ACM TOMS 30:196), or a permutation supplied by the caller. The pipeline after
//! the ordering is the one of faer's `factorize_symbolic_lu`: column elimination tree of
//! A·Q, its postorder, column counts of the Cholesky factor of (AQ)ᵀ(AQ) (the George–Ng
//! bound on the LU structure under any row pivoting), then the simplicial/supernodal choice
//! with faer's own flop-per-entry rule.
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
use faer::{Conj, MatMut, Par, Spec};

use super::{LinearSolver, LinearSolverError, SolverTimings};
use crate::sparse::{CscMatrix, SparsityPattern};

const NAME: &str = "faer";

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
    /// A caller-supplied column permutation: `perm[k]` is the original column eliminated
    /// k-th. It is postordered on the column elimination tree (an equivalent reordering of
    /// the same elimination, done so supernodes are contiguous).
    Given(Vec<usize>),
}

impl Ordering {
    /// Short name for tables.
    pub fn label(&self) -> &'static str {
        match self {
            Ordering::Colamd => "colamd",
            Ordering::AmdSym => "amd(A+At)",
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

enum Numeric {
    None,
    Simplicial(simplicial::SimplicialLu<usize, f64>),
    Supernodal(supernodal::SupernodalLu<usize, f64>),
}

/// Sparse LU from faer. Single-threaded unless [`FaerLu::with_threads`] is used (the
/// benchmarks compare one thread against one thread).
pub struct FaerLu {
    ordering: Ordering,
    par: Par,
    probe: bool,
    symbolic: Option<Symbolic>,
    numeric: Numeric,
    factored: bool,
    row_perm: Vec<usize>,
    row_perm_inv: Vec<usize>,
    at_values: Vec<f64>,
    numeric_mem: MemBuffer,
    solve_mem: MemBuffer,
    probe_buf: Vec<f64>,
    timings: SolverTimings,
}

impl FaerLu {
    /// The default ordering ([`FaerLu::DEFAULT_ORDERING`]), one thread.
    pub fn new() -> Self {
        Self::with_ordering(Self::DEFAULT_ORDERING)
    }

    /// The ordering `FaerLu::new` uses. AMD on A + Aᵀ: on the Q2/P1disc saddle-point
    /// matrices it gives markedly less fill and a faster factorisation than COLAMD
    /// (measurements in the module's benchmark `benches/lu.rs` and the `lu_orderings`
    /// example).
    pub const DEFAULT_ORDERING: Ordering = Ordering::AmdSym;

    pub fn with_ordering(ordering: Ordering) -> Self {
        Self {
            ordering,
            par: Par::Seq,
            probe: true,
            symbolic: None,
            numeric: Numeric::None,
            factored: false,
            row_perm: Vec::new(),
            row_perm_inv: Vec::new(),
            at_values: Vec::new(),
            numeric_mem: MemBuffer::new(StackReq::EMPTY),
            solve_mem: MemBuffer::new(StackReq::EMPTY),
            probe_buf: Vec::new(),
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

    /// Disables the probe solve after each factorisation (see the module docs). Singular
    /// matrices are then only detected by `solve_in_place`.
    pub fn without_singularity_probe(mut self) -> Self {
        self.probe = false;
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
            n_supernodes: match &self.numeric {
                Numeric::Supernodal(lu) if self.factored => lu.n_supernodes(),
                _ => 0,
            },
            nnz_lu_bound: s.nnz_lu_bound,
        })
    }

    /// The column permutation in use (`perm[k]` = original column eliminated k-th).
    pub fn col_perm(&self) -> Option<&[usize]> {
        self.symbolic.as_ref().map(|s| s.col_perm.as_slice())
    }

    /// Entries of the current factors: `(stored, nonzero)`, where `stored` counts every
    /// value faer keeps for L and U (supernodal blocks include the explicit zeros of
    /// relaxed amalgamation) and `nonzero` those that are not exactly zero, comparable to
    /// UMFPACK's `lnz + unz − n`. The unit diagonal of L is not counted.
    ///
    /// faer 0.24 exposes no accessor for the supernodal factor storage, so this walks the
    /// factor's `Debug` output (the only public view of it): a diagnostic costing about as
    /// much as formatting every factor entry, meant for fill reports, not for solver loops.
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
            Numeric::Supernodal(lu) => {
                let mut w = DebugCounter::default();
                use std::fmt::Write;
                write!(w, "{lu:?}").ok()?;
                Some((w.stored, w.stored - w.zeros))
            }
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
        let kind = if n > 0 && flops / entries > SUPERNODAL_FLOPS_PER_ENTRY {
            let et = unsafe_free_etree(parent);
            let sym = supernodal::factorize_supernodal_symbolic_lu::<usize>(
                a_sym,
                Some(perm),
                &min_col,
                et,
                &col_counts,
                stack,
                SymbolicSupernodalParams::default(),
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
        let n = sym.pattern.n();
        let pat = &sym.pattern;
        let a_ref = SparseColMatRef::new(
            SymbolicSparseColMatRef::new_checked(n, n, pat.col_ptr(), None, pat.row_idx()),
            &a.values,
        );
        let col_perm = PermRef::new_checked(&sym.col_perm, &sym.col_perm_inv, n);
        self.row_perm.resize(n, 0);
        self.row_perm_inv.resize(n, 0);
        let params: Spec<PartialPivLuParams, f64> = Default::default();
        let (need, solve_need) = match &sym.kind {
            SymbolicKind::Simplicial => (
                simplicial::factorize_simplicial_numeric_lu_scratch::<usize, f64>(n, n),
                simplicial::solve_in_place_scratch::<usize, f64>(n, 1, self.par),
            ),
            SymbolicKind::Supernodal(s) => (
                supernodal::factorize_supernodal_numeric_lu_scratch::<usize, f64>(s, params),
                supernodal::solve_in_place_scratch::<usize, f64>(n, 1, self.par),
            ),
        };
        ensure_mem(&mut self.numeric_mem, need, n)?;
        ensure_mem(&mut self.solve_mem, solve_need, n)?;
        let stack = MemStack::new(&mut self.numeric_mem);
        let par = self.par;
        let result = match &sym.kind {
            SymbolicKind::Simplicial => {
                if !matches!(self.numeric, Numeric::Simplicial(_)) {
                    self.numeric = Numeric::Simplicial(simplicial::SimplicialLu::new());
                }
                let Numeric::Simplicial(lu) = &mut self.numeric else {
                    unreachable!()
                };
                let (rp, rpi) = (&mut self.row_perm, &mut self.row_perm_inv);
                catch_unwind(AssertUnwindSafe(|| {
                    simplicial::factorize_simplicial_numeric_lu(rp, rpi, lu, a_ref, col_perm, stack)
                }))
            }
            SymbolicKind::Supernodal(s) => {
                if !matches!(self.numeric, Numeric::Supernodal(_)) {
                    self.numeric = Numeric::Supernodal(supernodal::SupernodalLu::new());
                }
                let Numeric::Supernodal(lu) = &mut self.numeric else {
                    unreachable!()
                };
                self.at_values.resize(sym.at_src.len(), 0.0);
                for (v, &k) in self.at_values.iter_mut().zip(&sym.at_src) {
                    *v = a.values[k];
                }
                let at_ref = SparseColMatRef::new(
                    SymbolicSparseColMatRef::new_checked(
                        n,
                        n,
                        &sym.at_col_ptr,
                        None,
                        &sym.at_row_idx,
                    ),
                    &self.at_values,
                );
                let (rp, rpi) = (&mut self.row_perm, &mut self.row_perm_inv);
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

    /// Triangular solves with the current factors, no timing or checks.
    fn raw_solve(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        let sym = self.symbolic.as_ref().expect("factored");
        let n = sym.pattern.n();
        let col_perm = PermRef::new_checked(&sym.col_perm, &sym.col_perm_inv, n);
        let row_perm = PermRef::new_checked(&self.row_perm, &self.row_perm_inv, n);
        let x = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let stack = MemStack::new(&mut self.solve_mem);
        let par = self.par;
        let r = match &self.numeric {
            Numeric::None => return Err(LinearSolverError::NotFactored { solver: NAME }),
            Numeric::Simplicial(lu) => catch_unwind(AssertUnwindSafe(|| {
                lu.solve_in_place_with_conj(row_perm, col_perm, Conj::No, x, par, stack)
            })),
            Numeric::Supernodal(lu) => catch_unwind(AssertUnwindSafe(|| {
                lu.solve_in_place_with_conj(row_perm, col_perm, Conj::No, x, par, stack)
            })),
        };
        r.map_err(|_| backend("faer panicked during the triangular solves".into()))
    }
}

impl Default for FaerLu {
    fn default() -> Self {
        Self::new()
    }
}

impl LinearSolver for FaerLu {
    fn name(&self) -> &'static str {
        NAME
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
            let finite = probe.iter().all(|v| v.is_finite());
            self.probe_buf = probe;
            r?;
            if !finite {
                self.factored = false;
                return Err(LinearSolverError::Singular {
                    solver: NAME,
                    detail: "zero pivot (non-finite probe solve)".into(),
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
fn unsafe_free_etree(parent: &[isize]) -> EliminationTreeRef<'_, usize> {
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

/// Pattern of Aᵀ in CSC (sorted rows) with the source position of every entry.
fn transpose_pattern(p: &SparsityPattern) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
    let (n, cp, ri) = (p.n(), p.col_ptr(), p.row_idx());
    let mut count = vec![0usize; n + 1];
    for &i in ri {
        count[i + 1] += 1;
    }
    for i in 0..n {
        count[i + 1] += count[i];
    }
    let col_ptr = count.clone();
    let mut next = count;
    let mut row_idx = vec![0usize; ri.len()];
    let mut src = vec![0usize; ri.len()];
    // Visiting A column by column keeps each column of Aᵀ sorted.
    for j in 0..n {
        for (k, &i) in ri.iter().enumerate().take(cp[j + 1]).skip(cp[j]) {
            let dst = next[i];
            row_idx[dst] = j;
            src[dst] = k;
            next[i] += 1;
        }
    }
    (col_ptr, row_idx, src)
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

/// Counts the entries of the `l_val` and `ut_val` arrays in the `Debug` output of
/// `SupernodalLu` (fields are `name: [v, v, ...]`, see `derive(Debug)` on the struct in
/// faer 0.24 `sparse/linalg/lu.rs`).
#[derive(Default)]
struct DebugCounter {
    field: String,
    depth: usize,
    counting: bool,
    token: String,
    stored: usize,
    zeros: usize,
}

impl DebugCounter {
    fn end_token(&mut self) {
        if self.counting && !self.token.is_empty() {
            self.stored += 1;
            if self.token.parse::<f64>().is_ok_and(|v| v == 0.0) {
                self.zeros += 1;
            }
        }
        self.token.clear();
    }
}

impl std::fmt::Write for DebugCounter {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        for c in s.chars() {
            match (c, self.depth) {
                ('[', 0) => {
                    let name = self.field.trim().trim_end_matches(':').trim();
                    self.counting = name == "l_val" || name == "ut_val";
                    self.depth = 1;
                    self.token.clear();
                }
                ('[', _) => self.depth += 1,
                (']', 1) => {
                    self.end_token();
                    self.depth = 0;
                    self.counting = false;
                    self.field.clear();
                }
                (']', _) if self.depth > 1 => self.depth -= 1,
                (',', 0) | ('{', 0) | ('}', 0) => self.field.clear(),
                (_, 0) => self.field.push(c),
                (',', 1) => self.end_token(),
                (' ', _) => {}
                (_, 1) if self.counting => self.token.push(c),
                _ => {}
            }
        }
        Ok(())
    }
}
