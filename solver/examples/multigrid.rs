//! Geometric multigrid with Vanka smoothing (`linsolve::multigrid`) on the Jacobians of the
//! unit-square flow problems, level by level: iterations to a relative residual, the mean
//! convergence factor per cycle, setup (Galerkin operators, Vanka inverses, coarse LU) and
//! solve time, time per unknown, and the difference to faer's LU solution (`--lu`).
//!
//! Stokes (ν = 1) by default; `--ns` the Navier–Stokes Jacobian (ν = 0.01) at the velocity
//! u = curl(sin²(πx) sin²(πy)) (|u| ≲ 1, Re ≈ 100); `--distorted` the distorted unit square;
//! `--outflow` a do-nothing right side (no pinned pressure) instead of Dirichlet everywhere.
//!
//! `cargo run --release --example multigrid -- [--levels 3..7] [--ns] [--cycles]
//!  [--damping 1.0] [--smooth 2] [--gamma 1] [--coarsest 16] [--tol 1e-8] [--lu]`
//! (`--cycles`: multigrid alone; default FGMRES preconditioned by one V-cycle).

use std::f64::consts::PI;
use std::time::Instant;

use eulerfsi::fem::dofmap::Field;
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::flow::boundary::{dirichlet_everywhere, SpaceTimeVector, VelocityBc};
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::linsolve::multigrid::{MgMode, Multigrid, MultigridSettings};
use eulerfsi::linsolve::LinearSolver;
use eulerfsi::newton::NewtonSettings;

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    args.iter()
        .position(|a| a == name)
        .map_or(default, |k| match args[k + 1].parse() {
            Ok(v) => v,
            Err(_) => panic!("bad value for {name}"),
        })
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let levels: String = arg(&args, "--levels", "3..7".to_string());
    let (l0, l1) = levels
        .split_once("..")
        .map(|(a, b)| (a.parse::<usize>().unwrap(), b.parse::<usize>().unwrap()))
        .unwrap_or_else(|| {
            let l = levels.parse().unwrap();
            (l, l)
        });
    let ns = args.iter().any(|a| a == "--ns");
    let lu = args.iter().any(|a| a == "--lu");
    let distorted = args.iter().any(|a| a == "--distorted");
    let outflow = args.iter().any(|a| a == "--outflow");
    let settings = MultigridSettings {
        mode: if args.iter().any(|a| a == "--cycles") {
            MgMode::Cycles
        } else {
            MgMode::Fgmres
        },
        damping: arg(&args, "--damping", 1.0),
        pre_smoothing: arg(&args, "--smooth", 2),
        post_smoothing: arg(&args, "--smooth", 2),
        gamma: arg(&args, "--gamma", 1),
        coarsest_cells: arg(&args, "--coarsest", 16),
        rel_tol: arg(&args, "--tol", 1e-8),
        max_iterations: arg(&args, "--max", 100),
    };
    println!(
        "# {} {:?}, {}",
        if ns {
            "Navier–Stokes ν = 0.01"
        } else {
            "Stokes ν = 1"
        },
        settings,
        if distorted {
            "distorted unit square"
        } else {
            "unit square"
        }
    );
    println!(
        "level  ndof  levels  iterations  factor  setup_s  solve_s  us_per_unknown  rel_res{}",
        if lu { "  lu_s  rel_diff_lu" } else { "" }
    );
    for level in l0..=l1 {
        let mesh = if distorted {
            QuadMesh::distorted_unit_square(level)
        } else {
            QuadMesh::unit_square(level)
        };
        let g = |p: [f64; 2], _t: f64| [p[1] * (1.0 - p[1]) * p[0], 0.3 * p[0] * p[0]];
        let f = |p: [f64; 2]| [(PI * p[0]).sin() * p[1], (PI * p[1]).cos()];
        let problem = SteadyFlow {
            nu: if ns { 0.01 } else { 1.0 },
            convection: ns,
            viscous: ViscousForm::Gradient,
            forcing: Some(&f),
            boundary: if outflow {
                mesh.boundary_parts
                    .iter()
                    .map(|p| {
                        let bc = if p.name == "right" {
                            VelocityBc::DoNothing
                        } else {
                            VelocityBc::Dirichlet(&g as &SpaceTimeVector)
                        };
                        (p.name.as_str(), bc)
                    })
                    .collect()
            } else {
                dirichlet_everywhere(&mesh, &g)
            },
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let (disc, mut x) = problem.discretise(&mesh).unwrap();
        let asm = &disc.assembler;
        let dofs = disc.dofs();
        if ns {
            // u = curl ψ, ψ = sin²(πx) sin²(πy): divergence-free, zero on the boundary
            let (u1, u2) = (dofs.offset(Field::U1), dofs.offset(Field::U2));
            for (k, p) in dofs.q2_coords.iter().enumerate() {
                if asm.is_constrained(u1 + k) {
                    continue;
                }
                let (sx, sy) = ((PI * p[0]).sin(), (PI * p[1]).sin());
                let (cx, cy) = ((PI * p[0]).cos(), (PI * p[1]).cos());
                x[u1 + k] = 2.0 * PI * sx * sx * sy * cy;
                x[u2 + k] = -2.0 * PI * sx * cx * sy * sy;
            }
        }
        let mut jac = asm.new_matrix();
        let mut r = vec![0.0; asm.n_dofs()];
        asm.residual_and_jacobian(&problem.kernel(), &x, &mut r, &mut jac);
        let b: Vec<f64> = r.iter().map(|v| -v).collect();
        let n = b.len();

        let mut mg = Multigrid::new(dofs, settings);
        let t = Instant::now();
        mg.factor(&jac).unwrap();
        let setup_s = t.elapsed().as_secs_f64();
        let mut sol = b.clone();
        let t = Instant::now();
        let res = mg.solve_in_place(&mut sol);
        let solve_s = t.elapsed().as_secs_f64();
        let iterations = mg.last_iterations;
        let mut y = vec![0.0; n];
        jac.mul_vec(&sol, &mut y);
        let norm = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let rr: Vec<f64> = y.iter().zip(&b).map(|(a, c)| a - c).collect();
        let rel_res = if res.is_ok() {
            norm(&rr) / norm(&b)
        } else {
            f64::NAN
        };
        // mean factor per iteration: (‖r_k‖/‖r_0‖)^(1/k); per cycle for --cycles
        let factor = match mg.last_history.last() {
            Some(&last) => last.powf(1.0 / mg.last_history.len() as f64),
            None => rel_res.powf(1.0 / iterations.max(1) as f64),
        };
        print!(
            "{level:5}  {n:8}  {:6}  {iterations:10}  {factor:6.3}  {setup_s:7.3}  {solve_s:7.3}  \
             {:14.3}  {rel_res:8.1e}",
            mg.hierarchy().n_levels(),
            1e6 * (setup_s + solve_s) / n as f64
        );
        if let Err(e) = &res {
            print!("  ({e}; history {:?})", mg.last_history);
        }
        if lu {
            let mut direct = eulerfsi::discretisation::linear_solver("faer+sc", dofs).unwrap();
            let t = Instant::now();
            direct.factor(&jac).unwrap();
            let mut xd = b.clone();
            direct.solve_in_place(&mut xd).unwrap();
            let lu_s = t.elapsed().as_secs_f64();
            let d: Vec<f64> = xd.iter().zip(&sol).map(|(a, c)| a - c).collect();
            print!("  {lu_s:6.3}  {:9.1e}", norm(&d) / norm(&xd));
        }
        println!();
    }
}
