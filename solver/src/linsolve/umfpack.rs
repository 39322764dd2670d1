//! UMFPACK (Davis 2004, ACM TOMS 30:196–199), the thesis' solver and the reference the
//! default faer LU is cross-checked against (SPEC §2, §5 "LU cross-check").
//!
//! Linked against the system `libumfpack` (Debian's libsuitesparse-dev) through the
//! `suitesparse_sys` bindings; the crate's `build_vendor` feature is not used. The
//! `umfpack_dl_*` routines take CSC with 0-based `SuiteSparse_long` (i64) indices, so the
//! pattern is copied to i64 once per symbolic analysis. The Symbolic object is reused while
//! the pattern is the same `Arc`; Numeric and Symbolic objects are freed in `Drop`.
//!
//! UMFPACK's dense kernels are whatever BLAS `libblas.so.3` resolves to; [`blas_kernel`]
//! reports it, because Debian's OpenBLAS 0.3.21 falls back to generic kernels on CPUs it
//! does not recognise unless `OPENBLAS_CORETYPE` names one. We report, never change, the
//! environment.

use std::ffi::{c_void, CStr};
use std::sync::Arc;
use std::time::Instant;

use suitesparse_sys as ss;

use super::{LinearSolver, LinearSolverError, SolverTimings};
use crate::sparse::{CscMatrix, SparsityPattern};

const NAME: &str = "umfpack";
const CONTROL: usize = ss::UMFPACK_CONTROL as usize;
const INFO: usize = ss::UMFPACK_INFO as usize;

/// Readable text for an UMFPACK status code (`umfpack.h`).
pub fn status_text(status: i64) -> &'static str {
    match status {
        0 => "ok",
        1 => "matrix is singular",
        2 => "determinant underflow",
        3 => "determinant overflow",
        -1 => "out of memory",
        -3 => "invalid Numeric object",
        -4 => "invalid Symbolic object",
        -5 => "argument missing",
        -6 => "n is not positive",
        -8 => "invalid matrix",
        -11 => "different pattern",
        -13 => "invalid system",
        -15 => "invalid permutation",
        -17 => "file I/O error",
        -18 => "ordering failed",
        -911 => "internal error",
        _ => "unknown status",
    }
}

fn status_err(call: &str, status: i64, n: usize) -> LinearSolverError {
    match status {
        1 => LinearSolverError::Singular {
            solver: NAME,
            detail: format!("{call}: status 1 ({})", status_text(1)),
        },
        -1 => LinearSolverError::OutOfMemory { solver: NAME, n },
        s => LinearSolverError::Backend {
            solver: NAME,
            detail: format!("{call}: status {s} ({})", status_text(s)),
        },
    }
}

/// Symbolic and numeric factorisation by UMFPACK with its default control parameters
/// (automatic strategy, default ordering, row scaling, threshold partial pivoting).
pub struct Umfpack {
    control: [f64; CONTROL],
    info: [f64; INFO],
    pattern: Option<Arc<SparsityPattern>>,
    ap: Vec<i64>,
    ai: Vec<i64>,
    values: Vec<f64>,
    symbolic: *mut c_void,
    numeric: *mut c_void,
    x: Vec<f64>,
    timings: SolverTimings,
}

// SAFETY: the Symbolic/Numeric objects are heap blocks owned exclusively by this value and
// used only through `&mut self`; UMFPACK keeps no thread-local state tied to them.
unsafe impl Send for Umfpack {}

impl Umfpack {
    pub fn new() -> Self {
        let mut control = [0.0; CONTROL];
        // SAFETY: `control` has UMFPACK_CONTROL entries, as umfpack_dl_defaults requires.
        unsafe { ss::umfpack_dl_defaults(control.as_mut_ptr()) };
        Self {
            control,
            info: [0.0; INFO],
            pattern: None,
            ap: Vec::new(),
            ai: Vec::new(),
            values: Vec::new(),
            symbolic: std::ptr::null_mut(),
            numeric: std::ptr::null_mut(),
            x: Vec::new(),
            timings: SolverTimings::default(),
        }
    }

