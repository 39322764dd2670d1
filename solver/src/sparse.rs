//! Compressed sparse column (CSC) storage for the global finite-element matrices.
//!
//! The pattern is built once per mesh and dof map (see `assembly`) and shared through an
//! `Arc`, so a linear solver can tell by pointer identity that the sparsity has not changed
//! and reuse its symbolic analysis ("reuse the symbolic analysis when the sparsity
//! pattern does not change").

use std::sync::Arc;

/// The structure of a square sparse matrix in CSC form. Row indices are sorted and unique
/// within each column. Column `j` holds the trial function `j`, row `i` the test function `i`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SparsityPattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl SparsityPattern {
    /// Builds a pattern from per-column row lists (each is sorted and deduplicated here).
    pub fn from_columns(n: usize, mut columns: Vec<Vec<usize>>) -> Self {
        assert_eq!(columns.len(), n, "one row list per column");
        let mut col_ptr = Vec::with_capacity(n + 1);
        col_ptr.push(0);
        let mut row_idx = Vec::new();
        for col in columns.iter_mut() {
            col.sort_unstable();
            col.dedup();
            debug_assert!(col.iter().all(|&r| r < n));
            row_idx.extend_from_slice(col);
            col_ptr.push(row_idx.len());
        }
        Self {
            n,
            col_ptr,
            row_idx,
        }
    }

    /// Builds a pattern from raw CSC arrays (must be sorted, unique, in range).
    pub fn from_raw(n: usize, col_ptr: Vec<usize>, row_idx: Vec<usize>) -> Self {
        assert_eq!(col_ptr.len(), n + 1);
        assert_eq!(*col_ptr.last().unwrap(), row_idx.len());
        Self {
            n,
            col_ptr,
            row_idx,
        }
    }

    pub fn n(&self) -> usize {
        self.n
    }
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }
    pub fn col_ptr(&self) -> &[usize] {
        &self.col_ptr
    }
    pub fn row_idx(&self) -> &[usize] {
        &self.row_idx
    }

    /// Position of entry (row, col) in the value array, if it is in the pattern.
    /// Used only while precomputing scatter tables, never inside an assembly loop.
    pub fn position(&self, row: usize, col: usize) -> Option<usize> {
        let start = self.col_ptr[col];
        let rows = &self.row_idx[start..self.col_ptr[col + 1]];
        rows.binary_search(&row).ok().map(|k| start + k)
    }
}

/// A square sparse matrix: a shared pattern and its values.
#[derive(Debug, Clone)]
pub struct CscMatrix {
    pub pattern: Arc<SparsityPattern>,
    pub values: Vec<f64>,
}

impl CscMatrix {
    pub fn zeros(pattern: Arc<SparsityPattern>) -> Self {
        let values = vec![0.0; pattern.nnz()];
        Self { pattern, values }
    }
    pub fn n(&self) -> usize {
        self.pattern.n()
    }
    pub fn nnz(&self) -> usize {
        self.pattern.nnz()
    }

    /// y = A x
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        let (cp, ri) = (self.pattern.col_ptr(), self.pattern.row_idx());
        y.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..self.n() {
            let xj = x[j];
            if xj == 0.0 {
                continue;
            }
            for k in cp[j]..cp[j + 1] {
                y[ri[k]] += self.values[k] * xj;
            }
        }
    }

    /// ‖b − A x‖₂
    pub fn residual_norm(&self, x: &[f64], b: &[f64]) -> f64 {
        let mut ax = vec![0.0; self.n()];
        self.mul_vec(x, &mut ax);
        ax.iter()
            .zip(b)
            .map(|(a, b)| (b - a) * (b - a))
            .sum::<f64>()
            .sqrt()
    }

    /// Dense copy, for tests on small matrices only.
    pub fn to_dense(&self) -> Vec<Vec<f64>> {
        let n = self.n();
        let mut d = vec![vec![0.0; n]; n];
        let (cp, ri) = (self.pattern.col_ptr(), self.pattern.row_idx());
        for j in 0..n {
            for k in cp[j]..cp[j + 1] {
                d[ri[k]][j] = self.values[k];
            }
        }
        d
    }
}

/// Pattern of AᵀA (symmetric, sorted columns, diagonal omitted): columns j and k are
/// adjacent when they share a row of A. The column orderings of the LU back end and of
/// METIS (`linsolve::metis`) both start from it, so it lives with the pattern.
pub(crate) fn ata_pattern(p: &SparsityPattern) -> (Vec<usize>, Vec<usize>) {
    let (n, cp, ri) = (p.n(), p.col_ptr(), p.row_idx());
    let (tcp, tri, _) = transpose_pattern(p);
    let mut mark = vec![usize::MAX; n];
    let mut col_ptr = Vec::with_capacity(n + 1);
    col_ptr.push(0);
    let mut row_idx = Vec::new();
    for j in 0..n {
        let start = row_idx.len();
        mark[j] = j;
        for &i in &ri[cp[j]..cp[j + 1]] {
            for &k in &tri[tcp[i]..tcp[i + 1]] {
                if mark[k] != j {
                    mark[k] = j;
                    row_idx.push(k);
                }
            }
        }
        row_idx[start..].sort_unstable();
        col_ptr.push(row_idx.len());
    }
    (col_ptr, row_idx)
}

/// Pattern of Aᵀ in CSC (sorted rows) with the source position of every entry.
pub(crate) fn transpose_pattern(p: &SparsityPattern) -> (Vec<usize>, Vec<usize>, Vec<usize>) {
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
