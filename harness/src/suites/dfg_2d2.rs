//! Suite `dfg-2d2` (SPEC §5): the DFG "flow around a cylinder" benchmark 2D-2
//! (Schäfer & Turek 1996), Re = 100, periodic vortex shedding.
//!
//! The geometry and the boundary conditions are those of 2D-1 ([`super::dfg`]) with
//! U_max = 1.5 (Ū = 2U_max/3 = 1, Re = Ū D/ν = 100). Time stepping: Crank–Nicolson (second
//! order, the thesis' default) with the monolithic Newton per step, reusing the factorisation
//! across steps while the residual contracts ([`JacobianUpdate::WhileContracting`]; or with
//! `--krylov` FGMRES on the kept factorisation, [`JacobianUpdate::Krylov`]).
//!
//! Start-up: the flow starts from the steady (symmetric, unstable) Re = 100 solution, and
//! for t < T_KICK the cylinder turns with angular speed ω(t) = Ω sin(π t / T_KICK), an
//! antisymmetric disturbance that sets off the shedding within a few periods instead of the
//! many time units the round-off asymmetry needs. After T_KICK the boundary data are the
//! benchmark's; the run continues until successive C_L periods agree (see
//! [`PeriodMonitor`]), and the values come from the last full period only, so the start-up
//! does not enter them.
//!
//! Forces: the volume formulation with the θ-step residual, which is consistent at the
//! middle of the step (see `eulerfsi::flow::forces`). C = 2F/(ρ Ū² D), D = 0.1. The maxima per
//! period are refined by the parabola through the largest sample and its neighbours (plain
//! sampling underestimates a maximum by O(Δt²)); the period is the time between upward zero
//! crossings of C_L, linearly interpolated; St = D f / Ū.

use std::io;
use std::path::Path;
use std::time::Instant;

use eulerfsi::fem::coarse_meshes::DfgChannelMesh;
use eulerfsi::flow::boundary::VelocityBc;
use eulerfsi::flow::forces::force_coefficients;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::flow::unsteady::UnsteadyFlow;
use eulerfsi::newton::{JacobianUpdate, NewtonSettings};
use eulerfsi::time::scheme::TimeScheme;
use serde::Serialize;
use serde_json::json;

use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{make_solver, reference, HarnessError, Levels};
use crate::convergence::{observed_order_dt, richardson_dt0};
use crate::plots::{lines, save, PlotFile};
use crate::progress::Progress;
use crate::results::{f64_array, Bound, Meta, Row, SuiteResult};

const H: f64 = 0.41;
const U_MAX: f64 = 1.5;
const U_MEAN: f64 = 1.0;
const NU: f64 = 1e-3;
const DIAMETER: f64 = 0.1;
const CENTRE: [f64; 2] = [0.2, 0.2];
/// The suite's default time step.
pub const DEFAULT_DT: f64 = 0.01;

/// Newton's Jacobian update in the time steps: chord steps while ‖R‖ contracts by 0.5 (at
/// a fixed Δt with Crank–Nicolson the cheapest, see `eulerfsi::newton`).
pub const DEFAULT_JACOBIAN: JacobianUpdate = JacobianUpdate::WhileContracting { contraction: 0.5 };

/// The steady start's Newton, whatever the stepping's: chord steps while ‖R‖ contracts by
/// half (also with `--jacobian-reuse 0`, which sets the stepping's). A chord step costs one
/// triangular solve and one residual, a factorisation about twenty triangular solves (level
/// 3, `faer32+sc`, `--jacobian-reuse 0.3`: 161 s for 5,218 solves, 76.7 s for 122
/// factorisations), so even slow chord steps pay:
/// at level 3 (`faer32+sc`, the dfg-2d2 scene's same start) the three continuation solves take
/// 7 factorisations and 18 chord steps (2 of them discarded), 6.4 s, against 14
/// factorisations and 12.5 s with exact Newton.
pub const STEADY_JACOBIAN: JacobianUpdate = JacobianUpdate::WhileContracting { contraction: 0.5 };

/// The report's time steps: Δt, Δt/2, Δt/4 on one level show the order in Δt and give the
/// Δt → 0 values (about 8 minutes at level 2).
pub const REPORT_DTS: [f64; 3] = [0.01, 0.005, 0.0025];
/// Length of the start-up disturbance (about one shedding period).
pub const T_KICK: f64 = 0.3;
/// Peak angular speed of the disturbance: surface speed Ω r = Ū.
const OMEGA: f64 = U_MEAN / (0.5 * DIAMETER);

