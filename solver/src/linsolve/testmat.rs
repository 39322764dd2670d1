//! Stand-in test matrices for the direct solvers, and a small MatrixMarket reader.
//!
//! Until the assembly produces real Jacobians, the solvers are exercised and benchmarked
//! on a Q2/P1disc saddle-point matrix assembled here on a structured n×n grid of the unit
//! square (SPEC §2: biquadratic Q2 velocity, discontinuous P1 pressure with the
//! non-parametric basis 1, x−x_c, y−y_c). The dof count is the one of the unit-square
//! Stokes matrices in the issue, `2·(2n+1)² + 3n²` (n = 64 → 45,570; n = 128 → 181,250),
//! and so is the block structure:
//!
//! ```text
//!   [ A + N11   N12      B1 ]
//!   [ N21       A + N22  B2 ]
//!   [ B1ᵀ       B2ᵀ      0  ]
//! ```
//!
//! with a zero pressure–pressure block. `A = ν K + σ M + C(w)` (viscous, reactive and
//! convective parts for a fixed wind `w`), and `Nkl = ∫ (∂_l w_k) φ_j φ_i` the Newton
//! linearisation of the convection, so the values (not the pattern) are nonsymmetric, like
//! the Jacobians of thesis §2.8. Dirichlet rows (x = 0, y = 0, y = 1) are replaced by unit
//! rows *keeping the pattern* (values zeroed), as the assembly does; x = 1 is a do-nothing
//! outflow, which fixes the pressure constant so the matrix is regular.
//!
//! This is test/benchmark infrastructure, not the production assembly.

use std::io::BufRead;
use std::sync::Arc;

use crate::sparse::{CscMatrix, SparsityPattern};

/// Options of [`q2p1_saddle_point`].
#[derive(Debug, Clone, Copy)]
pub struct SaddleOptions {
    /// Viscosity ν.
    pub nu: f64,
    /// Mass coefficient σ (1/Δt of a time step; 0 for steady Stokes).
    pub sigma: f64,
    /// Scale of the convecting wind w (0 → Stokes, symmetric values).
    pub wind: f64,
    /// Include the Newton blocks N (couples the two velocity components).
    pub newton: bool,
    /// Dirichlet rows keep the full pattern with zero values (`true`, what an assembly
    /// that imposes boundary values after assembling does) or hold the diagonal only.
    pub dirichlet_keeps_pattern: bool,
}

impl SaddleOptions {
    /// Steady Stokes, ν = 1 (symmetric values apart from the Dirichlet rows).
    pub fn stokes() -> Self {
        Self {
            nu: 1.0,
            sigma: 0.0,
            wind: 0.0,
            newton: false,
            dirichlet_keeps_pattern: true,
        }
    }
    /// A Newton Jacobian of Navier–Stokes-like flow: ν = 10⁻², σ = 10, |w| ~ 1.
    pub fn navier_stokes_jacobian() -> Self {
        Self {
            nu: 1e-2,
            sigma: 10.0,
            wind: 1.0,
            newton: true,
            dirichlet_keeps_pattern: true,
        }
    }
}

/// Number of unknowns of [`q2p1_saddle_point`] on an `n×n` grid.
pub fn q2p1_ndof(n: usize) -> usize {
    2 * (2 * n + 1) * (2 * n + 1) + 3 * n * n
}

/// 1D quadratic Lagrange basis on [0, 1] with nodes 0, ½, 1, and its derivative.
fn lagrange2(t: f64) -> ([f64; 3], [f64; 3]) {
    (
        [
            2.0 * (t - 0.5) * (t - 1.0),
            -4.0 * t * (t - 1.0),
            2.0 * t * (t - 0.5),
        ],
        [4.0 * t - 3.0, -8.0 * t + 4.0, 4.0 * t - 1.0],
    )
}

/// The wind w(x, y) (a divergence-free cellular flow) and its gradient ∂_l w_k.
fn wind(x: f64, y: f64, s: f64) -> ([f64; 2], [[f64; 2]; 2]) {
    use std::f64::consts::PI;
    let (sx, cx) = (PI * x).sin_cos();
    let (sy, cy) = (PI * y).sin_cos();
    let w = [s * sx * cy, -s * cx * sy];
    let g = [
        [s * PI * cx * cy, -s * PI * sx * sy],
        [s * PI * sx * sy, -s * PI * cx * cy],
    ];
    (w, g)
}

