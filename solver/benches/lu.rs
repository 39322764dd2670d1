//! Numeric LU factorisation + one solve, symbolic analysis reused (the Newton-loop cost),
//! single-threaded: faer with COLAMD (faer's own default), faer with this crate's default
//! ordering, and (feature `umfpack`) UMFPACK.
//!
//! Matrices: the generated Q2/P1disc Stokes stand-ins (`linsolve::testmat`) on 32×32 and
//! 64×64 cells (11,522 and 45,570 unknowns), plus /work/matrices/stokes_L{5,6}.mtx when
//! present (L7 too if `LU_BENCH_L7=1`; each sample then takes seconds).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use std::time::Duration;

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

fn matrices() -> Vec<(String, CscMatrix)> {
    let mut v: Vec<(String, CscMatrix)> = [32usize, 64]
        .iter()
        .map(|&c| {
            let a = q2p1_saddle_point(c, SaddleOptions::stokes());
            (format!("gen{c}x{c}_n{}", a.n()), a)
        })
        .collect();
    let mut levels = vec![5, 6];
    if std::env::var("LU_BENCH_L7").is_ok_and(|s| s == "1") {
        levels.push(7);
    }
    for l in levels {
        let p = std::path::PathBuf::from(format!("/work/matrices/stokes_L{l}.mtx"));
        if let Ok(a) = read_matrix_market(&p) {
            v.push((format!("stokesL{l}_n{}", a.n()), a));
        }
    }
    v
}

fn bench_one(c: &mut Criterion, group: &str, name: &str, a: &CscMatrix, s: &mut dyn LinearSolver) {
    let b: Vec<f64> = (0..a.n()).map(|i| 1.0 + (i as f64 * 0.7).sin()).collect();
    let mut x = b.clone();
    s.factor(a).expect("factor"); // symbolic analysis outside the timing
    let mut g = c.benchmark_group(group);
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    g.bench_function(BenchmarkId::new(s.name(), name), |bch| {
        bch.iter(|| {
            s.factor(a).expect("factor");
            x.copy_from_slice(&b);
            s.solve_in_place(&mut x).expect("solve");
        })
    });
    g.finish();
}

fn lu(c: &mut Criterion) {
    for (name, a) in matrices() {
        bench_one(
            c,
            "faer_colamd",
            &name,
            &a,
            &mut FaerLu::with_ordering(Ordering::Colamd),
        );
        bench_one(c, "faer_default", &name, &a, &mut FaerLu::new());
        #[cfg(feature = "umfpack")]
        bench_one(
            c,
            "umfpack",
            &name,
            &a,
            &mut eulerfsi::linsolve::umfpack::Umfpack::new(),
        );
    }
}

criterion_group!(benches, lu);
criterion_main!(benches);
