//! Compares fill-reducing orderings for the sparse LU back ends on Q2/P1disc saddle-point
//! matrices (generated, see `solver/src/linsolve/testmat.rs`, or MatrixMarket files given on the command
//! line / found in /work/matrices). One thread, like the benchmarks.
//!
//! `cargo run --release --example lu_orderings [--features umfpack] -- [--cells 32,64]
//!  [--ns] [--dirichlet-diag] [--fill] [--orderings colamd,amd,amdata,natural,metis,
//!  umfcolamd,umfmetis,umfmetissym] [file.mtx ...]`
//!
//! `--fill` counts the factor entries where faer factored simplicially (faer 0.24 has no
//! accessor for the supernodal storage, see `FaerLu::factor_entries`); `umf*` orderings are UMFPACK's column permutations handed to
//! faer; `RELAX="4,1.0;16,0.8;48,0.1;max,0.05"` sets faer's supernode amalgamation.

use std::time::Instant;

use eulerfsi::linsolve::faer_lu::{FaerLu, Ordering};
use eulerfsi::linsolve::LinearSolver;
use eulerfsi::sparse::CscMatrix;
// The generated test matrices of the solver's unit tests (not part of the library): the
// file names `crate::sparse`, which this `use` provides here.
use eulerfsi::sparse;
#[path = "../src/linsolve/testmat.rs"]
#[allow(dead_code, unused_imports)]
mod testmat;
use testmat::{q2p1_saddle_point, read_matrix_market, SaddleOptions};

fn report(label: &str, a: &CscMatrix, s: &mut dyn LinearSolver, fill: Option<usize>) {
    let n = a.n();
    let x_true: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.37).sin() + 0.5).collect();
    let mut b = vec![0.0; n];
    a.mul_vec(&x_true, &mut b);
    let t = Instant::now();
    if let Err(e) = s.factor(a) {
        println!("{label:>28}: factor failed: {e}");
        return;
    }
    let tf = t.elapsed().as_secs_f64();
    let tm = s.timings();
    let mut x = b.clone();
    if let Err(e) = s.solve_in_place(&mut x) {
        println!("{label:>28}: solve failed: {e}");
        return;
    }
    let ts = s.timings().solve_s;
    let rn = a.residual_norm(&x, &b);
    let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    let err = x
        .iter()
        .zip(&x_true)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    // Second factorisation on the same pattern: numeric only.
    let t2 = Instant::now();
    s.factor(a).unwrap();
    let tf2 = t2.elapsed().as_secs_f64();
    println!(
        "{label:>28}: sym {:7.3}s num {:7.3}s (+probe: {:7.3}s) refactor {:7.3}s solve {:6.3}s  |r|/|b| {:8.1e} max|x-x*| {:8.1e}  nnz(L+U) {}",
        tm.symbolic_s,
        tm.numeric_s,
        tf,
        tf2,
        ts,
        rn / bn,
        err,
        fill.map_or("-".into(), |f| format!("{f}"))
    );
}