/// Assembles the Q2/P1disc saddle-point matrix described in the module docs on an `n×n`
/// grid of the unit square. Dof order: u₁ nodes, u₂ nodes (lexicographic on the
/// (2n+1)² Q2 node grid), then 3 pressure dofs per cell (cells lexicographic).
#[allow(clippy::needless_range_loop)] // element loops read like the formulas
pub fn q2p1_saddle_point(n: usize, opt: SaddleOptions) -> CscMatrix {
    assert!(n >= 1);
    let nn = 2 * n + 1; // Q2 nodes per direction
    let nq2 = nn * nn;
    let ndof = q2p1_ndof(n);
    let h = 1.0 / n as f64;
    let udof = |c: usize, node: usize| c * nq2 + node;
    let pdof = |cell: usize, k: usize| 2 * nq2 + 3 * cell + k;
    let cell_nodes = |ci: usize, cj: usize| -> [usize; 9] {
        let mut v = [0; 9];
        for b in 0..3 {
            for a in 0..3 {
                v[3 * b + a] = (2 * cj + b) * nn + 2 * ci + a;
            }
        }
        v
    };

    // Dirichlet dofs: velocity on x = 0, y = 0, y = 1.
    let is_dirichlet = |node: usize| {
        let (ix, iy) = (node % nn, node / nn);
        ix == 0 || iy == 0 || iy == nn - 1
    };
    let mut dir = vec![false; ndof];
    for c in 0..2 {
        for node in 0..nq2 {
            dir[udof(c, node)] = is_dirichlet(node);
        }
    }

    // Pattern: per column, the rows coupled to it through a shared cell.
    let mut cols: Vec<Vec<usize>> = vec![Vec::new(); ndof];
    for cj in 0..n {
        for ci in 0..n {
            let cell = cj * n + ci;
            let nodes = cell_nodes(ci, cj);
            let mut vel = Vec::with_capacity(18);
            for c in 0..2 {
                for &nd in &nodes {
                    vel.push(udof(c, nd));
                }
            }
            let pres: Vec<usize> = (0..3).map(|k| pdof(cell, k)).collect();
            for (jc, &j) in vel.iter().enumerate() {
                for (ic, &i) in vel.iter().enumerate() {
                    // Without Newton blocks the two components do not couple.
                    if opt.newton || (ic / 9 == jc / 9) {
                        cols[j].push(i);
                    }
                }
                cols[j].extend_from_slice(&pres);
            }
            for &j in &pres {
                cols[j].extend_from_slice(&vel);
            }
        }
    }
    if !opt.dirichlet_keeps_pattern {
        for (j, col) in cols.iter_mut().enumerate() {
            col.retain(|&i| !dir[i] || i == j);
            if dir[j] {
                col.push(j);
            }
        }
    }
    let pattern = Arc::new(SparsityPattern::from_columns(ndof, cols));
    let mut a = CscMatrix::zeros(pattern.clone());

    // 3×3 Gauss–Legendre on [0,1] per direction: exact for the Q2 stiffness and mass.
    let g = 0.5 * (3.0f64 / 5.0).sqrt();
    let gp = [0.5 - g, 0.5, 0.5 + g];
    let gw = [5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0];
    let mut add = |i: usize, j: usize, v: f64| {
        if let Some(k) = pattern.position(i, j) {
            a.values[k] += v;
        } else {
            debug_assert!(dir[i], "({i}, {j}) missing from the pattern");
        }
    };
    for cj in 0..n {
        for ci in 0..n {
            let cell = cj * n + ci;
            let nodes = cell_nodes(ci, cj);
            let (x0, y0) = (ci as f64 * h, cj as f64 * h);
            let (xc, yc) = (x0 + 0.5 * h, y0 + 0.5 * h);
            // Element matrices: velocity block per component pair, and B_l (9×3).
            let mut kuu = [[[[0.0; 9]; 9]; 2]; 2];
            let mut b = [[[0.0; 3]; 9]; 2];
            for (qy, &ty) in gp.iter().enumerate() {
                let (ly, dly) = lagrange2(ty);
                for (qx, &tx) in gp.iter().enumerate() {
                    let (lx, dlx) = lagrange2(tx);
                    let wq = gw[qx] * gw[qy] * h * h;
                    let (x, y) = (x0 + tx * h, y0 + ty * h);
                    let mut phi = [0.0; 9];
                    let mut dphi = [[0.0; 2]; 9];
                    for bb in 0..3 {
                        for aa in 0..3 {
                            let l = 3 * bb + aa;
                            phi[l] = lx[aa] * ly[bb];
                            dphi[l] = [dlx[aa] * ly[bb] / h, lx[aa] * dly[bb] / h];
                        }
                    }
                    let q = [1.0, x - xc, y - yc];
                    let (w, gw_) = wind(x, y, opt.wind);
                    for i in 0..9 {
                        for j in 0..9 {
                            let lap = dphi[i][0] * dphi[j][0] + dphi[i][1] * dphi[j][1];
                            let conv = (w[0] * dphi[j][0] + w[1] * dphi[j][1]) * phi[i];
                            let diag = opt.nu * lap + opt.sigma * phi[i] * phi[j] + conv;
                            for k in 0..2 {
                                kuu[k][k][i][j] += wq * diag;
                                if opt.newton {
                                    for l in 0..2 {
                                        kuu[k][l][i][j] += wq * gw_[k][l] * phi[j] * phi[i];
                                    }
                                }
                            }
                        }
                        for (kq, &qk) in q.iter().enumerate() {
                            for l in 0..2 {
                                b[l][i][kq] -= wq * qk * dphi[i][l];
                            }
                        }
                    }
                }
            }
            for k in 0..2 {
                for l in 0..2 {
                    if !opt.newton && k != l {
                        continue;
                    }
                    for i in 0..9 {
                        for j in 0..9 {
                            add(udof(k, nodes[i]), udof(l, nodes[j]), kuu[k][l][i][j]);
                        }
                    }
                }
                for i in 0..9 {
                    for kq in 0..3 {
                        // (−p, div v) in the velocity rows and (−q, div u) in the
                        // pressure rows: B and Bᵀ.
                        add(udof(k, nodes[i]), pdof(cell, kq), b[k][i][kq]);
                        add(pdof(cell, kq), udof(k, nodes[i]), b[k][i][kq]);
                    }
                }
            }
        }
    }

    // Dirichlet rows: unit rows.
    let (cp, ri) = (pattern.col_ptr(), pattern.row_idx());
    for j in 0..ndof {
        for k in cp[j]..cp[j + 1] {
            if dir[ri[k]] {
                a.values[k] = if ri[k] == j { 1.0 } else { 0.0 };
            }
        }
    }
    a
}