fn inflow(p: [f64; 2], _t: f64) -> [f64; 2] {
    [4.0 * U_MAX * p[1] * (H - p[1]) / (H * H), 0.0]
}

fn no_slip(_: [f64; 2], _t: f64) -> [f64; 2] {
    [0.0, 0.0]
}

/// The cylinder at rest, or turning during the start-up.
fn cylinder(p: [f64; 2], t: f64) -> [f64; 2] {
    if t >= T_KICK {
        return [0.0, 0.0];
    }
    let w = OMEGA * (std::f64::consts::PI * t / T_KICK).sin();
    [-w * (p[1] - CENTRE[1]), w * (p[0] - CENTRE[0])]
}

/// The default of [`ShedConfig::periodic_tol`].
pub const PERIODIC_TOL: f64 = 1e-4;

/// What one level's run is.
#[derive(Debug, Clone)]
pub struct ShedConfig {
    pub level: usize,
    pub dt: f64,
    /// Give up (and report the last periods found) at this time.
    pub t_max: f64,
    /// Stop when the last two periods agree to this relative difference (C_L,max, C_D,max,
    /// period).
    ///
    /// Default [`PERIODIC_TOL`]. Why 1e-4 and not 1e-3: after the kick C_L,max approaches
    /// its limit cycle geometrically, from above, each period's change about 0.54 times the
    /// one before (q ≈ 0.54; level 3, Δt = 0.005: −2.3e-3, −1.3e-3, −7e-4). Stopping at a
    /// change δ leaves about δ·q/(1 − q) ≈ δ still to come, so 1e-3 overstated C_L,max by
    /// ~8e-4; 1e-4 leaves ~1e-4, below the time error at the report's steps.
    /// `cl_max_last_change` shows it.
    pub periodic_tol: f64,
    pub solver: String,
    /// How Newton renews its Jacobian in the time steps (default: chord steps while ‖R‖
    /// contracts by 0.5).
    pub jacobian: JacobianUpdate,
    pub verbose: bool,
    /// The coarse mesh (`--dfg-mesh`).
    pub mesh: DfgChannelMesh,
    /// Newton starts each step from the polynomial of this degree through the last states
    /// (`TimeState::extrapolation_degree`; `--extrapolate`). Default 1, the linear one.
    pub extrapolation_degree: usize,
    /// Renew the factorisation after a time step with more chord steps than this
    /// (`NewtonSettings::chord_limit`; `--chord-limit`). Default none.
    pub chord_limit: Option<usize>,
}

impl ShedConfig {
    pub fn new(level: usize, dt: f64) -> Self {
        Self {
            level,
            dt,
            t_max: 20.0,
            periodic_tol: PERIODIC_TOL,
            solver: "faer+sc".into(),
            jacobian: DEFAULT_JACOBIAN,
            verbose: false,
            mesh: DfgChannelMesh::default(),
            extrapolation_degree: 1,
            chord_limit: None,
        }
    }
}

/// One period of C_L (between upward zero crossings) and the maxima in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Period {
    pub start: f64,
    pub length: f64,
    pub cl_max: f64,
    pub cd_max: f64,
}

/// Splits the force history into C_L periods as it comes in.
#[derive(Debug, Default)]
pub struct PeriodMonitor {
    samples: Vec<(f64, f64, f64)>,
    last_crossing: Option<(f64, usize)>,
    pub periods: Vec<Period>,
}

/// The vertex value of the parabola through three equally spaced samples (b the largest).
fn parabolic_peak(a: f64, b: f64, c: f64) -> f64 {
    let curv = a - 2.0 * b + c;
    if curv >= 0.0 {
        return b;
    }
    let s = 0.5 * (a - c) / curv;
    b - 0.25 * (a - c) * s
}

fn peak(values: &[f64]) -> f64 {
    let (i, &m) = values
        .iter()
        .enumerate()
        .max_by(|x, y| x.1.total_cmp(y.1))
        .expect("a period has samples");
    if i == 0 || i + 1 == values.len() {
        m
    } else {
        parabolic_peak(values[i - 1], m, values[i + 1])
    }
}

