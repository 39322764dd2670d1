//! METIS nested-dissection orderings (Karypis & Kumar 1998, `METIS_NodeND`) as column
//! orderings for the sparse LU: of the dof graph of AᵀA ([`metis_column_ordering`]) or of a
//! smaller node graph with vertex weights (`linsolve::node_ordering`).
//!
//! With partial (row) pivoting the LU factors of A·Q fit in the Cholesky factor of
//! (AQ)ᵀ(AQ) (George & Ng 1987), so a good symmetric ordering of AᵀA bounds the fill
//! whatever rows the pivoting picks; this is what UMFPACK's unsymmetric strategy does with
//! METIS. On the Q2/P1disc saddle-point matrices it gives markedly less fill than COLAMD
//! (nnz(L+U) 23.2M against 32.9M at MMS level 6). METIS comes from the vendored C sources
//! of `metis-sys` (no system library, no bindgen), so it is there in every build.

use super::LinearSolverError;
use crate::sparse::SparsityPattern;

/// METIS keeps its random generator in a process-wide static (GKlib's `random.c`), reseeded
/// at the start of every call: two orderings on two threads at once interleave it and may
/// give different (equally good) orderings, i.e. results that differ at round-off from run to
/// run. One METIS call at a time keeps every ordering a function of its graph alone.
static METIS_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// A CSR graph in METIS' index type, shared by the calls below.
struct IdxGraph {
    n: usize,
    nvtxs: metis_sys::idx_t,
    xadj: Vec<metis_sys::idx_t>,
    adjncy: Vec<metis_sys::idx_t>,
    vwgt: Option<Vec<metis_sys::idx_t>>,
}

impl IdxGraph {
    /// The graph converted (None for no vertices); an index beyond METIS' 32 bits or a
    /// weight list of the wrong length is an error.
    fn new(
        xadj: &[usize],
        adjncy: &[usize],
        vwgt: Option<&[usize]>,
    ) -> Result<Option<Self>, LinearSolverError> {
        let n = xadj.len().saturating_sub(1);
        if n == 0 {
            return Ok(None);
        }
        let too_big = || LinearSolverError::Backend {
            solver: "metis",
            detail: format!(
                "a graph of {n} vertices and {} edges exceeds METIS' 32-bit indices",
                adjncy.len()
            ),
        };
        let idx = |v: usize| metis_sys::idx_t::try_from(v).map_err(|_| too_big());
        let convert = |s: &[usize]| s.iter().map(|&v| idx(v)).collect::<Result<Vec<_>, _>>();
        let vwgt = vwgt.map(convert).transpose()?;
        if vwgt.as_ref().is_some_and(|w| w.len() != n) {
            return Err(LinearSolverError::Backend {
                solver: "metis",
                detail: format!("{n} vertices but a different number of vertex weights"),
            });
        }
        Ok(Some(Self {
            n,
            nvtxs: idx(n)?,
            xadj: convert(xadj)?,
            adjncy: convert(adjncy)?,
            vwgt,
        }))
    }

    /// The weights for METIS, NULL when there are none.
    fn vwgt_ptr(&mut self) -> *mut metis_sys::idx_t {
        self.vwgt
            .as_mut()
            .map_or(std::ptr::null_mut(), |w| w.as_mut_ptr())
    }
}

/// METIS' nested-dissection order of an undirected graph in CSR form (`xadj`: n + 1
/// offsets, `adjncy`: symmetric adjacency without self loops), with optional vertex weights
/// (METIS balances the separated parts by total weight). Returns the elimination order
/// `perm[k]` = the vertex eliminated k-th.
pub fn metis_nested_dissection(
    xadj: &[usize],
    adjncy: &[usize],
    vwgt: Option<&[usize]>,
) -> Result<Vec<usize>, LinearSolverError> {
    let Some(mut g) = IdxGraph::new(xadj, adjncy, vwgt)? else {
        return Ok(Vec::new());
    };
    let (n, mut nvtxs, vwgt_ptr) = (g.n, g.nvtxs, g.vwgt_ptr());
    let (xadj, adjncy) = (&mut g.xadj, &mut g.adjncy);
    let mut options = [0 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
    let mut perm = vec![0 as metis_sys::idx_t; n];
    let mut iperm = vec![0 as metis_sys::idx_t; n];
    // SAFETY: METIS_SetDefaultOptions writes METIS_NOPTIONS entries; METIS_NodeND reads the
    // CSR graph (xadj: n + 1 entries, adjncy: xadj[n] entries, symmetric, no self loops, as
    // the callers build it), vwgt (n entries) if not NULL, and writes n entries to perm and
    // iperm.
    let _one_at_a_time = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let status = unsafe {
        metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
        options[metis_sys::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
        metis_sys::METIS_NodeND(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            vwgt_ptr,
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

/// METIS on the dof graph of AᵀA (formed here, diagonal excluded).
pub fn metis_column_ordering(p: &SparsityPattern) -> Result<Vec<usize>, LinearSolverError> {
    let (cp, ri) = crate::sparse::ata_pattern(p);
    metis_nested_dissection(&cp, &ri, None)
}

/// METIS' vertex separator of a graph (`METIS_ComputeVertexSeparator`, the bisection step of
/// its nested dissection): `part[v]` is 0 or 1 for the two sides, 2 for the separator.
pub fn metis_vertex_separator(
    xadj: &[usize],
    adjncy: &[usize],
    vwgt: Option<&[usize]>,
) -> Result<Vec<usize>, LinearSolverError> {
    let Some(mut g) = IdxGraph::new(xadj, adjncy, vwgt)? else {
        return Ok(Vec::new());
    };
    let (n, mut nvtxs, vwgt_ptr) = (g.n, g.nvtxs, g.vwgt_ptr());
    let (xadj, adjncy) = (&mut g.xadj, &mut g.adjncy);
    let mut options = [0 as metis_sys::idx_t; metis_sys::METIS_NOPTIONS as usize];
    let mut part = vec![0 as metis_sys::idx_t; n];
    let mut sepsize: metis_sys::idx_t = 0;
    // SAFETY: as in `metis_nested_dissection`; METIS_ComputeVertexSeparator writes sepsize
    // and n entries of part.
    let _one_at_a_time = METIS_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let status = unsafe {
        metis_sys::METIS_SetDefaultOptions(options.as_mut_ptr());
        options[metis_sys::moptions_et_METIS_OPTION_NUMBERING as usize] = 0;
        metis_sys::METIS_ComputeVertexSeparator(
            &mut nvtxs,
            xadj.as_mut_ptr(),
            adjncy.as_mut_ptr(),
            vwgt_ptr,
            options.as_mut_ptr(),
            &mut sepsize,
            part.as_mut_ptr(),
        )
    };
    if status != metis_sys::rstatus_et_METIS_OK {
        return Err(LinearSolverError::Backend {
            solver: "metis",
            detail: format!("METIS_ComputeVertexSeparator failed with status {status} (n = {n})"),
        });
    }
    Ok(part.into_iter().map(|v| v as usize).collect())
}
