//! Suite `scaling`: the cost of a Newton step against the problem size, per linear solver.
//!
//! Three problems, each on a range of levels of its mesh family:
//!
//! * `mms-stokes`: the manufactured Stokes problem of `mms-stokes` (ν = 1, uniform unit
//!   square), levels 3..9;
//! * `mms-ns`: the manufactured Navier–Stokes problem of `mms-ns` (ν = 0.01, reached by the
//!   continuation ν = 1 → 0.1 → 0.01), levels 3..8;
//! * `cylinder-shear`: the first Crank–Nicolson step (Δt = 0.1) of the cylinder-shear scene
//!   (SPEC §4, thesis formulation: u, p, B in one Newton system), exact Newton, levels 3..8;
//!
//! each with faer's LU (`faer+sc`), UMFPACK (`umfpack+sc`, when built with the feature) and
//! the problem's multigrid ([`Problem::multigrid`]: FGMRES preconditioned by one Vanka cycle,
//! to the relative residual [`SCALING_RELATIVE_RESIDUAL`]). Every (problem, solver, level)
//! cell runs in a child process of the current executable (`eulerfsi scaling-cell`), so
//! that its peak resident set (VmHWM of
//! `/proc/self/status`, read by the child at its end) is the cell's own; a fresh linear
//! solver per cell, so the first Newton step pays the ordering or the multigrid set-up.
//!
//! Columns: `step_s` = (assembly + factorisation/set-up + solves) / Newton steps, from
//! Newton's own timers; `s_per_unknown` = `step_s` / `ndof`; `linear_iterations` = the
//! solver's iterations per Newton step (0 for a direct solver); `peak_rss_mib`.
//!
//! Before a cell runs, its peak memory is estimated from the previous level of the same
//! problem and solver (×[`DIRECT_GROWTH`] per level for LU, ×[`MG_GROWTH`] for multigrid);
//! a cell whose estimate exceeds the budget ([`MEMORY_BUDGET_GIB`], or the memory available
//! when that is less) is skipped, and the summary says so (`skipped`). Its time is estimated
//! the same way (×[`DIRECT_TIME_GROWTH`], ×[`MG_TIME_GROWTH`]) and a cell estimated beyond
//! [`CELL_TIME_BUDGET_S`] is skipped too, so that one slow solver does not hold the nightly
//! report for an hour.
//!
//! The summary also has the one-thread and two-thread times of one Jacobian assembly and
//! of one fresh factorisation (`faer`, numeric phase) of the Stokes problem at level
//! min(6, finest), measured in this process, and the fitted log–log slope of `step_s`
//! against `ndof` per problem and solver (1: O(N) work).

use std::io;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

use eulerfsi::fem::element::PressureBasis;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::newton::JacobianUpdate;
use eulerfsi::time::stepper::SolveStats;
use serde::{Deserialize, Serialize};
use serde_json::json;

use super::mms::{self, FlowKind};
use super::suite::{ReportPlan, Suite, SuiteOptions};
use crate::common::{make_solver, median, HarnessError, Levels};
use crate::plots::{save, PlotFile};
use crate::progress::Progress;
use crate::results::{num, Bound, Meta, SuiteResult};
use crate::setups::cylinder_shear::{CylinderShear, CylinderShearConfig};
use crate::setups::unit_square::MeshKind;

/// The suite's name, also the `suite` of the result.
pub const NAME: &str = "scaling";

/// Peak memory a cell may reach (the bound for the level-9 Stokes solve).
pub const MEMORY_BUDGET_GIB: f64 = 24.0;

/// The relative residual ‖J δ + R‖/‖R‖ every Newton step's iterative solve is asked for, so
/// that the iteration counts are those of one linear problem solved to a fixed accuracy
/// (Newton's own forcing term, [`eulerfsi::newton::Forcing::EisenstatWalker`], would make
/// them depend on how far each step is from convergence).
pub const SCALING_RELATIVE_RESIDUAL: f64 = 1e-8;

/// Peak memory growth per level assumed for a direct LU: nested-dissection fill grows as
/// N log N in 2D (George 1973), a little more than ×4 per level; measured on this machine
/// from level 5 to 6 with `faer+sc`: ×4.7 (Stokes), ×5.1 (cylinder-shear); with margin.
pub const DIRECT_GROWTH: f64 = 5.5;