impl PeriodMonitor {
    /// Adds the sample (t, C_D, C_L); returns a period when one was completed.
    pub fn push(&mut self, t: f64, cd: f64, cl: f64) -> Option<Period> {
        let mut done = None;
        if let Some(&(t0, _, cl0)) = self.samples.last() {
            if cl0 < 0.0 && cl >= 0.0 {
                let crossing = t0 + (t - t0) * (-cl0) / (cl - cl0);
                let idx = self.samples.len();
                if let Some((start, first)) = self.last_crossing {
                    // the period's samples plus one on each side for the parabolas
                    let lo = first.saturating_sub(1);
                    let window: Vec<_> = self.samples[lo..]
                        .iter()
                        .copied()
                        .chain([(t, cd, cl)])
                        .collect();
                    let cls: Vec<f64> = window.iter().map(|s| s.2).collect();
                    let cds: Vec<f64> = window.iter().map(|s| s.1).collect();
                    let p = Period {
                        start,
                        length: crossing - start,
                        cl_max: peak(&cls),
                        cd_max: peak(&cds),
                    };
                    self.periods.push(p);
                    done = Some(p);
                }
                self.last_crossing = Some((crossing, idx));
            }
        }
        self.samples.push((t, cd, cl));
        done
    }

    /// The last two periods differ by at most `tol` (relative) in C_L,max, C_D,max and length.
    pub fn is_periodic(&self, tol: f64) -> bool {
        let n = self.periods.len();
        if n < 2 {
            return false;
        }
        let (a, b) = (self.periods[n - 2], self.periods[n - 1]);
        let rel = |x: f64, y: f64| ((x - y) / y).abs();
        rel(a.cl_max, b.cl_max) <= tol
            && rel(a.cd_max, b.cd_max) <= tol
            && rel(a.length, b.length) <= tol
    }
}

/// Values of one level.
#[derive(Debug, Clone)]
pub struct ShedValues {
    pub ndof: usize,
    pub cd_max: f64,
    pub cl_max: f64,
    pub strouhal: f64,
    pub periodic: bool,
    pub periods: usize,
    /// Relative change of C_L,max over the last period (last − previous)/last: the part of
    /// the approach to the limit cycle not yet seen is of the same size.
    pub cl_max_last_change: f64,
    pub t_end: f64,
    pub steps: usize,
    pub newton_iters: usize,
    pub factorisations: usize,
    /// Krylov iterations in all (`JacobianUpdate::Krylov`).
    pub linear_iterations: usize,
    pub wall_s: f64,
    pub steady_s: f64,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    pub force_s: f64,
    /// (t, C_D, C_L) at the middle of each step.
    pub series: Vec<(f64, f64, f64)>,
}

/// The progress units of one time step at `level` (its cost grows as 4^level).
fn step_units(level: usize) -> u64 {
    1u64 << (2 * level)
}

pub fn solve_level(cfg: &ShedConfig) -> Result<ShedValues, HarnessError> {
    solve_level_with(cfg, &Progress::hidden())
}

