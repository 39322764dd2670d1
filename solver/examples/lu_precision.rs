//! Single against double precision factors of faer's LU on a Q2/P1disc Navier–Stokes
//! Jacobian (time-step mass term σ): factorisation and triangular-solve times, alternated in
//! one process (min of `--repeats`), and the residual of one solve and of the refined
//! solution (mixed-precision iterative refinement, the f64 residual corrected with the f32
//! factors).
//!
//! `cargo run --release --example lu_precision -- [--cells 96] [--sigma 200] [--repeats 5]`

use std::time::Instant;

use eulerfsi::linsolve::faer_lu::{FaerLu, Precision};
use eulerfsi::linsolve::LinearSolver;
// The generated test matrices of the solver's unit tests (not part of the library): the
// file names `crate::sparse`, which this `use` provides here.
use eulerfsi::sparse;
#[path = "../src/linsolve/testmat.rs"]
#[allow(dead_code, unused_imports)]
mod testmat;
use testmat::{q2p1_saddle_point, SaddleOptions};

fn main() {
    let mut cells = 96;
    let mut sigma = 200.0;
    let mut repeats = 5;
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < args.len() {
        let v = args.get(i + 1).cloned().unwrap_or_default();
        match args[i].as_str() {
            "--cells" => cells = v.parse().expect("--cells N"),
            "--sigma" => sigma = v.parse().expect("--sigma S"),
            "--repeats" => repeats = v.parse().expect("--repeats K"),
            other => panic!("unknown argument {other}"),
        }
        i += 2;
    }
    let mut opts = SaddleOptions::navier_stokes_jacobian();
    opts.sigma = sigma;
    let a = q2p1_saddle_point(cells, opts);
    let n = a.n();
    let b: Vec<f64> = (0..n).map(|i| ((i as f64) * 0.37).sin() + 0.5).collect();
    let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
    println!("{cells}×{cells} cells, n = {n}, σ = {sigma}");
    let mut solvers = [
        ("f64", FaerLu::new().with_precision(Precision::Double)),
        ("f32", FaerLu::new().with_precision(Precision::Single)),
    ];
    let mut best = [[f64::INFINITY; 2]; 2];
    for _ in 0..repeats {
        for (k, (_, s)) in solvers.iter_mut().enumerate() {
            let t = Instant::now();
            s.factor(&a).unwrap();
            best[k][0] = best[k][0].min(t.elapsed().as_secs_f64());
            let mut x = b.clone();
            let t = Instant::now();
            for _ in 0..10 {
                x.copy_from_slice(&b);
                s.solve_in_place(&mut x).unwrap();
            }
            best[k][1] = best[k][1].min(t.elapsed().as_secs_f64() / 10.0);
        }
    }
    for (k, (label, s)) in solvers.iter_mut().enumerate() {
        let mut x = b.clone();
        s.solve_in_place(&mut x).unwrap();
        let r1 = a.residual_norm(&x, &b) / bn;
        // two refinement steps: x += M⁻¹ (b − A x)
        for _ in 0..2 {
            let mut r = vec![0.0; n];
            a.mul_vec(&x, &mut r);
            r.iter_mut().zip(&b).for_each(|(r, b)| *r = b - *r);
            s.solve_in_place(&mut r).unwrap();
            x.iter_mut().zip(&r).for_each(|(x, d)| *x += d);
        }
        let r3 = a.residual_norm(&x, &b) / bn;
        let st = s.stats().unwrap();
        println!(
            "  supernodes {}, nnz(L+U) bound {}",
            st.n_supernodes, st.nnz_lu_bound
        );
        println!(
            "{label}: factor {:.3} s, solve {:.4} s, |r|/|b| after one solve {r1:.1e}, after two refinements {r3:.1e}",
            best[k][0], best[k][1]
        );
    }
}
