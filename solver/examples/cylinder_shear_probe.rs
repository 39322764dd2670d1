//! Scratch timing of the cylinder-shear run (SPEC §4); the suite lives in the harness.
use std::time::Instant;

use eulerfsi::elastic::Formulation;
use eulerfsi::fluid_solid::{Disk, FluidSolidFlow};
use eulerfsi::linsolve::condensation::StaticCondensation;
use eulerfsi::linsolve::faer_lu::FaerLu;
use eulerfsi::mesh::QuadMesh;
use eulerfsi::navier_stokes::ViscousForm;
use eulerfsi::newton::NewtonSettings;
use eulerfsi::time_scheme::TimeScheme;
use eulerfsi::unsteady::UnsteadyBc;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let level: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(3);
    let blended = args.get(2).map(|s| s == "blended").unwrap_or(true);
    let steps: usize = args.get(3).map(|s| s.parse().unwrap()).unwrap_or(5);
    let mesh = QuadMesh::square_pm1(level);
    let h = 2.0 / (1usize << level) as f64;
    let top = |_p: [f64; 2], t: f64| {
        if t <= 2.0 + 1e-12 {
            [0.5, 0.0]
        } else {
            [0.0, 0.0]
        }
    };
    let bottom = |_p: [f64; 2], t: f64| {
        if t <= 2.0 + 1e-12 {
            [-0.5, 0.0]
        } else {
            [0.0, 0.0]
        }
    };
    let formulation = if blended {
        Formulation::Blended {
            epsilon: 1.5 * h,
            relax_time: 0.1,
        }
    } else {
        Formulation::Thesis
    };
    let problem = FluidSolidFlow {
        rho: 1.0,
        nu: 1.0,
        shear_modulus: 4.0,
        formulation,
        viscous: ViscousForm::Symmetric,
        boundary: vec![
            ("top", UnsteadyBc::Dirichlet(&top)),
            ("bottom", UnsteadyBc::Dirichlet(&bottom)),
            ("left", UnsteadyBc::DoNothing),
            ("right", UnsteadyBc::DoNothing),
        ],
        b_dirichlet: None,
        disks: vec![Disk {
            centre: [0.0, 0.0],
            radius: 0.5,
        }],
        scheme: TimeScheme::CrankNicolson,
        quadrature: 3,
        newton: NewtonSettings {
            abs_tol: 1e-9,
            verbose: true,
            ..Default::default()
        },
    };
    let t0 = Instant::now();
    let mut state = problem.start(&mesh, 0.0).unwrap();
    println!(
        "level {level}: newton n = {}, model ndof = {}",
        state.x.len(),
        state.n_model_dofs()
    );
    let mut lu = StaticCondensation::new(
        Box::new(FaerLu::new()),
        std::sync::Arc::new(state.dofs().cell_blocks()),
    );
    for s in 0..steps {
        let t = Instant::now();
        let reps = problem
            .step(&mut state, 0.1, &mut lu, &mut |_, _, _, _, _, _| {})
            .unwrap();
        let b11 = state.q2_field("B11").unwrap();
        let bmax = b11.iter().cloned().fold(f64::MIN, f64::max);
        println!(
            "step {s} t={:.2} iters {} wall {:.2}s max B11 {bmax:.3}",
            state.t,
            reps[0].iterations,
            t.elapsed().as_secs_f64()
        );
    }
    println!(
        "total {:.2}s assemble {:.2} factor {:.2} solve {:.2}",
        t0.elapsed().as_secs_f64(),
        state.assemble_s,
        state.factor_s,
        state.solve_s
    );
}