/// Peak memory growth per level assumed for the multigrid: O(N), ×4 per level (measured
/// from level 5 to 6: ×3.5), with margin.
pub const MG_GROWTH: f64 = 4.5;

/// Wall time (assembly + factorisation + solves) a cell may be estimated to take.
pub const CELL_TIME_BUDGET_S: f64 = 600.0;

/// Time growth per level assumed for a direct LU: nested-dissection work grows as N^1.5
/// in 2D (George 1973), ×8 per level, and more once the factors leave the caches. Measured
/// on this machine (Stokes, one Newton step): `faer+sc` level 7 → 8 ×9.1 and ×14.2 in two
/// runs, `umfpack+sc` level 6 → 7 ×10.7 and ×13.2, level 7 → 8 ×21 (831 s). The upper end,
/// so that a cell estimated within the budget does not overrun it by much.
pub const DIRECT_TIME_GROWTH: f64 = 20.0;

/// Time growth per level assumed for the multigrid: O(N), ×4 per level; measured from
/// level 7 to 8 on Navier–Stokes ×4.6 (`mg`), with margin.
pub const MG_TIME_GROWTH: f64 = 5.0;

/// The problems of the suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Problem {
    Stokes,
    NavierStokes,
    CylinderShear,
}

impl Problem {
    pub const ALL: [Problem; 3] = [
        Problem::Stokes,
        Problem::NavierStokes,
        Problem::CylinderShear,
    ];

    /// The name in the rows' `suite` column: the suite (or scene) the problem comes from.
    pub fn name(self) -> &'static str {
        match self {
            Problem::Stokes => "mms-stokes",
            Problem::NavierStokes => "mms-ns",
            Problem::CylinderShear => "cylinder-shear",
        }
    }

    pub fn from_name(s: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == s)
    }

    /// The multigrid variant `--solver all` runs on this problem
    /// ([`eulerfsi::linsolve::multigrid::NAMES`]), the one each problem's measurements chose:
    /// Stokes `mg-w1` (a W(1,1)-cycle: the fewest µs per unknown at levels 5–8 and the one
    /// measured against NGSolve), Navier–Stokes `mg` (V(2,2)), cylinder-shear `mg-elastic`
    /// (W(2,2) damped by 0.6, coarsest 1024 cells: the one variant that solves the step at
    /// level 7; `mg` fails there).
    pub fn multigrid(self) -> &'static str {
        match self {
            Problem::Stokes => "mg-w1",
            Problem::NavierStokes => "mg",
            Problem::CylinderShear => "mg-elastic",
        }
    }

    /// The nightly levels (the ranges).
    pub fn levels(self) -> Levels {
        match self {
            Problem::Stokes => Levels { first: 3, last: 9 },
            Problem::NavierStokes | Problem::CylinderShear => Levels { first: 3, last: 8 },
        }
    }
}

/// The linear solvers of a run on `problem`: `all` (the report's) is faer, UMFPACK when
/// built, and the problem's multigrid ([`Problem::multigrid`]); otherwise the same
/// comma-separated list for every problem.
pub fn solvers(spec: &str, problem: Problem) -> Vec<String> {
    if spec.trim() == "all" {
        let mut v = vec!["faer+sc".to_string()];
        if cfg!(feature = "umfpack") {
            v.push("umfpack+sc".into());
        }
        v.push(problem.multigrid().into());
        v
    } else {
        spec.split(',').map(|s| s.trim().to_string()).collect()
    }
}

fn is_multigrid(solver: &str) -> bool {
    eulerfsi::linsolve::multigrid::NAMES.contains(&solver)
}

/// What one cell measured.
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
pub struct CellOutcome {
    pub ndof: usize,
    pub newton_steps: usize,
    /// The solver's own iterations, summed over the Newton steps.
    pub linear_iterations: usize,
    /// Assembly + factorisation + solves over all Newton steps.
    pub newton_s: f64,
    /// VmHWM of this process at the end of the cell (None where /proc is not there).
    pub peak_rss_mib: Option<f64>,
}