/// [`solve_level`], telling `progress` the simulated time and the periods after every step.
pub fn solve_level_with(cfg: &ShedConfig, progress: &Progress) -> Result<ShedValues, HarnessError> {
    let wall = Instant::now();
    let mesh = cfg
        .mesh
        .build()
        .map_err(|e| HarnessError::Other(format!("DFG coarse mesh: {e}")))?
        .refined(cfg.level);
    let jacobian = cfg.jacobian;
    // ‖R‖ ≤ 1e-8: the forces are entries of the residual (C = 20 F), so this moves C_D and
    // C_L by ~1e-7, and the velocity by ~ k/h² · 1e-8; stricter only costs solves
    let newton = NewtonSettings {
        verbose: cfg.verbose,
        abs_tol: 1e-8,
        rel_tol: 1e-12,
        jacobian,
        chord_limit: cfg.chord_limit,
        ..NewtonSettings::default()
    };
    // the steady Re = 100 flow as initial state

    let steady = SteadyFlow {
        nu: NU,
        convection: true,
        viscous: ViscousForm::Gradient,
        forcing: None,
        boundary: vec![
            ("inflow", VelocityBc::Dirichlet(&inflow)),
            ("wall", VelocityBc::Dirichlet(&no_slip)),
            ("cylinder", VelocityBc::Dirichlet(&no_slip)),
            ("outflow", VelocityBc::DoNothing),
        ],
        time: 0.0,
        quadrature: 3,
        newton: NewtonSettings {
            jacobian: STEADY_JACOBIAN,
            ..newton.clone()
        },
    };
    let (disc, mut x0) = steady.discretise(&mesh)?;
    let mut lu = make_solver(&cfg.solver, &disc.assembler.dofs)?;
    // Newton from rest does not converge at Re = 100: continuation in ν (Re 10, 30, 100)
    for nu in [1e-2, 3e-3, NU] {
        SteadyFlow {
            nu,
            boundary: steady
                .boundary
                .iter()
                .map(|(n, bc)| {
                    (
                        *n,
                        match bc {
                            VelocityBc::Dirichlet(g) => VelocityBc::Dirichlet(*g),
                            VelocityBc::DoNothing => VelocityBc::DoNothing,
                        },
                    )
                })
                .collect(),
            newton: steady.newton.clone(),
            ..steady
        }
        .solve_on(&disc, &mut x0, lu.as_mut())?;
    }
    let steady_s = wall.elapsed().as_secs_f64();

    let flow = UnsteadyFlow {
        rho: 1.0,
        nu: NU,
        convection: true,
        viscous: ViscousForm::Gradient,
        forcing: None,
        boundary: vec![
            ("inflow", VelocityBc::Dirichlet(&inflow)),
            ("wall", VelocityBc::Dirichlet(&no_slip)),
            ("cylinder", VelocityBc::Dirichlet(&cylinder)),
            ("outflow", VelocityBc::DoNothing),
        ],
        scheme: TimeScheme::CrankNicolson,
        quadrature: 3,
        newton,
        discontinuities: Vec::new(),
    };
    let mut state = flow.start(&mesh, &|_| [0.0, 0.0], 0.0)?;
    disc.dofs()
        .copy_fields_into(&x0, state.disc.dofs(), &mut state.x);
    drop(disc);
    state.extrapolation_degree = cfg.extrapolation_degree;
    let cyl = mesh
        .boundary_part("cylinder")
        .expect("the DFG mesh has a cylinder");
    let mut monitor = PeriodMonitor::default();
    let mut series = Vec::new();
    let mut force_s = 0.0;
    let n_max = (cfg.t_max / cfg.dt).ceil() as usize;
    let mut periodic = false;
    for _ in 0..n_max {
        flow.step(&mut state, cfg.dt, lu.as_mut())?;
        let t = Instant::now();
        // the solver's force of the step: its own residual, at tⁿ + θk
        let (t_mid, f) = flow.force(&state, cyl).expect("a step was taken");
        force_s += t.elapsed().as_secs_f64();
        let [cd, cl] = force_coefficients(f, 1.0, U_MEAN, DIAMETER);
        series.push((t_mid, cd, cl));
        progress.inc(step_units(cfg.level));
        progress.set_message(format!(
            "level {}, Δt = {}: t = {:.3}, {} periods",
            cfg.level,
            cfg.dt,
            state.t,
            monitor.periods.len()
        ));
        if t_mid > T_KICK {
            if let Some(p) = monitor.push(t_mid, cd, cl) {
                if cfg.verbose {
                    eprintln!(
                        "dfg-2d2 level {} t = {:.3}: period {:.5}, C_L,max {:.5}, C_D,max {:.5}",
                        cfg.level, t_mid, p.length, p.cl_max, p.cd_max
                    );
                }
                if monitor.is_periodic(cfg.periodic_tol) {
                    periodic = true;
                    break;
                }
            }
        }
    }
    let last = monitor.periods.last().copied().ok_or_else(|| {
        HarnessError::Failed(format!(
            "dfg-2d2 level {}: no full period of C_L by t = {:.2}",
            cfg.level, state.t
        ))
    })?;
    Ok(ShedValues {
        ndof: state.dofs().n_dofs,
        cd_max: last.cd_max,
        cl_max: last.cl_max,
        strouhal: DIAMETER / (last.length * U_MEAN),
        periodic,
        periods: monitor.periods.len(),
        cl_max_last_change: match monitor.periods.as_slice() {
            [.., a, b] => (b.cl_max - a.cl_max) / b.cl_max,
            _ => f64::NAN,
        },
        t_end: state.t,
        steps: state.steps,
        newton_iters: state.stats.newton_iterations,
        factorisations: state.jacobian.factorisations,
        linear_iterations: state.jacobian.linear_iterations,
        wall_s: wall.elapsed().as_secs_f64(),
        steady_s,
        assemble_s: state.stats.assemble_s,
        factor_s: state.stats.factor_s,
        solve_s: state.stats.solve_s,
        force_s,
        series,
    })
}

/// The judged values (see [`Dfg2d2`]'s `bounds`).
pub fn bounds(r: &SuiteResult) -> Vec<Bound> {
    let mut out = Vec::new();
    if !r.summary.contains_key("cl_max_dt0") {
        return out;
    }
    let Ok(refv) = reference("dfg-2d2.json") else {
        return out;
    };
    out.push(Bound::ceiling(
        "cl_max_dt0_rel_err_converged",
        refv["cl_max_converged"]["rel_tol"].clone(),
    ));
    for (key, published) in [("cd_max_dt0", "cd_max"), ("strouhal_dt0", "strouhal")] {
        let [lo, hi] = interval(&refv, published);
        out.push(Bound::floor(key, lo));
        out.push(Bound::ceiling(key, hi));
    }
    out
}