    /// Sets `Control[index]` (see `umfpack.h`, e.g. `UMFPACK_STRATEGY`, `UMFPACK_ORDERING`).
    /// Takes effect at the next symbolic analysis / numeric factorisation.
    pub fn set_control(&mut self, index: usize, value: f64) {
        self.control[index] = value;
        self.free_symbolic();
        self.pattern = None;
    }

    /// The `Info` array of the last call.
    pub fn info(&self) -> &[f64; INFO] {
        &self.info
    }

    /// `(lnz, unz)` of the current factors, each including the diagonal
    /// (`umfpack_dl_get_lunz`).
    pub fn lu_nnz(&self) -> Option<(usize, usize)> {
        if self.numeric.is_null() {
            return None;
        }
        let (mut lnz, mut unz, mut nr, mut nc, mut nzd) = (0i64, 0i64, 0i64, 0i64, 0i64);
        // SAFETY: `numeric` is a live Numeric object; the outputs are valid pointers.
        let s = unsafe {
            ss::umfpack_dl_get_lunz(&mut lnz, &mut unz, &mut nr, &mut nc, &mut nzd, self.numeric)
        };
        (s == 0).then_some((lnz as usize, unz as usize))
    }

    /// Reciprocal condition estimate min|u_ii|/max|u_ii| of the last numeric factorisation
    /// (`Info[UMFPACK_RCOND]`).
    pub fn rcond(&self) -> f64 {
        self.info[ss::UMFPACK_RCOND as usize]
    }

    /// Strategy and ordering UMFPACK used in the last symbolic analysis, as text.
    pub fn strategy_used(&self) -> String {
        let s = match self.info[ss::UMFPACK_STRATEGY_USED as usize] as i64 {
            1 => "unsymmetric",
            3 => "symmetric",
            _ => "?",
        };
        let o = match self.info[ss::UMFPACK_ORDERING_USED as usize] as i64 {
            0 => "cholmod",
            1 => "amd/colamd",
            2 => "given",
            3 => "metis",
            4 => "best",
            5 => "none",
            6 => "user",
            _ => "?",
        };
        format!("strategy {s}, ordering {o}")
    }

    /// The final column permutation of the current symbolic analysis (`Q` of
    /// `umfpack_dl_get_symbolic`: column `q[k]` of A is the k-th pivot column), e.g. to
    /// hand UMFPACK's (METIS or COLAMD) ordering to another solver.
    pub fn column_permutation(&self) -> Option<Vec<usize>> {
        if self.symbolic.is_null() {
            return None;
        }
        let n = self.ap.len() - 1;
        let (mut nr, mut nc, mut n1, mut nz, mut nfr, mut nch) = (0i64, 0, 0, 0, 0, 0);
        // Sizes first (all arrays may be NULL), then the permutation.
        let mut p = vec![0i64; n];
        let mut q = vec![0i64; n];
        let nul = std::ptr::null_mut();
        // SAFETY: live Symbolic; P and Q hold n entries, the other outputs are optional
        // (NULL) per umfpack_get_symbolic.h.
        let s = unsafe {
            ss::umfpack_dl_get_symbolic(
                &mut nr,
                &mut nc,
                &mut n1,
                &mut nz,
                &mut nfr,
                &mut nch,
                p.as_mut_ptr(),
                q.as_mut_ptr(),
                nul,
                nul,
                nul,
                nul,
                nul,
                nul,
                nul,
                self.symbolic,
            )
        };
        (s == 0).then(|| q.into_iter().map(|v| v as usize).collect())
    }

    fn free_numeric(&mut self) {
        if !self.numeric.is_null() {
            // SAFETY: a Numeric object from umfpack_dl_numeric, freed once, pointer nulled.
            unsafe { ss::umfpack_dl_free_numeric(&mut self.numeric) };
            self.numeric = std::ptr::null_mut();
        }
    }

    fn free_symbolic(&mut self) {
        if !self.symbolic.is_null() {
            // SAFETY: as above for the Symbolic object.
            unsafe { ss::umfpack_dl_free_symbolic(&mut self.symbolic) };
            self.symbolic = std::ptr::null_mut();
        }
    }
}