/// One row; the column names are the contract, exactly these.
#[derive(Debug, Clone, Serialize)]
pub struct ScalingRow {
    /// The problem (`mms-stokes`, `mms-ns`, `cylinder-shear`).
    pub suite: &'static str,
    pub solver: String,
    pub level: usize,
    pub ndof: usize,
    /// Mean per Newton step.
    pub linear_iterations: f64,
    /// Wall time per Newton step.
    pub step_s: f64,
    pub s_per_unknown: f64,
    pub peak_rss_mib: Option<f64>,
}

/// The peak resident set of this process so far (VmHWM), in MiB.
pub fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// CPU time of this process so far, summed over its threads (the first field of
/// `/proc/self/task/*/schedstat`, nanoseconds): with the wall time of a phase it shows
/// how many threads were busy in it.
fn process_cpu_s() -> f64 {
    let Ok(tasks) = std::fs::read_dir("/proc/self/task") else {
        return f64::NAN;
    };
    tasks
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("schedstat")).ok())
        .filter_map(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .sum::<f64>()
        * 1e-9
}

/// Memory the system can still give (MemAvailable), in MiB.
fn available_mib() -> Option<f64> {
    let info = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = info.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

/// Runs one cell in this process.
pub fn run_cell(problem: Problem, solver: &str, level: usize) -> Result<CellOutcome, HarnessError> {
    let mut total = SolveStats::default();
    let ndof = match problem {
        Problem::Stokes | Problem::NavierStokes => {
            let kind = if problem == Problem::Stokes {
                FlowKind::Stokes
            } else {
                FlowKind::NavierStokes
            };
            let mesh = MeshKind::Uniform.mesh(level);
            // every Newton step's multigrid solve to the measure, a relative
            // residual of 1e-8 (Stokes, linear, takes one step to Newton's tolerance)
            let sol = mms::solve_forced(
                kind,
                &mesh,
                PressureBasis::NonParametric,
                eulerfsi::flow::navier_stokes::GAUSS_POINTS,
                solver,
                false,
                eulerfsi::newton::Forcing::Fixed(SCALING_RELATIVE_RESIDUAL),
            )?;
            total.add(&sol.newton);
            sol.dofs().n_dofs
        }
        Problem::CylinderShear => {
            let scene = CylinderShear::new(&CylinderShearConfig {
                level,
                solver: solver.into(),
                jacobian_reuse: 0.0,
                ..CylinderShearConfig::default()
            })?;
            let mut problem = scene.problem();
            problem.newton.jacobian = JacobianUpdate::EveryStep;
            problem.newton.forcing = eulerfsi::newton::Forcing::Fixed(SCALING_RELATIVE_RESIDUAL);
            let mut state = problem.start(&scene.mesh, 0.0)?;
            let mut lu = make_solver(solver, state.dofs())?;
            for r in scene.step(&problem, &mut state, lu.as_mut())? {
                total.add(&r);
            }
            state.dofs().n_dofs
        }
    };
    Ok(CellOutcome {
        ndof,
        newton_steps: total.newton_iterations,
        linear_iterations: total.linear_iterations,
        newton_s: total.assemble_s + total.factor_s + total.solve_s,
        peak_rss_mib: peak_rss_mib(),
    })
}

/// `eulerfsi scaling-cell`: one cell, its outcome as one JSON line on stdout.
pub fn cell_command(problem: &str, solver: &str, level: usize) -> Result<String, HarnessError> {
    let p = Problem::from_name(problem).ok_or_else(|| {
        HarnessError::Other(format!(
            "scaling-cell --problem: unknown `{problem}`; allowed: mms-stokes, mms-ns, cylinder-shear"
        ))
    })?;
    let outcome = run_cell(p, solver, level)?;
    Ok(serde_json::to_string(&outcome).expect("serialisable"))
}

/// Whether cells can run in child processes: the current executable must be the
/// `eulerfsi` binary (a test binary cannot run `scaling-cell`).
fn child_executable() -> Option<std::path::PathBuf> {
    let exe = std::env::current_exe().ok()?;
    (exe.file_stem()? == "eulerfsi").then_some(exe)
}

/// Runs one cell in a child process (or here, without peak RSS, when the current
/// executable is not `eulerfsi`).
fn run_cell_isolated(
    problem: Problem,
    solver: &str,
    level: usize,
) -> Result<CellOutcome, HarnessError> {
    let Some(exe) = child_executable() else {
        let mut o = run_cell(problem, solver, level)?;
        // this process' peak is not the cell's
        o.peak_rss_mib = None;
        return Ok(o);
    };
    let out = Command::new(exe)
        .args([
            "--threads",
            &eulerfsi::threads::count().to_string(),
            "scaling-cell",
            "--problem",
            problem.name(),
            "--solver",
            solver,
            "--level",
            &level.to_string(),
        ])
        .stdin(Stdio::null())
        .output()
        .map_err(|e| HarnessError::Other(format!("scaling: cannot start a cell: {e}")))?;
    let text = String::from_utf8_lossy(&out.stdout);
    let errors = String::from_utf8_lossy(&out.stderr);
    // the child's messages, after it: it shows no progress of its own
    eprint!("{errors}");
    if !out.status.success() {
        // its first line is the error itself, which the summary's `skipped` names; a child
        // killed from outside (out of memory) says nothing
        let why = errors
            .lines()
            .find(|l| !l.trim().is_empty())
            .map_or("no message (killed?)", |l| l.trim_start_matches("error: "));
        return Err(HarnessError::Other(format!(
            "the child process ended with {}: {why}",
            out.status
        )));
    }
    let line = text.lines().last().unwrap_or("");
    serde_json::from_str(line).map_err(|e| {
        HarnessError::Other(format!(
            "scaling cell {} {solver} level {level}: unreadable output `{line}`: {e}",
            problem.name()
        ))
    })
}

/// One-thread and two-thread times of the Stokes problem at `level`: one Jacobian
/// assembly and one fresh numeric factorisation (faer), medians of `repeats`.
#[derive(Debug, Clone, Serialize)]
pub struct ThreadTimes {
    pub level: usize,
    pub assemble_1t_s: f64,
    pub assemble_2t_s: f64,
    pub factor_1t_s: f64,
    pub factor_2t_s: f64,
    /// CPU time over wall time of the two-thread phases (2: both threads busy throughout;
    /// below on a machine whose cores other processes share).
    pub assemble_2t_cpu_per_wall: f64,
    pub factor_2t_cpu_per_wall: f64,
}

/// Measures [`ThreadTimes`] in this process, alternating one and two threads; the thread
/// count of the process is restored after.
pub fn thread_times(level: usize, repeats: usize) -> Result<ThreadTimes, HarnessError> {
    let before = eulerfsi::threads::count();
    let mesh = MeshKind::Uniform.mesh(level);
    let sol = mms::solve(
        FlowKind::Stokes,
        &mesh,
        PressureBasis::NonParametric,
        eulerfsi::flow::navier_stokes::GAUSS_POINTS,
        "faer",
        false,
    )?;
    let f = super::manufactured::forcing(1.0, false);
    let kernel = eulerfsi::flow::navier_stokes::NavierStokes::steady(
        1.0,
        false,
        ViscousForm::Gradient,
        Some(&f),
    );
    let asm = &sol.disc.assembler;
    let mut jac = asm.new_matrix();
    let mut r = vec![0.0; asm.n_dofs()];
    let (mut a, mut fa) = ([Vec::new(), Vec::new()], [Vec::new(), Vec::new()]);
    let mut cpu_ratio = [Vec::new(), Vec::new()];
    let outcome = (|| -> Result<(), HarnessError> {
        // rayon starts its pool's threads at the first parallel call: not timed
        eulerfsi::threads::set(2).map_err(|e| HarnessError::Other(e.to_string()))?;
        asm.residual_and_jacobian(&kernel, &sol.x, &mut r, &mut jac);
        for _ in 0..repeats.max(1) {
            for (k, threads) in [1usize, 2].into_iter().enumerate() {
                eulerfsi::threads::set(threads).map_err(|e| HarnessError::Other(e.to_string()))?;
                let (s, cpu) = (Instant::now(), process_cpu_s());
                asm.residual_and_jacobian(&kernel, &sol.x, &mut r, &mut jac);
                let wall = s.elapsed().as_secs_f64();
                a[k].push(wall);
                if k == 1 {
                    cpu_ratio[0].push((process_cpu_s() - cpu) / wall);
                }
                // a fresh solver per repeat: it reads the thread count when built; the
                // symbolic phase (ordering) is serial and not timed here
                let mut lu = make_solver("faer", &asm.dofs)?;
                let cpu = process_cpu_s();
                lu.factor(&jac)?;
                let t = lu.timings();
                fa[k].push(t.numeric_s);
                if k == 1 {
                    // the factor call's CPU time over its wall time (symbolic included)
                    let wall = t.symbolic_s + t.numeric_s;
                    cpu_ratio[1].push((process_cpu_s() - cpu) / wall);
                }
            }
        }
        Ok(())
    })();
    eulerfsi::threads::set(before).map_err(|e| HarnessError::Other(e.to_string()))?;
    outcome?;
    Ok(ThreadTimes {
        level,
        assemble_1t_s: median(&a[0]),
        assemble_2t_s: median(&a[1]),
        factor_1t_s: median(&fa[0]),
        factor_2t_s: median(&fa[1]),
        assemble_2t_cpu_per_wall: median(&cpu_ratio[0]),
        factor_2t_cpu_per_wall: median(&cpu_ratio[1]),
    })
}

/// The least-squares slope of log `step_s` against log `ndof`.
fn loglog_slope(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> = points
        .iter()
        .filter(|p| p.0 > 0.0 && p.1 > 0.0)
        .map(|p| (p.0.ln(), p.1.ln()))
        .collect();
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The run: every problem on `levels` (clipped to the problem's range), every solver.
pub fn run(o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
    let solver_lists: Vec<Vec<String>> = Problem::ALL
        .iter()
        .map(|&p| solvers(&o.solver, p))
        .collect();
    let mut every_solver: Vec<String> = Vec::new();
    for s in solver_lists.iter().flatten() {
        if !every_solver.contains(s) {
            every_solver.push(s.clone());
        }
    }
    for s in &every_solver {
        if !is_multigrid(s) {
            // a bad name is reported before anything runs
            let d = eulerfsi::fem::dofmap::DofMap::new(
                &MeshKind::Uniform.mesh(1),
                &eulerfsi::fem::dofmap::FieldSet::flow(),
            );
            make_solver(s, &d)?;
        }
    }
    let budget_mib = (MEMORY_BUDGET_GIB * 1024.0).min(available_mib().unwrap_or(f64::INFINITY));
    let mut cells = Vec::new();
    for (p, solver_list) in Problem::ALL.into_iter().zip(&solver_lists) {
        let range = p.levels();
        let levels = o.levels.unwrap_or(range);
        let (first, last) = (levels.first.max(range.first), levels.last.min(range.last));
        for s in solver_list {
            cells.push((p, s.clone(), first, last));
        }
    }
    let units: u64 = cells
        .iter()
        .flat_map(|(_, _, a, b)| (*a..=*b).map(|l| 1u64 << (2 * l)))
        .sum();
    let pb = Progress::new(NAME, units.max(1));
    let mut result = SuiteResult::new(NAME);
    let mut skipped: Vec<String> = Vec::new();
    for (p, solver, first, last) in &cells {
        let mut previous: Option<f64> = None;
        let mut previous_s: Option<f64> = None;
        let mut stopped = false;
        for level in *first..=*last {
            pb.set_message(format!("{} {solver} level {level}", p.name()));
            let (growth, time_growth) = if is_multigrid(solver) {
                (MG_GROWTH, MG_TIME_GROWTH)
            } else {
                (DIRECT_GROWTH, DIRECT_TIME_GROWTH)
            };
            if stopped {
                skipped.push(format!(
                    "{} {solver} level {level}: not run (a coarser level was skipped or failed)",
                    p.name()
                ));
                continue;
            }
            // the level below's peak memory and time, grown by a level's factor, against
            // their budgets: the first one exceeded skips this level and the finer ones
            let memory = previous
                .map(|prev| (prev * growth, prev))
                .filter(|&(estimate, _)| estimate > budget_mib)
                .map(|(estimate, prev)| {
                    format!(
                        "estimated peak {:.1} GiB (level {}'s {:.1} GiB × {growth}) exceeds the \
                         budget of {:.1} GiB",
                        estimate / 1024.0,
                        level - 1,
                        prev / 1024.0,
                        budget_mib / 1024.0
                    )
                });
            let time = previous_s
                .map(|prev| (prev * time_growth, prev))
                .filter(|&(estimate, _)| estimate > CELL_TIME_BUDGET_S)
                .map(|(estimate, prev)| {
                    format!(
                        "estimated {estimate:.0} s (level {}'s {prev:.1} s × {time_growth}) \
                         exceeds the budget of {CELL_TIME_BUDGET_S} s per cell",
                        level - 1
                    )
                });
            if let Some(why) = memory.or(time) {
                skipped.push(format!(
                    "{} {solver} level {level}: skipped, {why}",
                    p.name()
                ));
                stopped = true;
                continue;
            }
            let cell = match run_cell_isolated(*p, solver, level) {
                Ok(c) => c,
                Err(e) => {
                    skipped.push(format!("{} {solver} level {level}: failed: {e}", p.name()));
                    stopped = true;
                    continue;
                }
            };
            previous = cell.peak_rss_mib;
            previous_s = Some(cell.newton_s);
            let steps = cell.newton_steps.max(1) as f64;
            let step_s = cell.newton_s / steps;
            let row = ScalingRow {
                suite: p.name(),
                solver: solver.clone(),
                level,
                ndof: cell.ndof,
                linear_iterations: cell.linear_iterations as f64 / steps,
                step_s,
                s_per_unknown: step_s / cell.ndof as f64,
                peak_rss_mib: cell.peak_rss_mib,
            };
            if o.verbose {
                pb.println(format!(
                    "{} {solver} L{level}: ndof {} step {:.3e} s ({:.2e} s/unknown), {:.1} its/step, peak {} MiB",
                    p.name(),
                    row.ndof,
                    row.step_s,
                    row.s_per_unknown,
                    row.linear_iterations,
                    row.peak_rss_mib.map_or("?".into(), |m| format!("{m:.0}"))
                ));
            }
            result.push_row(&row);
            pb.inc(1 << (2 * level));
        }
    }
    pb.finish_and_clear();

    // the slopes, and the multigrid's spread of iterations, per problem
    for (p, solver_list) in Problem::ALL.into_iter().zip(&solver_lists) {
        for s in solver_list {
            let rows: Vec<_> = result
                .rows
                .iter()
                .filter(|r| r["suite"] == p.name() && r["solver"] == s.as_str())
                .collect();
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter_map(|r| Some((num(r, "ndof")?, num(r, "step_s")?)))
                .collect();
            if let Some(slope) = loglog_slope(&pts) {
                result
                    .summary
                    .insert(format!("slope_{}_{s}", p.name()), json!(slope));
            }
            // over the levels with a coarse grid: a mesh of no more cells than the variant's
            // coarsest level is the coarse LU alone, FGMRES preconditioned by the exact
            // inverse, which takes exactly one iteration per solve (levels 3–4 of `mg`,
            // 3–5 of `mg-elastic`) and says nothing about level independence
            let its: Vec<f64> = rows
                .iter()
                .filter_map(|r| num(r, "linear_iterations"))
                .filter(|&i| i != 1.0)
                .collect();
            if is_multigrid(s) && !its.is_empty() {
                let (lo, hi) = its
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    });
                result
                    .summary
                    .insert(format!("iterations_range_{}_{s}", p.name()), json!(hi - lo));
            }
        }
    }
    let finest = o.levels.map_or(6, |l| l.last).clamp(3, 6);
    let t = thread_times(finest, o.repeats)?;
    let s = &mut result.summary;
    s.insert("threads_level".into(), json!(t.level));
    s.insert("assemble_1t_s".into(), json!(t.assemble_1t_s));
    s.insert("assemble_2t_s".into(), json!(t.assemble_2t_s));
    s.insert(
        "assemble_speedup_2t".into(),
        json!(t.assemble_1t_s / t.assemble_2t_s),
    );
    s.insert("factor_1t_s".into(), json!(t.factor_1t_s));
    s.insert("factor_2t_s".into(), json!(t.factor_2t_s));
    s.insert(
        "factor_speedup_2t".into(),
        json!(t.factor_1t_s / t.factor_2t_s),
    );
    s.insert(
        "assemble_2t_cpu_per_wall".into(),
        json!(t.assemble_2t_cpu_per_wall),
    );
    s.insert(
        "factor_2t_cpu_per_wall".into(),
        json!(t.factor_2t_cpu_per_wall),
    );
    if !skipped.is_empty() {
        s.insert("skipped".into(), json!(skipped.join("; ")));
    }
    let solvers_by_problem = Problem::ALL
        .iter()
        .zip(&solver_lists)
        .map(|(p, l)| format!("{}: {}", p.name(), l.join(", ")))
        .collect::<Vec<_>>()
        .join("; ");
    result.set_meta(Meta {
        key_columns: vec!["suite", "solver", "level"],
        error_columns: Vec::new(),
        time_columns: vec!["step_s", "s_per_unknown"],
        group_column: Some("suite"),
        title: "Scaling: time per Newton step against the number of unknowns".into(),
        description: format!(
            "Problems: `mms-stokes` (ν = 1), `mms-ns` (ν = 0.01 by continuation 1 → 0.1 → \
             0.01), both on the uniform unit square, and `cylinder-shear` (the first \
             Crank–Nicolson step, Δt = 0.1, thesis formulation, exact Newton), on levels 3..9, \
             3..8 and 3..8 of their meshes (profile-dependent). Solvers: {}. Each \
             (problem, solver, level) runs in its own child process with a fresh solver, on \
             {} thread(s). `step_s` = (assembly + factorisation or multigrid set-up + solves) \
             / Newton steps, from Newton's timers; `s_per_unknown` = `step_s` / `ndof`; \
             `linear_iterations` = the solver's iterations per Newton step (multigrid: FGMRES \
             iterations with one Vanka cycle each, to ‖J δ + R‖ ≤ {SCALING_RELATIVE_RESIDUAL:e} \
             ‖R‖; 0 for a direct solver); `peak_rss_mib` = the child's VmHWM (null when run \
             inside a test binary). A cell whose peak memory, extrapolated from the level below (×{DIRECT_GROWTH} \
             per level for LU, ×{MG_GROWTH} for multigrid), exceeds {MEMORY_BUDGET_GIB} GiB \
             (or the memory available) is skipped and named in `skipped`, and so is one whose \
             time, extrapolated the same way (×{DIRECT_TIME_GROWTH} for LU, ×{MG_TIME_GROWTH} \
             for multigrid), exceeds {CELL_TIME_BUDGET_S} s. The summary's \
             `slope_<problem>_<solver>` is the least-squares log–log slope of `step_s` \
             against `ndof` (1 = O(N)); `iterations_range_*` the multigrid's max − min \
             iterations over the levels with a coarse grid (where the mesh has no more cells \
             than the variant's coarsest level, the multigrid is its coarse LU alone: one \
             iteration); `assemble_*`/`factor_*` one Jacobian assembly and \
             one fresh numeric factorisation (`faer`) of the Stokes problem at level \
             `threads_level` on one and on two threads, measured in the parent process, with the \
             CPU time over wall time of the two-thread phases (`*_2t_cpu_per_wall`: 2 when both \
             threads ran throughout, less when the cores are shared).",
            solvers_by_problem,
            eulerfsi::threads::count()
        ),
        ..Meta::default()
    });
    result
        .meta
        .insert("solvers".into(), json!(solvers_by_problem));
    Ok(result)
}

/// The log–log plot of `step_s` against `ndof`, one line per problem and solver.
pub fn step_time_svg(result: &SuiteResult) -> Option<String> {
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for row in &result.rows {
        let (Some(p), Some(s)) = (row["suite"].as_str(), row["solver"].as_str()) else {
            continue;
        };
        let (Some(n), Some(t)) = (num(row, "ndof"), num(row, "step_s")) else {
            continue;
        };
        let label = format!("{p}, {s}");
        match series.iter_mut().find(|(l, _)| *l == label) {
            Some((_, pts)) => pts.push((n, t)),
            None => series.push((label, vec![(n, t)])),
        }
    }
    crate::plots::loglog::time_vs_n_svg(
        &format!("{}: time per Newton step", result.title()),
        "unknowns N",
        "time per Newton step [s]",
        &series,
        &[1.0, 1.5],
    )
}

/// Suite `scaling`.
pub struct Scaling;

impl Suite for Scaling {
    fn name(&self) -> &'static str {
        NAME
    }
    fn description(&self) -> &'static str {
        "Time per Newton step, iterations and peak memory against N (Stokes, Navier–Stokes, cylinder-shear) for faer, UMFPACK and multigrid"
    }
    /// Quick: levels 3..4 (seconds; level 5 costs a minute or two on a loaded machine, mostly
    /// its cylinder-shear cells); nightly: 3..9, cells that cannot fit in memory skipped.
    fn runs(&self, plan: &ReportPlan) -> Vec<SuiteOptions> {
        let last = if plan.is_quick() { 4 } else { 9 };
        vec![SuiteOptions {
            solver: "all".into(),
            repeats: plan.repeats,
            ..SuiteOptions::on(Levels { first: 3, last }, plan)
        }]
    }
    fn run(&self, o: &SuiteOptions) -> Result<SuiteResult, HarnessError> {
        run(o)
    }
    /// No bounds: the suite measures cost, and speed is never judged (the targets
    /// are read off the rows and summary).
    fn bounds(&self, _result: &SuiteResult) -> Vec<Bound> {
        Vec::new()
    }
    fn plots(&self, result: &SuiteResult, dir: &Path, stem: &str) -> io::Result<Vec<PlotFile>> {
        let mut out = Vec::new();
        save(
            dir,
            format!("{stem}-step-time.svg"),
            step_time_svg(result),
            format!("{}: time per Newton step against N", result.title()),
            &mut out,
        )?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slope_of_a_power_law_is_its_exponent() {
        let pts: Vec<(f64, f64)> = [1e3, 4e3, 1.6e4, 6.4e4]
            .iter()
            .map(|&n: &f64| (n, 3e-7 * n.powf(1.37)))
            .collect();
        assert!((loglog_slope(&pts).unwrap() - 1.37).abs() < 1e-12);
        assert!(loglog_slope(&pts[..1]).is_none());
    }

    #[test]
    fn solver_lists_and_problem_names() {
        for p in Problem::ALL {
            assert_eq!(solvers("faer+sc, mg", p), vec!["faer+sc", "mg"]);
            let all = solvers("all", p);
            assert_eq!(all.first().unwrap(), "faer+sc");
            assert_eq!(all.last().unwrap(), p.multigrid());
            assert!(is_multigrid(p.multigrid()));
            assert_eq!(
                all.contains(&"umfpack+sc".to_string()),
                cfg!(feature = "umfpack")
            );
            assert_eq!(Problem::from_name(p.name()), Some(p));
        }
        assert!(Problem::from_name("stokes").is_none());
        assert!(cell_command("stokes", "faer", 2).is_err());
    }

    /// A cell in-process (a test binary is not `eulerfsi`): rows of the contract's columns,
    /// the multigrid's iterations counted, a direct solver's zero.
    #[test]
    fn a_low_level_run_has_the_contract_columns() {
        let o = SuiteOptions {
            levels: Some(Levels { first: 3, last: 3 }),
            solver: "faer+sc,mg".into(),
            repeats: 1,
            ..SuiteOptions::default()
        };
        let r = run(&o).unwrap();
        assert_eq!(r.rows.len(), 6);
        for row in &r.rows {
            let mut keys: Vec<&str> = row.keys().map(String::as_str).collect();
            keys.sort_unstable();
            assert_eq!(
                keys,
                [
                    "level",
                    "linear_iterations",
                    "ndof",
                    "peak_rss_mib",
                    "s_per_unknown",
                    "solver",
                    "step_s",
                    "suite"
                ]
            );
            let its = num(row, "linear_iterations").unwrap();
            if row["solver"] == "mg" {
                assert!(its >= 1.0, "{row:?}");
            } else {
                assert_eq!(its, 0.0);
            }
            assert!(num(row, "step_s").unwrap() > 0.0);
        }
        assert!(r.summary.contains_key("assemble_speedup_2t"));
        assert!(step_time_svg(&r).is_some());
    }
}
