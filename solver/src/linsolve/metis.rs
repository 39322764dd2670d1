//! METIS nested-dissection ordering (Karypis & Kumar 1998, `METIS_NodeND`) of the pattern of
//! AᵀA, as a column ordering for the sparse LU.
//!
//! With partial (row) pivoting the LU factors of A·Q fit in the Cholesky factor of
//! (AQ)ᵀ(AQ) (George & Ng 1987), so a good symmetric ordering of AᵀA bounds the fill
//! whatever rows the pivoting picks; this is what UMFPACK's unsymmetric strategy does with
//! METIS. On the Q2/P1disc saddle-point matrices it gives markedly less fill than COLAMD
//! (issue #2: nnz(L+U) 23.2M against 32.9M at MMS level 6). METIS comes from the vendored C
//! sources of `metis-sys` (no system library, no bindgen), so it is there in every build.

use super::LinearSolverError;
use crate::sparse::SparsityPattern;

/// The column order `fwd` (`fwd[k]` = the original column eliminated k-th) that METIS'
/// nested dissection gives for the graph of AᵀA (diagonal excluded).
pub fn metis_ata_ordering(
    ata_col_ptr: &[usize],
    ata_row_idx: &[usize],
) -> Result<Vec<usize>, LinearSolverError> {
    let n = ata_col_ptr.len().saturating_sub(1);
    if n == 0 {
        return Ok(Vec::new());
    }
    let too_big = || LinearSolverError::Backend {
        solver: "metis",
        detail: format!(
            "the graph of AᵀA ({n} vertices, {} edges) exceeds METIS' 32-bit indices",
            ata_row_idx.len()
        ),
    };
    let idx = |v: usize| metis_sys::idx_t::try_from(v).map_err(|_| too_big());
    let mut xadj = ata_col_ptr
        .iter()
        .map(|&v| idx(v))
        .collect::<Result<Vec<_>, _>>()?;
    let mut adjncy = ata_row_idx
        .iter()
        .map(|&v| idx(v))
        .collect::<Result<Vec<_>, _>>()?;
    let mut nvtxs = idx(n)?;
    let mut options = [0 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
    let mut perm = vec![0 as metis_sys::idx_t; n];
    let mut iperm = vec![0 as metis_sys::idx_t; n];
    // SAFETY: METIS_SetDefaultOptions writes METIS_NOPTIONS entries; METIS_NodeND reads the
    // CSR graph (xadj: n + 1 entries, adjncy: xadj[n] entries, symmetric, no self loops, as
    // `ata_pattern` builds it) and writes n entries to perm and iperm; vwgt may be NULL.
    let status = unsafe {
        metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
        options[metis_sys::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
        metis_sys::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            std::ptr::null_mut(),
            options.as_mut_ptr(),
            perm.as_mut_ptr(),
            iperm.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return Err(LinearSolverError::Backend {
            solver: "metis",
            detail: format!("METIS_NodeND failed with status {status} (n = {n})"),
        });
    }
    // METIS manual: row i of the permuted matrix is row perm[i] of the original, so
    // `perm` is the elimination order (new → old)
    Ok(perm.into_iter().map(|v| v as usize).collect())
}

/// [`metis_ata_ordering`] for a matrix pattern (AᵀA formed here).
pub fn metis_column_ordering(p: &SparsityPattern) -> Result<Vec<usize>, LinearSolverError> {
    let (cp, ri) = super::faer_lu::ata_pattern(p);
    metis_ata_ordering(&cp, &ri)
}