impl Default for Umfpack {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for Umfpack {
    fn drop(&mut self) {
        self.free_numeric();
        self.free_symbolic();
    }
}

impl LinearSolver for Umfpack {
    fn name(&self) -> &'static str {
        NAME
    }

    fn factor(&mut self, a: &CscMatrix) -> Result<(), LinearSolverError> {
        self.timings = SolverTimings::default();
        self.free_numeric();
        let n = a.n();
        if a.values.len() != a.nnz() {
            return Err(LinearSolverError::Backend {
                solver: NAME,
                detail: format!("{} values for {} pattern entries", a.values.len(), a.nnz()),
            });
        }
        let reuse = !self.symbolic.is_null()
            && self
                .pattern
                .as_ref()
                .is_some_and(|p| Arc::ptr_eq(p, &a.pattern));
        // UMFPACK reads the values through its own pointer; keep a copy so that `solve`
        // (which may use A for iterative refinement) sees the factored matrix.
        self.values.clear();
        self.values.extend_from_slice(&a.values);
        if !reuse {
            let t = Instant::now();
            self.free_symbolic();
            self.pattern = None;
            self.ap = a.pattern.col_ptr().iter().map(|&v| v as i64).collect();
            self.ai = a.pattern.row_idx().iter().map(|&v| v as i64).collect();
            // SAFETY: ap (n+1) / ai (nnz) / values (nnz) describe an n×n CSC matrix with
            // sorted, in-range rows (SparsityPattern invariant); control/info are sized as
            // umfpack.h prescribes; symbolic receives a new object.
            let s = unsafe {
                ss::umfpack_dl_symbolic(
                    n as i64,
                    n as i64,
                    self.ap.as_ptr(),
                    self.ai.as_ptr(),
                    self.values.as_ptr(),
                    &mut self.symbolic,
                    self.control.as_ptr(),
                    self.info.as_mut_ptr(),
                )
            };
            if s != 0 {
                self.free_symbolic();
                return Err(status_err("umfpack_dl_symbolic", s, n));
            }
            self.pattern = Some(a.pattern.clone());
            self.timings.symbolic_s = t.elapsed().as_secs_f64();
        }
        let t = Instant::now();
        // SAFETY: same arrays as the symbolic analysis (same pattern Arc), live Symbolic.
        let s = unsafe {
            ss::umfpack_dl_numeric(
                self.ap.as_ptr(),
                self.ai.as_ptr(),
                self.values.as_ptr(),
                self.symbolic,
                &mut self.numeric,
                self.control.as_ptr(),
                self.info.as_mut_ptr(),
            )
        };
        self.timings.numeric_s = t.elapsed().as_secs_f64();
        if s != 0 {
            // Status 1 (singular) still returns a Numeric object; it is not usable here.
            self.free_numeric();
            return Err(status_err("umfpack_dl_numeric", s, n));
        }
        Ok(())
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) -> Result<(), LinearSolverError> {
        if self.numeric.is_null() {
            return Err(LinearSolverError::NotFactored { solver: NAME });
        }
        let n = self.ap.len() - 1;
        if rhs.len() != n {
            return Err(LinearSolverError::Backend {
                solver: NAME,
                detail: format!(
                    "right-hand side has length {}, matrix is {n}×{n}",
                    rhs.len()
                ),
            });
        }
        self.x.resize(n, 0.0);
        let t = Instant::now();
        // SAFETY: live Numeric from the same arrays; x and rhs hold n entries and differ.
        let s = unsafe {
            ss::umfpack_dl_solve(
                ss::UMFPACK_A as i64,
                self.ap.as_ptr(),
                self.ai.as_ptr(),
                self.values.as_ptr(),
                self.x.as_mut_ptr(),
                rhs.as_ptr(),
                self.numeric,
                self.control.as_ptr(),
                self.info.as_mut_ptr(),
            )
        };
        self.timings.solve_s = t.elapsed().as_secs_f64();
        if s != 0 {
            return Err(status_err("umfpack_dl_solve", s, n));
        }
        rhs.copy_from_slice(&self.x);
        Ok(())
    }

    fn timings(&self) -> SolverTimings {
        self.timings
    }
}