fn main() {
    let mut cells = vec![32usize, 64];
    let mut files: Vec<std::path::PathBuf> = Vec::new();
    let mut opts = SaddleOptions::stokes();
    let mut fill = false;
    let mut orderings = vec!["colamd".to_string(), "amd".to_string()];
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--cells" => {
                cells = args
                    .next()
                    .unwrap()
                    .split(',')
                    .filter(|s| !s.is_empty())
                    .map(|s| s.parse().unwrap())
                    .collect()
            }
            "--ns" => opts = SaddleOptions::navier_stokes_jacobian(),
            "--fill" => fill = true,
            "--dirichlet-diag" => opts.dirichlet_keeps_pattern = false,
            "--orderings" => {
                orderings = args
                    .next()
                    .unwrap()
                    .split(',')
                    .filter(|s| !s.is_empty())
                    .map(String::from)
                    .collect()
            }
            f => files.push(f.into()),
        }
    }
    if files.is_empty() {
        for l in 5..=7 {
            let p = std::path::PathBuf::from(format!("/work/matrices/stokes_L{l}.mtx"));
            if p.exists() {
                files.push(p);
            }
        }
    }
    let mut mats: Vec<(String, CscMatrix)> = cells
        .iter()
        .map(|&c| {
            (
                format!(
                    "q2p1 {c}x{c} {}",
                    if opts.newton { "NS-Jacobian" } else { "Stokes" }
                ),
                q2p1_saddle_point(c, opts),
            )
        })
        .collect();
    for f in &files {
        match read_matrix_market(f) {
            Ok(m) => mats.push((f.display().to_string(), m)),
            Err(e) => eprintln!("{e}"),
        }
    }
    for (name, a) in &mats {
        println!("== {name}: n = {}, nnz = {}", a.n(), a.nnz());
        for o in &orderings {
            let ord = match o.as_str() {
                "colamd" => Ordering::Colamd,
                "amd" => Ordering::AmdSym,
                "amdata" => Ordering::AmdAtA,
                #[cfg(feature = "umfpack")]
                "metis" => Ordering::Metis,
                "natural" => Ordering::Given((0..a.n()).collect()),
                #[cfg(feature = "umfpack")]
                "umfmetis" | "umfcolamd" | "umfmetissym" => {
                    let mut u = eulerfsi::linsolve::umfpack::Umfpack::new();
                    if o.starts_with("umfmetis") {
                        u.set_control(10, 3.0); // UMFPACK_ORDERING = METIS
                    }
                    if o == "umfmetissym" {
                        u.set_control(5, 3.0); // UMFPACK_STRATEGY = SYMMETRIC: METIS(A+A')
                    }
                    u.factor(a).unwrap();
                    println!(
                        "    umfpack {o}: num {:.3}s lnz+unz-n {:?} ({})",
                        u.timings().numeric_s,
                        u.lu_nnz().map(|(l, u_)| l + u_ - a.n()),
                        u.strategy_used()
                    );
                    Ordering::Given(u.column_permutation().unwrap())
                }
                _ => panic!("unknown ordering {o}"),
            };
            let relax: Option<Vec<(usize, f64)>> = std::env::var("RELAX").ok().map(|v| {
                v.split(';')
                    .map(|p| {
                        let (a, b) = p.split_once(',').unwrap();
                        (a.parse().unwrap_or(usize::MAX), b.parse().unwrap())
                    })
                    .collect()
            });
            let mut s = FaerLu::with_ordering(ord.clone()).with_supernode_relax(relax.clone());
            s.factor(a).unwrap();
            let st = s.stats().unwrap();
            let f = if fill { s.factor_entries() } else { None };
            if let Some(f) = f {
                println!(
                    "    stored entries {} nonzero {} bound {} supernodes {}",
                    f.0, f.1, st.nnz_lu_bound, st.n_supernodes
                );
            } else {
                println!(
                    "    bound {} supernodes {}",
                    st.nnz_lu_bound, st.n_supernodes
                );
            }
            if let Some(c) = Some(s.condition_estimate()).filter(|c| c.is_finite()) {
                println!("    condition estimate (probe) {c:.2e}");
            }
            let mut s = FaerLu::with_ordering(ord.clone()).with_supernode_relax(relax);
            report(&format!("faer {}", ord.label()), a, &mut s, f.map(|f| f.1));
        }
        #[cfg(feature = "umfpack")]
        {
            let mut u = eulerfsi::linsolve::umfpack::Umfpack::new();
            report("umfpack", a, &mut u, None);
            if let Some((lnz, unz)) = u.lu_nnz() {
                println!(
                    "    umfpack lnz+unz-n {} ({}, rcond {:.1e})  blas: {}",
                    lnz + unz - a.n(),
                    u.strategy_used(),
                    u.rcond(),
                    eulerfsi::linsolve::umfpack::blas_kernel()
                );
            }
        }
    }
}