fn interval(refv: &serde_json::Value, key: &str) -> [f64; 2] {
    let a = &refv[key];
    [
        a[0].as_f64().unwrap_or(f64::NAN),
        a[1].as_f64().unwrap_or(f64::NAN),
    ]
}

/// Runs each level with each time step of `dts` (largest first). With two or more steps the
/// finest level's values are also extrapolated to Δt → 0 (`*_dt0` in the summary), by
/// Richardson's rule for a second-order scheme from the two smallest steps; with three the
/// observed order in Δt of C_L,max is reported too (`order_dt_cl_max`, exact for steps in a
/// constant ratio).
/// `settings` gives the solver, Newton's settings, the mesh and the verbosity; its level and
/// Δt are replaced by each run's.
pub fn run(
    levels: Levels,
    dts: &[f64],
    settings: &ShedConfig,
) -> Result<SuiteResult, HarnessError> {
    let (solver, jacobian, extrapolation_degree) = (
        settings.solver.as_str(),
        settings.jacobian,
        settings.extrapolation_degree,
    );
    let refv = reference("dfg-2d2.json")?;
    let (icd, icl, ist) = (
        interval(&refv, "cd_max"),
        interval(&refv, "cl_max"),
        interval(&refv, "strouhal"),
    );
    let inside = |v: f64, i: [f64; 2]| v >= i[0] && v <= i[1];
    let mut result = SuiteResult::new("dfg-2d2");
    let mut dts = dts.to_vec();
    dts.sort_by(|a, b| b.total_cmp(a));
    dts.dedup();
    if dts.is_empty() || dts.iter().any(|dt| !(*dt > 0.0 && dt.is_finite())) {
        return Err(HarnessError::Other(format!(
            "dfg-2d2: the time steps must be positive, got {dts:?}"
        )));
    }
    // a step costs about 4^level, a run at most ⌈t_max/Δt⌉ steps: the bar advances per step
    // (its ETA an upper bound, since a run stops once its period has settled)
    let units = |level: usize, dt: f64| {
        step_units(level) * (ShedConfig::new(level, dt).t_max / dt).ceil() as u64
    };
    let total: u64 = levels
        .iter()
        .flat_map(|l| dts.iter().map(move |dt| units(l, *dt)))
        .sum();
    let pb = Progress::new("dfg-2d2", total);
    let mut first_inside: Option<(usize, f64)> = None;
    let mut finest_series = None;
    for (level, dt) in levels
        .iter()
        .flat_map(|l| dts.iter().map(move |dt| (l, *dt)))
    {
        pb.set_message(format!("level {level}, Δt = {dt}"));
        let cfg = ShedConfig {
            level,
            dt,
            ..settings.clone()
        };
        let v = solve_level_with(&cfg, &pb)?;
        let flags = [
            inside(v.cd_max, icd),
            inside(v.cl_max, icl),
            inside(v.strouhal, ist),
        ];
        let row = ShedRow {
            level,
            ndof: v.ndof,
            dt,
            cd_max: v.cd_max,
            cl_max: v.cl_max,
            strouhal: v.strouhal,
            cd_in_interval: flags[0],
            cl_in_interval: flags[1],
            st_in_interval: flags[2],
            periodic: v.periodic,
            periods: v.periods,
            cl_max_last_change: v.cl_max_last_change,
            t_end: v.t_end,
            steps: v.steps,
            newton_iters: v.newton_iters,
            factorisations: v.factorisations,
            linear_iterations: (v.linear_iterations > 0)
                .then(|| v.linear_iterations as f64 / v.newton_iters.max(1) as f64),
            wall_s: v.wall_s,
            steady_s: v.steady_s,
            assemble_s: v.assemble_s,
            factor_s: v.factor_s,
            solve_s: v.solve_s,
            force_s: v.force_s,
        };
        if settings.verbose {
            pb.println(format!(
                "dfg-2d2 level {level}: {}",
                serde_json::Value::Object(crate::results::to_row(&row))
            ));
        }
        if flags.iter().all(|f| *f) && first_inside.is_none() {
            first_inside = Some((level, v.wall_s));
        }
        finest_series = Some((level, dt, v.series));
        result.push_row(&row);
        // the steps not taken: the run stopped early on a settled period
        pb.inc(units(level, dt).saturating_sub(step_units(level) * v.steps as u64));
    }
    pb.finish_and_clear();
    if let Some(last) = result.rows.last() {
        for k in ["cd_max", "cl_max", "strouhal"] {
            result
                .summary
                .insert(format!("{k}_finest"), last[k].clone());
        }
    }
    // Δt → 0 on the finest level from its two smallest steps: CN's error is c Δt²
    let finest: Vec<&Row> = result
        .rows
        .iter()
        .filter(|r| r["level"] == json!(levels.last))
        .collect();
    if finest.len() >= 2 {
        let n = finest.len();
        let dt_of = |i: usize| finest[i]["dt"].as_f64().unwrap_or(f64::NAN);
        let r = dt_of(n - 2) / dt_of(n - 1);
        for k in ["cd_max", "cl_max", "strouhal"] {
            let v = |i: usize| finest[i][k].as_f64().unwrap_or(f64::NAN);
            let ext = richardson_dt0(v(n - 2), v(n - 1), r);
            result.summary.insert(format!("{k}_dt0"), json!(ext));
        }
        let converged = refv["cl_max_converged"]["value"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let cl0 = result.summary["cl_max_dt0"].as_f64().unwrap_or(f64::NAN);
        result.summary.insert(
            "cl_max_dt0_rel_err_converged".into(),
            json!(((cl0 - converged) / converged).abs()),
        );
        if n >= 3 {
            let v = |i: usize| (dt_of(i), finest[i]["cl_max"].as_f64().unwrap_or(f64::NAN));
            let order = observed_order_dt([v(n - 3), v(n - 2), v(n - 1)]);
            result
                .summary
                .insert("order_dt_cl_max".into(), json!(order.unwrap_or(f64::NAN)));
        }
    }
    if let Some((level, wall)) = first_inside {
        result
            .summary
            .insert("first_level_inside_all".into(), json!(level));
        result
            .summary
            .insert("wall_s_first_level_inside_all".into(), json!(wall));
    }
    let m = &mut result.meta;
    m.insert(
        "intervals".into(),
        json!({"cd_max": icd, "cl_max": icl, "strouhal": ist}),
    );
    // an independent computation beside the published intervals (NGSolve P3/P2, measured
    // here): whether a value outside an interval is ours alone or shared by another code
    if let Some(peer) = refv.get("peer").filter(|p| p.is_object()) {
        m.insert(
            "peer".into(),
            json!({
                "label": peer["label"],
                "values": {
                    "cd_max": peer["cd_max"],
                    "cl_max": peer["cl_max"],
                    "strouhal": peer["strouhal"],
                },
            }),
        );
    }
    if let Some((level, finest_dt, s)) = finest_series {
        m.insert(
            "series".into(),
            json!({
                "level": level,
                "dt": finest_dt,
                "t": s.iter().map(|v| v.0).collect::<Vec<_>>(),
                "cd": s.iter().map(|v| v.1).collect::<Vec<_>>(),
                "cl": s.iter().map(|v| v.2).collect::<Vec<_>>(),
            }),
        );
    }
    result.set_meta(Meta {
        key_columns: vec!["level", "dt"],
        error_columns: Vec::new(),
        time_columns: vec![
            "wall_s",
            "steady_s",
            "assemble_s",
            "factor_s",
            "solve_s",
            "force_s",
        ],
        title: "DFG benchmark 2D-2 (periodic flow around a cylinder, Re = 100)".into(),
        description: format!(
            "Schäfer & Turek (1996) 2D-2 (U_max = 1.5, Ū = 1, ν = 10⁻³) on the 2D-1 mesh \
             refined L times. Crank–Nicolson, Δt = {dts:?}, Newton per step: {}, from the \
             extrapolation of degree {extrapolation_degree} through the last states. \
             Start: the steady Re = 100 solution, \
             the cylinder turning for t < {T_KICK} (ω = Ω sin(πt/{T_KICK}), Ω r = Ū) to set off \
             the shedding; the run stops when two successive C_L periods agree to {PERIODIC_TOL:e} \
             (`cl_max_last_change`: C_L,max's relative change over the last period). \
             C_D,max, C_L,max (parabola through the largest samples) and St = D/(Ū T) from \
             the last period T between upward zero crossings of C_L. Forces by the volume \
             formulation with the θ-step residual, at the middle of each step. Published \
             intervals (`references/dfg-2d2.json`): C_D,max {icd:?}, C_L,max {icl:?}, St \
             {ist:?}. `wall_s` is the whole level (mesh, steady start, stepping, forces); \
             `steady_s` the steady start within it; `assemble_s`/`factor_s`/`solve_s` the \
             stepping's Newton parts; one thread, solver `{solver}`. With several Δt the \
             summary's `*_dt0` are the finest level's values extrapolated to Δt → 0 \
             (Richardson, order 2) and the interval table shows them beside the finest row; \
             they are judged: C_L,max against the converged 0.9866 (relative 1e-3: our \
             level-3 Δt → 0 value, the NGSolve peer and FeatFlow's finest Q2/P1 run agree on \
             it, while the 1996 interval is the participants' spread), C_D,max and St inside \
             their intervals.",
            match settings.chord_limit {
                Some(limit) => format!(
                    "{}, renewed after a step of more than {limit} chord steps",
                    jacobian.describe()
                ),
                None => jacobian.describe(),
            }
        ),
        ..Meta::default()
    });
    result.set_bounds(bounds(&result));
    Ok(result)
}

/// One level and time step.
#[derive(Debug, Clone, Serialize)]
pub struct ShedRow {
    pub level: usize,
    pub ndof: usize,
    pub dt: f64,
    pub cd_max: f64,
    pub cl_max: f64,
    pub strouhal: f64,
    /// Inside the published intervals.
    pub cd_in_interval: bool,
    pub cl_in_interval: bool,
    pub st_in_interval: bool,
    /// Whether two successive periods agreed before `t_max`.
    pub periodic: bool,
    pub periods: usize,
    pub cl_max_last_change: f64,
    pub t_end: f64,
    pub steps: usize,
    pub newton_iters: usize,
    pub factorisations: usize,
    /// With Krylov acceleration: FGMRES iterations, mean per Newton step (absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_iterations: Option<f64>,
    pub wall_s: f64,
    pub steady_s: f64,
    pub assemble_s: f64,
    pub factor_s: f64,
    pub solve_s: f64,
    pub force_s: f64,
}

/// C_D and C_L against t from `meta.series = {level, dt, t: [..], cd: [..], cl: [..]}`
/// (every step; Δt from the samples' spacing where `dt` is not stored), with the published
/// intervals of C_D,max and C_L,max (`meta.intervals`) as bands and the converged C_L,max
/// this suite judges by (`references/dfg-2d2.json`) as a dashed line.
pub fn force_history_svg(result: &SuiteResult) -> Option<String> {
    let s = result.meta.get("series")?;
    let (t, cd, cl) = (f64_array(&s["t"]), f64_array(&s["cd"]), f64_array(&s["cl"]));
    let dt = s["dt"].as_f64().or_else(|| {
        // the samples are at the middle of each step, one per step
        (t.len() > 1).then(|| (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64)
    });
    let band = |k: &str, name: &str| -> Vec<(f64, f64, String)> {
        let iv = result.meta.get("intervals").and_then(|i| i.get(k));
        match iv.and_then(|v| Some((v[0].as_f64()?, v[1].as_f64()?))) {
            Some((a, b)) => vec![(a, b, format!("{name} interval [{a}, {b}] (1996)"))],
            None => Vec::new(),
        }
    };
    let top = lines::PanelMarks {
        bands: band("cd_max", "C_D,max"),
        values: Vec::new(),
    };
    let converged = reference("dfg-2d2.json")
        .ok()
        .and_then(|r| r["cl_max_converged"]["value"].as_f64());
    let bottom = lines::PanelMarks {
        bands: band("cl_max", "C_L,max"),
        values: converged
            .map(|v| (v, format!("C_L,max converged {v} (judged)")))
            .into_iter()
            .collect(),
    };
    let dt_text = dt.map_or(String::new(), |d| {
        let t = crate::format::sig(d, 3);
        let t = if t.contains('.') && !t.contains('e') {
            t.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            t
        };
        format!(", Δt = {t}")
    });
    lines::two_histories_svg(
        &t,
        ("C_D", &cd, &top),
        ("C_L", &cl, &bottom),
        &format!(
            "level {}{dt_text}, every step: {} samples",
            s["level"].as_u64().unwrap_or(0),
            t.len()
        ),
    )
}

/// Suite `dfg-2d2`.
pub struct Dfg2d2;

impl Suite for Dfg2d2 {
    fn name(&self) -> &'static str {
        "dfg-2d2"
    }
    fn description(&self) -> &'static str {
        "DFG benchmark 2D-2 (Re = 100, periodic): C_D,max, C_L,max, St against the published intervals"
    }
    /// Nightly: level 2 at [`REPORT_DTS`] (the order in Δt and the Δt → 0 values, about 8
    /// minutes; levels 3–4 are `verify dfg-2d2 --levels 3..4`); quick: level 1 at the
    /// default step.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let (level, dts) = if plan.is_quick() {
            (1, vec![DEFAULT_DT])
        } else {
            (2, REPORT_DTS.to_vec())
        };
        vec![SuiteOptions {
            dts,
            ..SuiteOptions::on(
                Levels {
                    first: level,
                    last: level,
                },
                plan,
            )
        }]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        let levels = o.levels.unwrap_or(Levels { first: 2, last: 2 });
        let jacobian = o.jacobian_update(DEFAULT_JACOBIAN);
        let dts = if o.dts.is_empty() {
            vec![DEFAULT_DT]
        } else {
            o.dts.clone()
        };
        let settings = ShedConfig {
            solver: o.solver.clone(),
            jacobian,
            verbose: o.verbose,
            mesh: o.dfg_mesh.clone().unwrap_or_default(),
            extrapolation_degree: o.extrapolation_degree.unwrap_or(1),
            chord_limit: o.chord_limit,
            ..ShedConfig::new(levels.first, DEFAULT_DT)
        };
        run(levels, &dts, &settings)
    }
    /// Judged where the finest level has a Δt → 0 value (several Δt): C_L,max against the
    /// converged 0.9866 (relative 1e-3; the 1996 interval lies above what our runs, an
    /// independent NGSolve computation and FeatFlow's finest run converge to), C_D,max and St
    /// inside their published intervals. A single Δt judges nothing.
    fn bounds(&self, r: &SuiteResult) -> Vec<Bound> {
        bounds(r)
    }
    fn plots(&self, r: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
        let mut out = crate::plots::loglog::convergence_plots(r, dir, stem)?;
        save(
            dir,
            format!("{stem}-forces.svg"),
            force_history_svg(r),
            format!("{}: C_D and C_L against time", r.title()),
            &mut out,
        )?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cl_max_is_judged_against_the_converged_value_and_cd_st_by_their_intervals() {
        let judged = |cl0: f64, cd0: f64, st0: f64| {
            let mut r = SuiteResult::new("dfg-2d2");
            for (k, v) in [
                ("cl_max_dt0", cl0),
                ("cd_max_dt0", cd0),
                ("strouhal_dt0", st0),
            ] {
                r.summary.insert(k.into(), json!(v));
            }
            r.summary.insert(
                "cl_max_dt0_rel_err_converged".into(),
                json!(((cl0 - 0.9866) / 0.9866).abs()),
            );
            r.set_bounds(bounds(&r));
            crate::results::failed_floors(&r)
        };
        // our level-2/3 Δt → 0 values: inside, although C_L,max is below [0.99, 1.01]
        assert!(judged(0.98612, 3.2212, 0.3017).is_empty());
        assert_eq!(judged(0.9866 * (1.0 + 2e-3), 3.2212, 0.3017).len(), 1);
        assert_eq!(judged(0.98612, 3.21, 0.3017).len(), 1);
        assert_eq!(judged(0.98612, 3.2212, 0.306).len(), 1);
        // one Δt only: nothing to judge
        assert!(bounds(&SuiteResult::new("dfg-2d2")).is_empty());
    }

    #[test]
    fn parabola_recovers_the_peak_of_a_quadratic() {
        // y = 3 − (t − 0.3)² sampled at 0, 0.5, 1 (step 0.5): peak 3 at 0.3
        let f = |t: f64| 3.0 - (t - 0.3) * (t - 0.3);
        assert!((parabolic_peak(f(0.0), f(0.5), f(1.0)) - 3.0).abs() < 1e-12);
    }

    #[test]
    fn monitor_finds_the_period_and_amplitude_of_a_sine() {
        let (period, dt) = (0.33, 0.01);
        let mut m = PeriodMonitor::default();
        let mut t: f64 = 0.013;
        while t < 3.0 {
            let w = 2.0 * std::f64::consts::PI / period;
            m.push(t, 3.2 + 0.1 * (2.0 * w * t).cos(), (w * t).sin());
            t += dt;
        }
        assert!(m.periods.len() >= 7, "{}", m.periods.len());
        let p = m.periods.last().unwrap();
        assert!((p.length - period).abs() < 1e-4, "{p:?}");
        assert!((p.cl_max - 1.0).abs() < 1e-3, "{p:?}");
        assert!((p.cd_max - 3.3).abs() < 1e-3, "{p:?}");
        assert!(m.is_periodic(1e-3));
    }
}
