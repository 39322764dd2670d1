//! The fill-reducing orderings of the condensed Stokes Q2/P1disc Jacobian (unit square,
//! level 5 and 6: 9,410 and 37,378 condensed unknowns), one thread: the nested dissection of
//! the mesh's cells (faer's default with a dof layout), METIS on the node quotient of AᵀA,
//! and METIS on the dof graph of AᵀA (`faer-metis`). The ordering alone, without the rest of
//! the symbolic analysis; the fill of each is printed by `examples/node_ordering.rs`.

use std::sync::Arc;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};

use eulerfsi::fem::dofmap::DofMap;
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::flow::boundary::dirichlet_everywhere;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::linsolve::condensation::StaticCondensation;
use eulerfsi::linsolve::faer_lu::FaerLu;
use eulerfsi::linsolve::metis::metis_column_ordering;
use eulerfsi::linsolve::node_ordering::{node_ordering, DofNodes, NodeGraph};
use eulerfsi::linsolve::LinearSolver;
use eulerfsi::newton::NewtonSettings;
use eulerfsi::sparse::CscMatrix;

/// The condensed Stokes Jacobian at `level` and its dof map.
fn condensed_stokes(level: usize) -> (CscMatrix, DofMap) {
    let mesh = QuadMesh::unit_square(level);
    let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]), 0.0];
    let problem = SteadyFlow {
        nu: 1.0,
        convection: false,
        viscous: ViscousForm::Gradient,
        forcing: None,
        boundary: dirichlet_everywhere(&mesh, &g),
        time: 0.0,
        quadrature: 3,
        newton: NewtonSettings::default(),
    };
    let (disc, x) = problem.discretise(&mesh).expect("discretises");
    let asm = &disc.assembler;
    let mut jac = asm.new_matrix();
    let mut r = vec![0.0; asm.n_dofs()];
    asm.residual_and_jacobian(&problem.kernel(), &x, &mut r, &mut jac);
    let mut sc = StaticCondensation::new(
        Box::new(FaerLu::new()),
        Arc::new(eulerfsi::discretisation::cell_blocks(&asm.dofs)),
    );
    sc.factor(&jac).expect("factors");
    (
        sc.reduced_matrix().expect("factored").clone(),
        asm.dofs.clone(),
    )
}

fn orderings(c: &mut Criterion) {
    let mut g = c.benchmark_group("ordering");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for level in [5, 6] {
        let (a, dofs) = condensed_stokes(level);
        let blocks = eulerfsi::discretisation::cell_blocks(&dofs);
        let kept = blocks.kept_dofs(dofs.n_dofs);
        let id = |what: &str| BenchmarkId::new(what, format!("L{level}_n{}", a.n()));
        g.bench_function(id("cells"), |b| {
            b.iter(|| {
                // a new layout each time: the cell dissection is cached per layout
                let nodes = DofNodes::of_dofmap(&dofs).restrict(&kept);
                node_ordering(&a.pattern, &nodes, NodeGraph::Cells).expect("orders")
            })
        });
        let nodes = DofNodes::of_dofmap(&dofs).restrict(&kept);
        g.bench_function(id("metis_nodes_ata"), |b| {
            b.iter(|| node_ordering(&a.pattern, &nodes, NodeGraph::QuotientAtA).expect("orders"))
        });
        g.bench_function(id("metis_dofs_ata"), |b| {
            b.iter(|| metis_column_ordering(&a.pattern).expect("orders"))
        });
    }
    g.finish();
}

criterion_group!(benches, orderings);
criterion_main!(benches);
