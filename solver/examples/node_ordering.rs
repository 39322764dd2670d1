//! Orders the condensed Stokes Q2/P1disc Jacobian of the unit square at one level by METIS on
//! the dof graph of AᵀA (`faer-metis`), METIS on the node quotient of AᵀA, and the nested
//! dissection of the cells (`faer`'s default, `linsolve::node_ordering`), and prints the
//! ordering time (CPU), the whole symbolic analysis, the numeric factorisation, the fill bound
//! (and with `--fill` the stored factor entries) and the difference of the solutions. One
//! thread. `--dfg` uses the DFG channel mesh, `--elastic` the fluid–elastic field layout
//! (both with made-up values on the true pattern: the fill depends on the pattern only).
//!
//! `cargo run --release --example node_ordering -- [LEVEL] [--dfg] [--elastic] [--fill]
//!  [--repeats N]`

use std::sync::Arc;

use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::flow::boundary::dirichlet_everywhere;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::linsolve::condensation::StaticCondensation;
use eulerfsi::linsolve::faer_lu::{FaerLu, Ordering};
use eulerfsi::linsolve::node_ordering::{node_ordering, DofNodes, NodeGraph};
use eulerfsi::linsolve::{metis, LinearSolver};
use eulerfsi::newton::NewtonSettings;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let level: usize = args
        .iter()
        .find(|a| !a.starts_with("--") && a.parse::<usize>().is_ok())
        .map_or(6, |a| a.parse().unwrap());
    let fill = args.iter().any(|a| a == "--fill");
    let repeats: usize = args
        .iter()
        .position(|a| a == "--repeats")
        .map_or(1, |k| args[k + 1].parse().unwrap());
    let dfg = args.iter().any(|a| a == "--dfg");
    let elastic = args.iter().any(|a| a == "--elastic");
    let mesh = if dfg {
        eulerfsi::fem::coarse_meshes::dfg_channel()
            .unwrap()
            .refined(level)
    } else {
        QuadMesh::unit_square(level)
    };
    let (jac, dofs) = if elastic || dfg {
        // the flow or the fluid–elastic layout (u, p, B) on the cell-clique pattern, values
        // made up (diagonally dominant): fill depends on the pattern only
        use eulerfsi::fem::dofmap::{DofMap, FieldSet};
        let fields = if elastic {
            FieldSet::fluid_solid(false)
        } else {
            FieldSet::flow()
        };
        let dofs = DofMap::new(&mesh, &fields);
        let asm = eulerfsi::fem::assembly::Assembler::new(
            &mesh,
            dofs.clone(),
            eulerfsi::fem::quadrature::QuadratureRule::gauss_square(3),
        );
        let mut m = asm.new_matrix();
        let (cp, ri) = (m.pattern.col_ptr().to_vec(), m.pattern.row_idx().to_vec());
        for j in 0..m.n() {
            for (v, &i) in m.values[cp[j]..cp[j + 1]]
                .iter_mut()
                .zip(&ri[cp[j]..cp[j + 1]])
            {
                *v = if i == j {
                    100.0
                } else {
                    ((i * 7 + j * 13) % 17) as f64 / 17.0 - 0.5
                };
            }
        }
        (m, dofs)
    } else {
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]), 0.0];
        let f = |p: [f64; 2]| [p[0].cos(), p[0] * p[1]];
        let problem = SteadyFlow {
            nu: 1.0,
            convection: false,
            viscous: ViscousForm::Gradient,
            forcing: Some(&f),
            boundary: dirichlet_everywhere(&mesh, &g),
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let (disc, x) = problem.discretise(&mesh).unwrap();
        let asm = &disc.assembler;
        let mut jac = asm.new_matrix();
        let mut r = vec![0.0; asm.n_dofs()];
        asm.residual_and_jacobian(&problem.kernel(), &x, &mut r, &mut jac);
        (jac, asm.dofs.clone())
    };
    let n_full = dofs.n_dofs;
    let blocks = Arc::new(eulerfsi::discretisation::cell_blocks(&dofs));
    let mut sc = StaticCondensation::new(Box::new(FaerLu::new()), blocks.clone());
    sc.factor(&jac).unwrap();
    let a = sc.reduced_matrix().unwrap().clone();
    let nodes = Arc::new(DofNodes::of_dofmap(&dofs).restrict(&blocks.kept_dofs(n_full)));
    println!(
        "level {level}: {} unknowns, condensed {} (nnz {})",
        n_full,
        a.n(),
        a.nnz()
    );
    let b: Vec<f64> = (0..a.n()).map(|i| 1.0 + (i as f64 * 0.7).sin()).collect();
    let mut reference: Option<Vec<f64>> = None;
    for rep in 0..repeats {
        for (label, ord) in [
            ("metis(AtA dofs)", Ordering::Metis),
            (
                "metis(nodes AtA)",
                Ordering::Nodes {
                    nodes: nodes.clone(),
                    graph: NodeGraph::QuotientAtA,
                },
            ),
            (
                "cells",
                Ordering::Nodes {
                    nodes: nodes.clone(),
                    graph: NodeGraph::Cells,
                },
            ),
        ] {
            // the ordering alone
            let t = cpu_s();
            let perm = match &ord {
                Ordering::Metis => metis::metis_column_ordering(&a.pattern).unwrap(),
                Ordering::Nodes { graph, .. } => {
                    // a fresh layout, so the cell dissection is not taken from the cache
                    let fresh = DofNodes::of_dofmap(&dofs).restrict(&blocks.kept_dofs(n_full));
                    node_ordering(&a.pattern, &fresh, *graph).unwrap()
                }
                _ => unreachable!(),
            };
            let t_order = cpu_s() - t;
            assert_eq!(perm.len(), a.n());
            let mut s = FaerLu::with_ordering(ord);
            s.factor(&a).unwrap();
            let tm = s.timings();
            let mut xs = b.clone();
            s.solve_in_place(&mut xs).unwrap();
            let diff = reference.as_ref().map_or(0.0, |x0| {
                let num: f64 = xs.iter().zip(x0).map(|(p, q)| (p - q).powi(2)).sum();
                let den: f64 = x0.iter().map(|q| q * q).sum();
                (num / den).sqrt()
            });
            if reference.is_none() {
                reference = Some(xs.clone());
            }
            // numeric factorisation again (symbolic reused), CPU time, best of 3
            let numeric_cpu = (0..3)
                .map(|_| {
                    let t = cpu_s();
                    s.factor(&a).unwrap();
                    cpu_s() - t
                })
                .fold(f64::INFINITY, f64::min);
            let st = s.stats().unwrap();
            let entries = if fill && rep == 0 {
                s.factor_entries()
                    .map_or("-".into(), |(st, nz)| format!("{st} ({nz} nonzero)"))
            } else {
                "-".into()
            };
            println!(
                "{label:>18}: ordering {t_order:.3} s (CPU), symbolic {:.3} s, numeric {:.3} s (CPU {numeric_cpu:.3} s), \
                 bound nnz(L+U) {}, stored {entries}, supernodes {}, |x - x_ref|/|x_ref| {diff:.1e}",
                tm.symbolic_s, tm.numeric_s, st.nnz_lu_bound, st.n_supernodes
            );
        }
    }
}

/// CPU seconds this thread has run (first field of /proc/thread-self/schedstat, in ns): on a
/// shared machine it does not count the time other processes hold the core.
fn cpu_s() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .map_or(f64::NAN, |ns| ns * 1e-9)
}
