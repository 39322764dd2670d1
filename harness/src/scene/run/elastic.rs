//! The time loop of `model = "elastic"` (SPEC §1, issue #4): the monolithic fluid–elastic
//! step of `eulerfsi::fluid_solid` (u, p, B, and φ for `blended`; for `thesis` φ is
//! transported after the Newton solve), with the flow runner's time series, VTK collection,
//! progress bar and failure handling.
//!
//! The model is set up as `suites::cylinder_shear` does (so that the built-in
//! `cylinder-shear` scene reproduces `verify area-table`): `thesis` smooths the initial B
//! over ε = epsilon-cells·h, `thesis-sharp` keeps the nodal jump, `blended` uses
//! ε = epsilon-cells·h and relaxes B to I in the fluid over one Δt. h is the longest cell
//! edge of the mesh (2/2^L on [−1, 1]²).
//!
//! Kinematic form, as the flow runner: ∂u/∂t + u·∇u = −∇(p/ρ) + 2ν ∇·D(u) + (G/ρ) ∇·B, so
//! G/ρ goes to the solver and the reported pressures are times ρ (SPEC §1 has ρ = 1).
//! Only fixed steps: `[time.adaptive]` is rejected when the scene is loaded.

use std::time::Instant;

use eulerfsi::fluid_solid::{FluidSolidFlow, FluidSolidState};
use eulerfsi::mesh::QuadMesh;

use super::{
    boundary_data, conclude, io_error, newton_settings, progress_bar, unsteady_bcs, OutputSchedule,
    Outputs, RunCounters, RunError, RunOptions, RunSummary, TimeSeries,
};
use crate::scene::{Diagnostic, ElasticModel, Scene};
use crate::suites::area_table::shape_sample;
use crate::suites::{make_solver, HarnessError};

/// The mesh size h of the smoothing widths: the longest cell edge.
fn mesh_size(mesh: &QuadMesh) -> f64 {
    mesh.edges
        .iter()
        .map(|&[a, b]| {
            let (p, q) = (mesh.vertices[a], mesh.vertices[b]);
            (p[0] - q[0]).hypot(p[1] - q[1])
        })
        .fold(0.0, f64::max)
}

/// The row of the time series for `state`.
fn row(
    outputs: &Outputs,
    state: &FluidSolidState,
    radius: f64,
    k: f64,
    iterations: usize,
) -> Vec<f64> {
    let shape = outputs
        .scene
        .diagnostics
        .iter()
        .any(|d| matches!(d, Diagnostic::Shape))
        .then(|| shape_sample(state, radius, iterations).0);
    // no force diagnostic passes the scene check for this model
    let no_force = |_part: usize| [f64::NAN; 2];
    let mut row = vec![state.t, state.steps as f64, k, iterations as f64];
    row.extend(outputs.diagnostics_with(
        state.dofs(),
        &state.x,
        state.t,
        &no_force,
        shape.as_ref(),
    ));
    row
}

pub(super) fn run(
    scene: &Scene,
    model: &ElasticModel,
    opts: &RunOptions,
) -> Result<RunSummary, RunError> {
    let start = Instant::now();
    std::fs::create_dir_all(&opts.out).map_err(io_error(&opts.out))?;
    let ts = scene
        .time
        .as_ref()
        .expect("the scene check requires [time] for model \"elastic\"");
    let mesh = scene.coarse_mesh.refined(scene.level());
    let physics = &scene.file.physics;
    let h = mesh_size(&mesh);
    let epsilon = model.epsilon_cells * h;
    let (formulation, initial_b_width) = model.formulation.setup(epsilon, epsilon, ts.dt);
    let data = boundary_data(scene);
    let flow = FluidSolidFlow {
        rho: 1.0,
        nu: physics.nu,
        shear_modulus: model.shear_modulus / physics.rho,
        formulation,
        viscous: physics.viscous,
        boundary: unsteady_bcs(scene, &data),
        b_dirichlet: None,
        disks: model.disks.clone(),
        scheme: ts.scheme,
        quadrature: 3,
        newton: newton_settings(scene, opts),
        stabilisation: model.stabilisation,
        reinitialisation: model.reinitialisation,
        initial_b_width,
    };
    let radius = model.disks[0].radius;
    let mut outputs = Outputs::new(scene, &mesh, opts)?;
    let pb = progress_bar(scene, opts);

    let mut state = flow.start(&mesh, ts.t_start).map_err(HarnessError::from)?;
    outputs.check_points(&state.assembler)?;
    let ndof = state.n_model_dofs();
    let mut series = TimeSeries::create(&opts.out, scene, ndof)?;
    let mut solver = make_solver(&scene.file.newton.linear_solver, state.dofs())?;

    series.push(row(&outputs, &state, radius, 0.0, 0))?;
    outputs.vtk_with(state.dofs(), &state.x, Some(state.phi()), state.t)?;

    let mut schedule = OutputSchedule::new(scene, ts.t_start);
    let mut last_written = 0;
    let mut failure = None;
    let span = ts.t_end - ts.t_start;
    let tol = 1e-9 * ts.dt;
    while state.t < ts.t_end - tol {
        let t_before = state.t;
        // Δt exactly, so that the factorisation of the step operator is reused; only a
        // last step that is really shorter gets its own size
        let rest = ts.t_end - state.t;
        let k = if rest < ts.dt - tol { rest } else { ts.dt };
        let reports = match flow.step(&mut state, k, solver.as_mut()) {
            Ok(r) => r,
            Err(e) => {
                failure = Some(format!(
                    "step {} from t = {t_before} (dt = {k:.3e}) failed: {e}",
                    state.steps + 1
                ));
                break;
            }
        };
        if state.x.iter().chain(state.phi()).any(|v| !v.is_finite()) {
            failure = Some(format!(
                "step {} to t = {} gave a non-finite state (NaN or Inf)",
                state.steps, state.t
            ));
            break;
        }
        // fixed steps: tⁿ = t₀ + n Δt, not the sum of the Δt (which drifts by round-off)
        let on_grid = (ts.t_start + state.steps as f64 * ts.dt).min(ts.t_end);
        if (state.t - on_grid).abs() <= tol {
            state.t = on_grid;
        }
        let iters: usize = reports.iter().map(|r| r.iterations).sum();
        series.push(row(&outputs, &state, radius, k, iters))?;
        if schedule.due(state.t, state.steps, tol) {
            outputs.vtk_with(state.dofs(), &state.x, Some(state.phi()), state.t)?;
            last_written = state.steps;
        }
        pb.set_position((1000.0 * (state.t - ts.t_start) / span) as u64);
        pb.set_message(format!(
            "t = {:.4}  step {}  newton {iters}",
            state.t, state.steps
        ));
    }
    // the final (or last good) state is always in the collection
    if last_written != state.steps {
        outputs.vtk_with(state.dofs(), &state.x, Some(state.phi()), state.t)?;
    }
    pb.finish_and_clear();
    let counters = RunCounters {
        steps: state.steps,
        newton_iterations: state.newton_iterations,
        assemble_s: state.assemble_s,
        factor_s: state.factor_s,
        solve_s: state.solve_s,
        t: state.t,
    };
    conclude(&series, &outputs, failure, ndof, counters, start)
}