/// The column ordering UMFPACK's symbolic analysis computes with METIS on the pattern of
/// AᵀA (unsymmetric strategy, `UMFPACK_ORDERING_METIS`: CHOLMOD's METIS interface, Karypis &
/// Kumar 1998), for use by another LU. Runs `umfpack_dl_symbolic` only.
pub fn metis_column_ordering(a: &CscMatrix) -> Result<Vec<usize>, LinearSolverError> {
    let mut u = Umfpack::new();
    u.control[ss::UMFPACK_STRATEGY as usize] = ss::UMFPACK_STRATEGY_UNSYMMETRIC as f64;
    u.control[ss::UMFPACK_ORDERING as usize] = ss::UMFPACK_ORDERING_METIS as f64;
    let n = a.n();
    u.ap = a.pattern.col_ptr().iter().map(|&v| v as i64).collect();
    u.ai = a.pattern.row_idx().iter().map(|&v| v as i64).collect();
    // SAFETY: as in `factor`; values are not needed for the unsymmetric strategy's
    // ordering, so Ax may be NULL (umfpack_symbolic.h).
    let s = unsafe {
        ss::umfpack_dl_symbolic(
            n as i64,
            n as i64,
            u.ap.as_ptr(),
            u.ai.as_ptr(),
            std::ptr::null(),
            &mut u.symbolic,
            u.control.as_ptr(),
            u.info.as_mut_ptr(),
        )
    };
    if s != 0 {
        return Err(status_err("umfpack_dl_symbolic (METIS ordering)", s, n));
    }
    u.column_permutation()
        .ok_or_else(|| LinearSolverError::Backend {
            solver: NAME,
            detail: "umfpack_dl_get_symbolic failed".into(),
        })
}

