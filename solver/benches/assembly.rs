//! Assembly of the Navier–Stokes Jacobian and residual (the speed figure to beat: NGSolve
//! assembles the level-6 Stokes system in 0.086 s on this machine; the aim is half of that).
//!
//! `cargo bench -p eulerfsi --bench assembly`

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use eulerfsi::fem::assembly::Assembler;
use eulerfsi::fem::dofmap::DofMap;
use eulerfsi::fem::dofmap::FieldSet;
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::fem::quadrature::QuadratureRule;
use eulerfsi::flow::navier_stokes::{NavierStokes, ViscousForm};

fn bench_assembly(c: &mut Criterion) {
    let mut group = c.benchmark_group("jacobian_assembly");
    group.sample_size(10);
    for level in [4usize, 5, 6] {
        let mesh = QuadMesh::distorted_unit_square(level);
        let dofs = DofMap::new(&mesh, &FieldSet::flow());
        let asm = Assembler::new(&mesh, dofs, QuadratureRule::gauss_square(3));
        let x: Vec<f64> = (0..asm.n_dofs())
            .map(|i| ((i * 37 % 101) as f64) * 0.01)
            .collect();
        let f = |p: [f64; 2]| [p[1], -p[0]];
        for (name, convection) in [("stokes", false), ("navier_stokes", true)] {
            let kernel = NavierStokes::steady(0.01, convection, ViscousForm::Gradient, Some(&f));
            let mut jac = asm.new_matrix();
            let mut r = vec![0.0; asm.n_dofs()];
            group.bench_with_input(BenchmarkId::new(name, level), &level, |b, _| {
                b.iter(|| asm.residual_and_jacobian(&kernel, &x, &mut r, &mut jac))
            });
        }
    }
    group.finish();
}

fn bench_setup(c: &mut Criterion) {
    // pattern + scatter table + geometry: once per mesh
    let mut group = c.benchmark_group("assembler_setup");
    group.sample_size(10);
    for level in [5usize, 6] {
        let mesh = QuadMesh::unit_square(level);
        group.bench_with_input(BenchmarkId::from_parameter(level), &level, |b, _| {
            b.iter(|| {
                let dofs = DofMap::new(&mesh, &FieldSet::flow());
                Assembler::new(&mesh, dofs, QuadratureRule::gauss_square(3))
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_assembly, bench_setup);
criterion_main!(benches);