/// Reads a square `coordinate real general` MatrixMarket file (1-based); duplicate
/// entries are summed, as the format prescribes.
pub fn read_matrix_market(path: &std::path::Path) -> std::io::Result<CscMatrix> {
    use std::io::{Error, ErrorKind};
    let bad = |m: &str| Error::new(ErrorKind::InvalidData, format!("{}: {m}", path.display()));
    let f = std::io::BufReader::new(std::fs::File::open(path)?);
    let mut lines = f.lines();
    let header = lines.next().ok_or_else(|| bad("empty file"))??;
    let hl = header.to_ascii_lowercase();
    if !(hl.starts_with("%%matrixmarket matrix coordinate") && hl.contains("real")) {
        return Err(bad("expected `%%MatrixMarket matrix coordinate real ...`"));
    }
    let symmetric = hl.contains("symmetric");
    let mut size: Option<(usize, usize)> = None;
    let mut trip: Vec<(usize, usize, f64)> = Vec::new();
    for line in lines {
        let line = line?;
        let t = line.trim();
        if t.is_empty() || t.starts_with('%') {
            continue;
        }
        let mut it = t.split_whitespace();
        let mut num = || -> std::io::Result<&str> { it.next().ok_or_else(|| bad("short line")) };
        match size {
            None => {
                let r: usize = num()?.parse().map_err(|_| bad("size line"))?;
                let c: usize = num()?.parse().map_err(|_| bad("size line"))?;
                let nz: usize = num()?.parse().map_err(|_| bad("size line"))?;
                if r != c {
                    return Err(bad("matrix is not square"));
                }
                size = Some((r, nz));
                trip.reserve(nz);
            }
            Some((n, _)) => {
                let i: usize = num()?.parse().map_err(|_| bad("row index"))?;
                let j: usize = num()?.parse().map_err(|_| bad("column index"))?;
                let v: f64 = num()?.parse().map_err(|_| bad("value"))?;
                if i == 0 || j == 0 || i > n || j > n {
                    return Err(bad("index out of range"));
                }
                trip.push((i - 1, j - 1, v));
                if symmetric && i != j {
                    trip.push((j - 1, i - 1, v));
                }
            }
        }
    }
    let (n, _) = size.ok_or_else(|| bad("no size line"))?;
    trip.sort_unstable_by_key(|&(i, j, _)| (j, i));
    let mut col_ptr = vec![0usize; n + 1];
    let mut row_idx = Vec::with_capacity(trip.len());
    let mut values: Vec<f64> = Vec::with_capacity(trip.len());
    let mut last: Option<(usize, usize)> = None;
    for &(i, j, v) in &trip {
        if last == Some((i, j)) {
            *values.last_mut().unwrap() += v;
        } else {
            row_idx.push(i);
            values.push(v);
            col_ptr[j + 1] += 1;
            last = Some((i, j));
        }
    }
    for j in 0..n {
        col_ptr[j + 1] += col_ptr[j];
    }
    let pattern = Arc::new(SparsityPattern::from_raw(n, col_ptr, row_idx));
    Ok(CscMatrix { pattern, values })
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;

    #[test]
    fn dof_count_matches_issue_sizes() {
        assert_eq!(q2p1_ndof(64), 45_570);
        assert_eq!(q2p1_ndof(128), 181_250);
        let a = q2p1_saddle_point(2, SaddleOptions::stokes());
        assert_eq!(a.n(), q2p1_ndof(2));
    }

    #[test]
    fn divergence_of_constant_velocity_vanishes_and_pp_block_is_empty() {
        // Bᵀ applied to u = (1, 0) is −∫ q ∂x 1 = 0 per cell: checks the B assembly.
        let n = 3;
        let a = q2p1_saddle_point(n, SaddleOptions::stokes());
        let nq2 = (2 * n + 1) * (2 * n + 1);
        let mut u = vec![0.0; a.n()];
        u[..nq2].iter_mut().for_each(|v| *v = 1.0);
        let mut y = vec![0.0; a.n()];
        a.mul_vec(&u, &mut y);
        for &v in &y[2 * nq2..] {
            assert!(v.abs() < 1e-13, "{v}");
        }
        let (cp, ri) = (a.pattern.col_ptr(), a.pattern.row_idx());
        for j in 2 * nq2..a.n() {
            assert!(ri[cp[j]..cp[j + 1]].iter().all(|&i| i < 2 * nq2));
        }
    }

    #[test]
    fn matrix_market_round_trip() {
        let a = q2p1_saddle_point(1, SaddleOptions::navier_stokes_jacobian());
        let dir = std::env::temp_dir().join(format!("eulerfsi_mm_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.mtx");
        let mut s = String::from("%%MatrixMarket matrix coordinate real general\n");
        s += &format!("{} {} {}\n", a.n(), a.n(), a.nnz());
        let (cp, ri) = (a.pattern.col_ptr(), a.pattern.row_idx());
        for j in 0..a.n() {
            for k in cp[j]..cp[j + 1] {
                s += &format!("{} {} {:e}\n", ri[k] + 1, j + 1, a.values[k]);
            }
        }
        std::fs::write(&p, s).unwrap();
        let b = read_matrix_market(&p).unwrap();
        std::fs::remove_dir_all(&dir).ok();
        assert_eq!(*a.pattern, *b.pattern);
        assert_eq!(a.values, b.values);
    }
}