/// Which BLAS UMFPACK's kernels run on, for the timing reports: for OpenBLAS its core name
/// and build configuration (`openblas_get_corename`, `openblas_get_config`), otherwise the
/// library `dgemm_` resolves to, and whether `OPENBLAS_CORETYPE` is set.
pub fn blas_kernel() -> String {
    type StrFn = unsafe extern "C" fn() -> *const std::ffi::c_char;
    let lookup = |name: &CStr| -> *mut c_void {
        // SAFETY: dlsym with RTLD_DEFAULT on a NUL-terminated name only reads.
        unsafe { libc::dlsym(libc::RTLD_DEFAULT, name.as_ptr()) }
    };
    let call = |p: *mut c_void| -> Option<String> {
        if p.is_null() {
            return None;
        }
        // SAFETY: both OpenBLAS functions take no arguments and return a static C string.
        let f: StrFn = unsafe { std::mem::transmute::<*mut c_void, StrFn>(p) };
        let s = unsafe { f() };
        (!s.is_null()).then(|| unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned())
    };
    let coretype = match std::env::var("OPENBLAS_CORETYPE") {
        Ok(v) => format!("OPENBLAS_CORETYPE={v}"),
        Err(_) => "OPENBLAS_CORETYPE unset".to_string(),
    };
    let core = call(lookup(c"openblas_get_corename"));
    let config = call(lookup(c"openblas_get_config"));
    let dgemm = lookup(c"dgemm_");
    let lib = if dgemm.is_null() {
        "dgemm_ not found".to_string()
    } else {
        let mut info: libc::Dl_info = unsafe { std::mem::zeroed() };
        // SAFETY: dladdr fills `info` for an address inside a loaded object.
        if unsafe { libc::dladdr(dgemm, &mut info) } != 0 && !info.dli_fname.is_null() {
            let p = unsafe { CStr::from_ptr(info.dli_fname) }
                .to_string_lossy()
                .into_owned();
            std::fs::canonicalize(&p).map_or(p, |c| c.display().to_string())
        } else {
            "unknown library".to_string()
        }
    };
    match (core, config) {
        (Some(core), config) => format!(
            "OpenBLAS core {core} ({}); {lib}; {coretype}",
            config.unwrap_or_else(|| "config unknown".into())
        ),
        (None, _) => format!("unknown BLAS (not OpenBLAS): dgemm_ from {lib}; {coretype}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linsolve::faer_lu::tests::{dense_solve, rel_diff, small_unsymmetric};
    use crate::linsolve::faer_lu::{FaerLu, Ordering};
    use crate::linsolve::testmat::{q2p1_saddle_point, SaddleOptions};

    fn solve(s: &mut dyn LinearSolver, a: &CscMatrix, b: &[f64]) -> Vec<f64> {
        s.factor(a).unwrap();
        let mut x = b.to_vec();
        s.solve_in_place(&mut x).unwrap();
        x
    }

    #[test]
    fn matches_dense_on_unsymmetric_and_saddle_point() {
        let mats = [
            small_unsymmetric(),
            q2p1_saddle_point(6, SaddleOptions::stokes()),
            q2p1_saddle_point(6, SaddleOptions::navier_stokes_jacobian()),
        ];
        for a in &mats {
            let b: Vec<f64> = (0..a.n()).map(|i| (i as f64 * 0.3).cos()).collect();
            let x = solve(&mut Umfpack::new(), a, &b);
            let d = rel_diff(&x, &dense_solve(a, &b));
            assert!(d < 1e-9, "n = {}: {d:e}", a.n());
        }
    }

    #[test]
    fn faer_and_umfpack_agree() {
        // The Navier–Stokes-like Jacobian (σ = 10) is well enough conditioned for a 1e-12
        // comparison at this size; every faer ordering is checked.
        let a = q2p1_saddle_point(8, SaddleOptions::navier_stokes_jacobian());
        let b: Vec<f64> = (0..a.n()).map(|i| 1.0 + (i as f64 * 0.7).sin()).collect();
        let xu = solve(&mut Umfpack::new(), &a, &b);
        for o in [Ordering::Colamd, Ordering::AmdSym, Ordering::AmdAtA] {
            let xf = solve(&mut FaerLu::with_ordering(o.clone()), &a, &b);
            let d = rel_diff(&xf, &xu);
            assert!(d < 1e-12, "{o:?}: faer vs UMFPACK {d:e}");
        }
    }

    #[test]
    fn symbolic_reused_for_same_pattern_arc() {
        let a = q2p1_saddle_point(6, SaddleOptions::navier_stokes_jacobian());
        let mut u = Umfpack::new();
        let b = vec![1.0; a.n()];
        solve(&mut u, &a, &b);
        assert!(u.timings().symbolic_s > 0.0);
        let mut a2 = a.clone();
        a2.values
            .iter_mut()
            .enumerate()
            .for_each(|(k, v)| *v *= 1.0 + (k % 5) as f64 * 0.1);
        let x = solve(&mut u, &a2, &b);
        assert_eq!(u.timings().symbolic_s, 0.0);
        assert!(rel_diff(&x, &dense_solve(&a2, &b)) < 1e-9);
        let (lnz, unz) = u.lu_nnz().unwrap();
        assert!(lnz >= a.n() && unz >= a.n());
        let q = u.column_permutation().unwrap();
        let mut seen = vec![false; a.n()];
        q.iter().for_each(|&j| seen[j] = true);
        assert!(seen.iter().all(|&s| s), "Q is a permutation");
    }

    #[test]
    fn singular_is_an_error() {
        let n = 4;
        let pat = Arc::new(SparsityPattern::from_columns(
            n,
            (0..n).map(|_| (0..n).collect()).collect(),
        ));
        let mut a = CscMatrix::zeros(pat);
        a.values.iter_mut().for_each(|v| *v = 1.0);
        let mut u = Umfpack::new();
        assert!(matches!(
            u.factor(&a),
            Err(LinearSolverError::Singular { .. })
        ));
        let mut x = vec![1.0; n];
        assert!(matches!(
            u.solve_in_place(&mut x),
            Err(LinearSolverError::NotFactored { .. })
        ));
    }

    #[test]
    fn blas_kernel_names_the_library_and_the_coretype_variable() {
        // Link-time resolution of dgemm_ must have happened for UMFPACK to work at all.
        let s = blas_kernel();
        assert!(s.contains("OPENBLAS_CORETYPE"), "{s}");
        assert!(!s.contains("dgemm_ not found"), "{s}");
    }
}
