//! The commands of the `eulerfsi` binary, kept in the library so tests can call them. The
//! command lines are parsed here into the harness' own options ([`SuiteOptions`],
//! [`ReportRequest`]); the suites and the report never see them.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use eulerfsi::fem::element::PressureBasis;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::solid::elastic::StressForm;
use eulerfsi::solid::level_set::Stabilisation;
use eulerfsi::time::scheme::TimeScheme;

use crate::common::Levels;
use crate::report::runner::{ReportRequest, COMMITTED};
use crate::results::{failed_floors, SuiteResult};
use crate::setups::unit_square::MeshKind;
use crate::suites::lu_crosscheck;
use crate::suites::{self, ElasticOptions, Profile, ReportPlan, SuiteOptions};

pub type CliResult = Result<ExitCode, Box<dyn std::error::Error>>;

/// `eulerfsi verify`: run one verification suite and print its table.
#[derive(clap::Args, Debug, Clone)]
pub struct VerifyArgs {
    /// Suite name (`eulerfsi suites` lists them: mms-stokes, mms-ns, lu-crosscheck,
    /// theta-order, dfg-2d1, dfg-2d2, jacobian-check, rest-state, levelset-area, area-table,
    /// shear-sweeps, couette-race, two-balls-shear, scaling; `scaling` takes `--solver all`,
    /// faer, UMFPACK when built and each problem's multigrid, or a comma-separated list).
    pub suite: String,
    /// Refinement levels, `A..B` inclusive.
    #[arg(long)]
    pub levels: Option<Levels>,
    /// Write the result as JSON to this path.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Timing repeats per level (median and spread are reported).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Linear solver: faer (nested dissection of the mesh), faer32 (the same in single
    /// precision, for chord steps: dfg-2d1, dfg-2d2; not for one-solve problems such as
    /// steady Stokes), faer-colamd, faer-metis (METIS on AᵀA), umfpack (with the feature),
    /// `+sc` for static condensation.
    #[arg(long, default_value = "faer+sc")]
    pub solver: String,
    /// Gauss points per direction in assembly.
    #[arg(long, default_value_t = eulerfsi::flow::navier_stokes::GAUSS_POINTS)]
    pub quadrature: usize,
    /// Meshes of the MMS suites, comma-separated from uniform, distorted, trapezoid
    /// (default: all three).
    #[arg(long, value_delimiter = ',')]
    pub mesh: Vec<MeshKind>,
    /// P1disc pressure bases of the MMS suites, comma-separated from non-parametric (SPEC
    /// §2, the default) and mapped (for comparison: it loses the optimal rate on the
    /// trapezoid mesh), e.g. `--mesh trapezoid --pressure-basis non-parametric,mapped`.
    #[arg(long, value_delimiter = ',')]
    pub pressure_basis: Vec<PressureBasis>,
    /// Print Newton residuals and per-level lines.
    #[arg(short, long)]
    pub verbose: bool,
    /// Formulations of the elastic suites (area-table, shear-sweeps): comma-separated from
    /// thesis, thesis-sharp, blended.
    #[arg(long, value_delimiter = ',')]
    pub formulation: Vec<String>,
    /// Time steps of the unsteady suites (dfg-2d2, area-table), comma-separated: each level
    /// is run with each, and two or more give the Δt → 0 extrapolation.
    #[arg(long, value_delimiter = ',')]
    pub dt: Vec<f64>,
    /// Newton keeps the factorisation while ‖R‖ contracts by this factor per step (dfg-2d1,
    /// dfg-2d2); 0 = exact Newton. Default: the suite's own.
    #[arg(long)]
    pub jacobian_reuse: Option<f64>,
    /// Krylov acceleration (dfg-2d1, dfg-2d2): Newton steps solve the current Jacobian by
    /// FGMRES preconditioned by the kept factorisation, at most this many iterations before a
    /// refactorisation. With `--jacobian-reuse ρ > 0` chord steps come first.
    #[arg(long)]
    pub krylov: Option<usize>,
    /// dfg-2d2: Newton starts each step from the polynomial of this degree (0–3) through
    /// the last states; default 1, the linear extrapolation.
    #[arg(long)]
    pub extrapolate: Option<usize>,
    /// dfg-2d2: renew the factorisation after a time step that took more than this many
    /// chord steps (default: only when a chord step contracts by less than the reuse factor).
    #[arg(long)]
    pub chord_limit: Option<usize>,
    /// Elastic suites (area-table, shear-sweeps, rest-state): the fluid relaxation time of
    /// `blended`, a positive number or `none` (default: the suite's).
    #[arg(long)]
    pub relax_time: Option<String>,
    /// Elastic suites: how the solid stress enters the momentum equation, `deviatoric`
    /// (default) or `full` (the thesis' G·B, kept to show its spurious motion at rest).
    #[arg(long)]
    pub stress: Option<String>,
    /// Elastic suites: stabilisation of the B equation, `galerkin` (default), `supg` or
    /// `streamline-diffusion`, with `--b-delta` (default 1).
    #[arg(long)]
    pub b_stabilisation: Option<String>,
    #[arg(long)]
    pub b_delta: Option<f64>,
    /// Elastic suites: the viscous form, `symmetric` (default: do-nothing is σn = 0) or
    /// `gradient`.
    #[arg(long)]
    pub viscous: Option<String>,
    /// Elastic suites: end time of each run (area-table default 12).
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Elastic suites: Newton's absolute tolerance on ‖R‖₂ (default 1e-9).
    #[arg(long)]
    pub newton_tol: Option<f64>,
    /// Elastic suites: the time scheme, `cn` (default, the thesis'), `be` or `fs`.
    #[arg(long)]
    pub scheme: Option<String>,
    /// Coarse mesh of the DFG suites, `key=value,…` from per-side, layers, grading,
    /// left-cols, rows-below, rows-above, growth, max-dx (keys not given keep the default,
    /// `eulerfsi::fem::coarse_meshes::DfgChannelMesh`).
    #[arg(long)]
    pub dfg_mesh: Option<eulerfsi::fem::coarse_meshes::DfgChannelMesh>,
    /// dfg-2d1: Newton on each level from zero (but for the Dirichlet data) instead of from
    /// the prolongated solution of the next coarser level (nested iteration, the default).
    #[arg(long)]
    pub no_nested: bool,
}

impl VerifyArgs {
    /// The options of the run; a bad value is an error naming its option.
    pub fn options(&self) -> Result<SuiteOptions, String> {
        Ok(SuiteOptions {
            levels: self.levels,
            repeats: self.repeats,
            solver: self.solver.clone(),
            quadrature: self.quadrature,
            meshes: self.mesh.clone(),
            pressure_bases: self.pressure_basis.clone(),
            verbose: self.verbose,
            formulations: self.formulation.clone(),
            dts: self.dt.clone(),
            jacobian_reuse: self.jacobian_reuse,
            krylov: self.krylov,
            extrapolation_degree: self.extrapolate,
            chord_limit: self.chord_limit,
            elastic: self.elastic()?,
            dfg_mesh: self.dfg_mesh.clone(),
            nested: !self.no_nested,
            profile: None,
        })
    }

    /// The elastic model's options (every option not given keeps the scene's default,
    /// SPEC §4).
    fn elastic(&self) -> Result<ElasticOptions, String> {
        let mut e = ElasticOptions::default();
        if let Some(t) = self.t_end {
            if !(t > 0.0 && t.is_finite()) {
                return Err(format!("--t-end: must be a positive time, got {t}"));
            }
            e.t_end = Some(t);
        }
        if let Some(tol) = self.newton_tol {
            if !(tol > 0.0 && tol.is_finite()) {
                return Err(format!("--newton-tol: must be positive, got {tol}"));
            }
            e.newton_tol = Some(tol);
        }
        if let Some(name) = &self.scheme {
            e.scheme = Some(match name.as_str() {
                "cn" => TimeScheme::CrankNicolson,
                "be" => TimeScheme::BackwardEuler,
                "fs" => TimeScheme::FractionalStep,
                other => {
                    return Err(format!(
                        "--scheme: expected `cn`, `be` or `fs`, got `{other}`"
                    ))
                }
            });
        }
        if let Some(r) = &self.relax_time {
            e.relax_time = Some(match r.as_str() {
                "none" => None,
                text => match text.parse::<f64>() {
                    Ok(t) if t > 0.0 && t.is_finite() => Some(t),
                    _ => {
                        return Err(format!(
                            "--relax-time: expected a positive time or `none`, got `{text}`"
                        ))
                    }
                },
            });
        }
        if let Some(s) = &self.stress {
            e.stress_form = Some(match s.as_str() {
                "deviatoric" => StressForm::Deviatoric,
                "full" => StressForm::Full,
                other => {
                    return Err(format!(
                        "--stress: expected `deviatoric` or `full`, got `{other}`"
                    ))
                }
            });
        }
        if let Some(v) = &self.viscous {
            e.viscous = Some(match v.as_str() {
                "symmetric" => ViscousForm::Symmetric,
                "gradient" => ViscousForm::Gradient,
                other => {
                    return Err(format!(
                        "--viscous: expected `symmetric` or `gradient`, got `{other}`"
                    ))
                }
            });
        }
        let delta = self.b_delta.unwrap_or(1.0);
        if !(delta > 0.0 && delta.is_finite()) {
            return Err(format!("--b-delta: must be positive, got {delta}"));
        }
        if let Some(b) = &self.b_stabilisation {
            e.b_stabilisation = Some(match b.as_str() {
                "galerkin" => Stabilisation::Galerkin,
                "supg" => Stabilisation::Supg { delta },
                "streamline-diffusion" => Stabilisation::StreamlineDiffusion { delta },
                other => {
                    return Err(format!(
                        "--b-stabilisation: expected `galerkin`, `supg` or `streamline-diffusion`, got `{other}`"
                    ))
                }
            });
        } else if self.b_delta.is_some() {
            return Err(
                "--b-delta: only with --b-stabilisation supg or streamline-diffusion".into(),
            );
        }
        Ok(e)
    }
}

/// Runs one suite by name with its defaults where an option is not given.
pub fn run_suite(args: &VerifyArgs) -> Result<SuiteResult, Box<dyn std::error::Error>> {
    crate::input::check_verify_args(&crate::input::VerifyChecks {
        suite: &args.suite,
        quadrature: args.quadrature,
        jacobian_reuse: args.jacobian_reuse,
        extrapolate: args.extrapolate,
        chord_limit: args.chord_limit,
        dt: &args.dt,
        repeats: args.repeats,
        levels: args.levels,
        dfg_mesh: args.dfg_mesh.as_ref(),
    })?;
    let suite = suites::by_name(&args.suite).ok_or_else(|| {
        format!(
            "unknown suite `{}`; available: {}",
            args.suite,
            suites::names()
        )
    })?;
    if !suite.takes_mesh_options() && (!args.mesh.is_empty() || !args.pressure_basis.is_empty()) {
        return Err(format!(
            "--mesh and --pressure-basis apply to mms-stokes and mms-ns only, not to `{}`",
            args.suite
        )
        .into());
    }
    for (given, option) in [
        (args.extrapolate.is_some(), "--extrapolate"),
        (args.chord_limit.is_some(), "--chord-limit"),
    ] {
        if given && args.suite != "dfg-2d2" {
            return Err(
                format!("{option} applies to dfg-2d2 only, not to `{}`", args.suite).into(),
            );
        }
    }
    Ok(suite.run(&args.options()?)?)
}

pub fn verify(args: &VerifyArgs) -> CliResult {
    if args.suite == "lu-crosscheck" && !lu_crosscheck::umfpack_built() {
        eprintln!(
            "note: UMFPACK is not built (rebuild with `--features umfpack`); faer alone is timed"
        );
    }
    // the commit and date of the run's start: what the results were obtained with
    let info = crate::report::info::RunInfo::collect();
    let mut result = run_suite(args)?;
    crate::output::print(&crate::report::render::terminal_text(&result))?;
    if let Some(path) = &args.json {
        info.stamp(&mut result);
        let mut f = std::fs::File::create(path)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        f.write_all(result.to_json_pretty().as_bytes())?;
    }
    let failures = failed_floors(&result);
    if failures.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        for f in &failures {
            eprintln!("FAILED: {f}");
        }
        Ok(ExitCode::from(1))
    }
}

/// `eulerfsi suites`: every suite with what it checks and its report levels.
pub fn list_suites() -> CliResult {
    let width = suites::ALL
        .iter()
        .map(|s| s.name().len())
        .max()
        .unwrap_or(0);
    use std::fmt::Write as _;
    let mut text = String::new();
    for s in suites::ALL {
        let _ = writeln!(text, "{:<width$}  {}", s.name(), s.description());
        for p in Profile::ALL {
            let runs: Vec<String> = s
                .runs(&ReportPlan::new(p))
                .iter()
                .map(crate::report::runner::describe)
                .collect();
            let _ = writeln!(
                text,
                "{:<width$}    {:<8} {}",
                "",
                p.name(),
                runs.join("; ")
            );
        }
    }
    text.push_str("\nrun one with `eulerfsi verify NAME` (options: `eulerfsi verify --help`)\n");
    crate::output::print(&text)?;
    Ok(ExitCode::SUCCESS)
}

/// `eulerfsi report`: run a profile and write the report (Markdown + SVG + JSON).
#[derive(clap::Args, Debug, Clone)]
pub struct ReportArgs {
    /// `quick`: every suite on low levels, minutes, written to target/report; `nightly`:
    /// the full set, hours, written over the committed reports/ (`eulerfsi suites` shows
    /// the levels of each).
    #[arg(long, default_value = "quick")]
    pub profile: Profile,
    /// The report directory (default: target/report for quick, reports for nightly).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Baseline to compare against (report directory or JSON); default: the committed
    /// results in reports/results, read before a nightly report overwrites them.
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// Finest level of the MMS suites (also caps lu-crosscheck at 6 and dfg-2d1 at the
    /// profile's finest); default: the profile's (quick 4, nightly 7).
    #[arg(long)]
    pub max_level: Option<usize>,
    /// Finest level of the cylinder-shear area table (level 6 is the thesis' finest and
    /// takes the longest part of the nightly report); default: the profile's (quick 3,
    /// nightly 6).
    #[arg(long)]
    pub area_max_level: Option<usize>,
    /// Suite results run separately (`eulerfsi verify … --json FILE`) to include: an
    /// `area-table` (or MMS) result is merged into this run's (e.g. level 6, which takes
    /// longest); any other suite is added as its own section.
    #[arg(long = "with")]
    pub with: Vec<PathBuf>,
    /// Run nothing: re-render the report from the results stored in this directory (or
    /// JSON file), merged with `--with`; the derived results (speed against NGSolve) are
    /// derived again. `--replot DIR` is the same.
    #[arg(long, alias = "replot")]
    pub from: Option<PathBuf>,
    /// Run only these suites, comma-separated (default: all).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Timing repeats per level; default: the profile's (quick 1, nightly 3).
    #[arg(long)]
    pub repeats: Option<usize>,
    /// Linear solver of the suites.
    #[arg(long, default_value = "faer+sc")]
    pub solver: String,
    #[arg(short, long)]
    pub verbose: bool,
}

impl ReportArgs {
    /// The request: the profile's plan with the options given on top.
    pub fn request(&self) -> ReportRequest {
        let mut plan = ReportPlan::new(self.profile);
        if let Some(l) = self.max_level {
            plan.max_level = l;
        }
        if let Some(l) = self.area_max_level {
            plan.area_max_level = l;
        }
        if let Some(r) = self.repeats {
            plan.repeats = r;
        }
        plan.solver = self.solver.clone();
        plan.verbose = self.verbose;
        let mut notes = vec![format!(
            "Linear solver of the MMS suites: `{}`, {}.",
            self.solver,
            match eulerfsi::threads::count() {
                1 => "one thread".to_string(),
                n => format!("{n} threads (`--threads {n}`)"),
            }
        )];
        if lu_crosscheck::umfpack_built() {
            notes.push(format!("UMFPACK's BLAS: {}.", lu_crosscheck::blas_note()));
        } else {
            notes.push(
                "UMFPACK is not built in this binary (build with `--features umfpack`): an LU \
                 cross-check it runs times faer alone."
                    .into(),
            );
        }
        ReportRequest {
            out: self
                .out
                .clone()
                .unwrap_or_else(|| PathBuf::from(self.profile.default_out())),
            baseline: self.baseline.clone(),
            from: self.from.clone(),
            with: self.with.clone(),
            only: self.only.clone(),
            notes,
            plan,
        }
    }
}

/// A profile's run: every suite on the profile's levels, the report written, compared with
/// the baseline (by default the committed `reports/results`, read before a nightly report
/// overwrites them). Exit code 1 when a floor fails or accuracy regressed against the
/// baseline; the report is written either way.
pub fn report(args: &ReportArgs) -> CliResult {
    let request = args.request();
    if request.baseline.is_none() && request.out != Path::new(COMMITTED) {
        eprintln!(
            "{} profile: the report goes to {} and is compared with the committed {COMMITTED}/",
            request.plan.profile,
            request.out.display()
        );
    }
    let outcome = crate::report::runner::run(&request)?;
    for f in &outcome.failures {
        eprintln!("FAILED: {f}");
    }
    Ok(if outcome.failures.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// `eulerfsi compare BASE NEW`: the table of changes; exit 1 on an accuracy regression.
pub fn compare(base: &Path, new: &Path, tolerance: f64) -> CliResult {
    crate::input::check_tolerance(tolerance)?;
    let b = crate::compare::load_results(base)?;
    let n = crate::compare::load_results(new)?;
    let tol = crate::compare::Tolerances {
        rel_error_increase: tolerance,
        ..Default::default()
    };
    let cmp = crate::compare::compare(&b, &n, &tol);
    crate::output::print(&format!(
        "# {} → {}\n\n{}\n",
        base.display(),
        new.display(),
        cmp.to_markdown()
    ))?;
    if cmp.has_regression() {
        for r in cmp.regressions() {
            eprintln!("REGRESSION: {r}");
        }
        Ok(ExitCode::from(1))
    } else {
        eprintln!(
            "no accuracy regression (tolerance {:.1} %)",
            100.0 * tolerance
        );
        Ok(ExitCode::SUCCESS)
    }
}

pub fn export_matrix(level: usize, out: &Path, problem: &str) -> CliResult {
    crate::input::check_export(level, problem)?;
    let a = match problem {
        "mms-ns" => lu_crosscheck::mms_jacobian(level)?.0,
        "cylinder-shear-thesis" => crate::suites::jacobian_check::deformed_jacobian(level, "thesis")?.jacobian,
        "cylinder-shear-blended" => crate::suites::jacobian_check::deformed_jacobian(level, "blended")?.jacobian,
        other => {
            return Err(format!(
                "unknown problem `{other}`; expected mms-ns, cylinder-shear-thesis or cylinder-shear-blended"
            )
            .into())
        }
    };
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(out).map_err(|e| format!("cannot write {}: {e}", out.display()))?,
    );
    writeln!(w, "%%MatrixMarket matrix coordinate real general")?;
    writeln!(w, "% eulerfsi Jacobian of {problem}, level {level}")?;
    writeln!(w, "{} {} {}", a.n(), a.n(), a.nnz())?;
    let (cp, ri) = (a.pattern.col_ptr(), a.pattern.row_idx());
    for j in 0..a.n() {
        let range = cp[j]..cp[j + 1];
        for (row, value) in ri[range.clone()].iter().zip(&a.values[range]) {
            writeln!(w, "{} {} {value:e}", row + 1, j + 1)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The exit code of a run that stopped because a step could not be solved (bad input is 2).
pub const EXIT_RUN_FAILED: u8 = 3;

/// Whether a command's error is a failed computation
/// ([`crate::common::HarnessError::is_failed_computation`]): exit [`EXIT_RUN_FAILED`], not
/// 2. Looked for in the error itself and in a scene run's error that carries one.
pub fn is_failed_computation(e: &(dyn std::error::Error + 'static)) -> bool {
    use crate::scene::run::RunError;
    if let Some(h) = e.downcast_ref::<crate::common::HarnessError>() {
        return h.is_failed_computation();
    }
    matches!(
        e.downcast_ref::<RunError>(),
        Some(RunError::Harness(h)) if h.is_failed_computation()
    )
}

/// `eulerfsi scenes`: the built-in scenes, one line each.
pub fn list_scenes() -> CliResult {
    let rows = crate::scene::list_builtin();
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    let mut text = String::new();
    for (name, steady, level, description) in rows {
        let kind = if steady { "steady" } else { "unsteady" };
        text += &format!("{name:<width$}  {kind:<8}  level {level}  {description}\n");
    }
    text += "\nrun one with `eulerfsi run NAME` (or a path to a scene file)\n";
    crate::output::print(&text)?;
    Ok(ExitCode::SUCCESS)
}

/// `eulerfsi run SCENE`: run a built-in scene or a scene file.
#[derive(clap::Args, Debug, Clone)]
pub struct RunArgs {
    /// A built-in scene name (see `eulerfsi scenes`) or a path to a `.toml` scene file.
    pub scene: String,
    /// Refinement level (overrides the scene's `level`).
    #[arg(long)]
    pub level: Option<usize>,
    /// Output folder for the .vtu/.pvd files and the CSV/JSON time series
    /// (default: runs/<scene name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Override a scene key: `--set time.dt=0.005` (TOML value syntax; repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Print Newton residuals.
    #[arg(short, long)]
    pub verbose: bool,
}

/// Runs a scene; exit 0 when it reached its end, [`EXIT_RUN_FAILED`] when a step could not
/// be solved (the output up to the last good step is kept), an error (exit 2) for bad input.
pub fn run_scene(args: &RunArgs) -> CliResult {
    let mut sets = args.set.clone();
    if let Some(l) = args.level {
        sets.push(format!("level={l}"));
    }
    let scene = crate::scene::resolve(&args.scene, &sets)?;
    crate::output::catch_stop_signals()?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| Path::new("runs").join(&scene.name));
    let summary = crate::scene::run::run(
        &scene,
        &crate::scene::run::RunOptions {
            out: out.clone(),
            progress: true,
            verbose: args.verbose,
        },
    )?;
    let last: Vec<String> = summary
        .last
        .iter()
        .filter(|(c, _)| !["step", "dt", "newton_iters"].contains(&c.as_str()))
        .map(|(c, v)| format!("{c} = {v:.6e}"))
        .collect();
    eprintln!(
        "{}: level {}, {} dofs, {} steps, {} Newton iterations ({} factorisations, {} Krylov \
         iterations), t = {}, {:.2} s (assembly {:.2} s, factorisation {:.2} s, solves {:.2} s); \
         last: {}",
        scene.name,
        scene.level(),
        summary.ndof,
        summary.steps,
        summary.newton_iterations,
        summary.factorisations,
        summary.linear_iterations,
        summary.t,
        summary.wall_s,
        summary.assemble_s,
        summary.factor_s,
        summary.solve_s,
        last.join(", ")
    );
    eprintln!(
        "output in {}: {}{} and {}",
        out.display(),
        summary
            .pvd
            .as_ref()
            .map(|p| format!("{} (ParaView), ", p.display()))
            .unwrap_or_default(),
        summary.csv.display(),
        summary.json.display()
    );
    match &summary.failure {
        _ if summary.interrupted.is_some() => {
            let signal = summary.interrupted.unwrap_or_default();
            eprintln!("{}: interrupted by signal {signal}", scene.name);
            Ok(ExitCode::from(crate::output::exit_code_of_signal(signal)))
        }
        None => Ok(ExitCode::SUCCESS),
        Some(f) => {
            eprintln!("error: {}: {f}", scene.name);
            Ok(ExitCode::from(EXIT_RUN_FAILED))
        }
    }
}

/// `eulerfsi sweep`: a suite's grid of independent runs (today: `stability-map`), planned
/// as one command per cell, run locally as child processes, merged.
#[derive(clap::Args, Debug, Clone)]
pub struct SweepArgs {
    #[command(subcommand)]
    pub command: SweepCommand,
}

#[derive(clap::Subcommand, Debug, Clone)]
pub enum SweepCommand {
    /// Print one command per cell (for `xargs -P`, GNU parallel or a Slurm job array),
    /// each running one cell and writing its own JSON into `--out`.
    Plan(SweepPlanArgs),
    /// Run one cell and write its result (a one-row suite result) as JSON.
    Cell(SweepCellArgs),
    /// Run the plan here, `-j N` cells at a time as child processes, then merge.
    Run(SweepRunArgs),
    /// Merge cell results (files or folders of `*.json`) into one suite result, which
    /// `eulerfsi report --with FILE` takes.
    Merge(SweepMergeArgs),
}

/// The grid of a sweep: the profile's, with lists replaced where given.
#[derive(clap::Args, Debug, Clone)]
pub struct SweepGridArgs {
    /// The suite (stability-map).
    pub suite: String,
    /// The grid of this report profile: quick (level 2, about a minute) or nightly.
    #[arg(long, default_value = "quick")]
    pub profile: Profile,
    /// Scenes, comma-separated from cylinder-shear, two-balls-shear.
    #[arg(long, value_delimiter = ',')]
    pub scene: Vec<String>,
    /// Time steps, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub dt: Vec<f64>,
    /// Shear moduli, comma-separated (0: the control run without elastic stress).
    #[arg(long = "G", value_delimiter = ',')]
    pub shear_modulus: Vec<f64>,
    /// Wall speeds, comma-separated.
    #[arg(long, value_delimiter = ',')]
    pub v_wall: Vec<f64>,
    /// Levels, comma-separated or `A..B`.
    #[arg(long)]
    pub level: Option<String>,
    /// Formulations, comma-separated from thesis, thesis-sharp, blended.
    #[arg(long, value_delimiter = ',')]
    pub formulation: Vec<String>,
    /// Reinitialisations by their scene names, comma-separated (none, brute-force,
    /// implicit, clipping, or any the scene files accept).
    #[arg(long, value_delimiter = ',')]
    pub reinit: Vec<String>,
    /// End time of every cell (default: the scene's, 12 or 10).
    #[arg(long)]
    pub t_end: Option<f64>,
    /// Check the level set after every this many steps (default 1).
    #[arg(long)]
    pub check_every: Option<usize>,
}

/// `--level 3,4` or `--level 3..5`.
fn parse_level_list(text: &str) -> Result<Vec<usize>, String> {
    let bad = || format!("--level: expected levels like `3,4` or `3..5`, got `{text}`");
    if let Some((a, b)) = text.split_once("..") {
        let (a, b): (usize, usize) = (
            a.trim().parse().map_err(|_| bad())?,
            b.trim().parse().map_err(|_| bad())?,
        );
        if a > b {
            return Err(bad());
        }
        return Ok((a..=b).collect());
    }
    text.split(',')
        .map(|s| s.trim().parse().map_err(|_| bad()))
        .collect()
}

impl SweepGridArgs {
    /// The grid; bad values are one-line errors naming the option.
    pub fn grid(&self) -> Result<suites::stability_map::Grid, String> {
        use suites::stability_map::{Grid, GridOverrides};
        check_sweep_suite(&self.suite)?;
        let levels = self
            .level
            .as_deref()
            .map(parse_level_list)
            .transpose()?
            .unwrap_or_default();
        let grid = Grid::of(self.profile).with(&GridOverrides {
            scenes: self.scene.clone(),
            dts: self.dt.clone(),
            shear_moduli: self.shear_modulus.clone(),
            v_walls: self.v_wall.clone(),
            levels,
            formulations: self.formulation.clone(),
            reinits: self.reinit.clone(),
            t_end: self.t_end,
            check_every: self.check_every,
        });
        // every cell checked before any runs: a bad value fails the plan, not cell 17
        for c in grid.cells() {
            c.check()?;
        }
        Ok(grid)
    }
}

#[derive(clap::Args, Debug, Clone)]
pub struct SweepPlanArgs {
    #[command(flatten)]
    pub grid: SweepGridArgs,
    /// Folder of the cells' JSON files.
    #[arg(long, default_value = "runs/sweep-stability-map")]
    pub out: PathBuf,
    /// The `eulerfsi` binary the commands call (default: this one).
    #[arg(long)]
    pub exe: Option<String>,
}

#[derive(clap::Args, Debug, Clone)]
pub struct SweepRunArgs {
    #[command(flatten)]
    pub grid: SweepGridArgs,
    /// Folder of the cells' JSON files and logs, and of the merged `stability-map.json`.
    #[arg(long, default_value = "runs/sweep-stability-map")]
    pub out: PathBuf,
    /// Cells run at the same time (each its own process).
    #[arg(short = 'j', long = "jobs", default_value_t = 1)]
    pub jobs: usize,
    /// Run cells whose JSON exists already too (default: they are kept, so that a run
    /// stopped half-way continues where it was).
    #[arg(long)]
    pub force: bool,
}

#[derive(clap::Args, Debug, Clone)]
pub struct SweepCellArgs {
    /// The suite (stability-map).
    pub suite: String,
    #[arg(long)]
    pub scene: String,
    #[arg(long)]
    pub dt: f64,
    #[arg(long = "G")]
    pub shear_modulus: f64,
    #[arg(long)]
    pub v_wall: f64,
    #[arg(long)]
    pub level: usize,
    #[arg(long)]
    pub formulation: String,
    #[arg(long, default_value = "none")]
    pub reinit: String,
    /// End time (default: the scene's).
    #[arg(long)]
    pub t_end: Option<f64>,
    #[arg(long, default_value_t = 1)]
    pub check_every: usize,
    /// Write the cell's result here (a `stability-map` result with one row).
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[arg(short, long)]
    pub verbose: bool,
}

#[derive(clap::Args, Debug, Clone)]
pub struct SweepMergeArgs {
    /// The suite (stability-map).
    pub suite: String,
    /// Cell results: JSON files or folders of them.
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Write the merged result here (default: print its table).
    #[arg(long)]
    pub json: Option<PathBuf>,
}

fn write_result(path: &Path, r: &SuiteResult) -> Result<(), String> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    }
    // beside it, then renamed: a reader (the merge) never sees half a file
    let tmp = path.with_extension("json.part");
    std::fs::write(&tmp, r.to_json_pretty())
        .and_then(|_| std::fs::rename(&tmp, path))
        .map_err(|e| format!("cannot write {}: {e}", path.display()))
}

fn check_sweep_suite(suite: &str) -> Result<(), String> {
    let name = suites::stability_map::NAME;
    if suite == name {
        Ok(())
    } else {
        Err(format!(
            "unknown sweep `{suite}`; expected {name} (the suites with a grid of runs)"
        ))
    }
}

pub fn sweep(args: &SweepArgs) -> CliResult {
    match &args.command {
        SweepCommand::Plan(a) => sweep_plan(a),
        SweepCommand::Cell(a) => sweep_cell(a),
        SweepCommand::Run(a) => sweep_run(a),
        SweepCommand::Merge(a) => sweep_merge(a),
    }
}

fn current_exe() -> Result<String, String> {
    std::env::current_exe()
        .map(|p| p.display().to_string())
        .map_err(|e| format!("cannot find this executable: {e}"))
}

fn sweep_plan(a: &SweepPlanArgs) -> CliResult {
    let grid = a.grid.grid()?;
    let exe = match &a.exe {
        Some(e) => e.clone(),
        None => current_exe()?,
    };
    let lines = suites::stability_map::plan_lines(&grid, &exe, &a.out);
    let mut text = lines.join("\n");
    text.push('\n');
    crate::output::print(&text)?;
    Ok(ExitCode::SUCCESS)
}

impl SweepCellArgs {
    /// The cell these options name (the scene's own end time unless `--t-end`).
    fn cell(&self) -> suites::stability_map::Cell {
        suites::stability_map::Cell {
            scene: self.scene.clone(),
            dt: self.dt,
            shear_modulus: self.shear_modulus,
            v_wall: self.v_wall,
            level: self.level,
            formulation: self.formulation.clone(),
            reinit: self.reinit.clone(),
            t_end: self
                .t_end
                .unwrap_or_else(|| suites::stability_map::scene_t_end(&self.scene)),
            check_every: self.check_every,
        }
    }
}

fn sweep_cell(a: &SweepCellArgs) -> CliResult {
    use suites::stability_map::{result_of, run_cell};
    check_sweep_suite(&a.suite)?;
    let cell = a.cell();
    cell.check()?;
    let row = run_cell(&cell, a.verbose)?;
    let r = result_of(std::slice::from_ref(&row));
    eprintln!(
        "{}: t = {:.4} of {}, {:.2} s{}",
        cell.file_stem(),
        row.t_reached,
        cell.t_end,
        row.wall_s,
        if row.failure.is_empty() {
            ", ran to T".to_string()
        } else {
            format!("; {}", row.failure)
        }
    );
    match &a.json {
        Some(path) => write_result(path, &r)?,
        None => crate::output::print(&crate::report::render::terminal_text(&r))?,
    }
    // a cell that failed its checks is a result: exit 0
    Ok(ExitCode::SUCCESS)
}

fn sweep_merge(a: &SweepMergeArgs) -> CliResult {
    check_sweep_suite(&a.suite)?;
    let r = suites::stability_map::merge_paths(&a.paths)?;
    eprintln!("{}", suites::stability_map::summary_line(&r));
    match &a.json {
        Some(path) => write_result(path, &r)?,
        None => crate::output::print(&crate::report::render::terminal_text(&r))?,
    }
    Ok(ExitCode::SUCCESS)
}

/// Runs the cells as child processes of this executable, `jobs` at a time; each writes
/// `OUT/<cell>.json` and its log `OUT/<cell>.log`; then merges them into
/// `OUT/stability-map.json`.
fn sweep_run(a: &SweepRunArgs) -> CliResult {
    use std::io::IsTerminal;
    use std::process::{Command, Stdio};
    use suites::stability_map::{failure_row, merge_paths, result_of, summary_line, Reason};
    let grid = a.grid.grid()?;
    if a.jobs == 0 {
        return Err("-j/--jobs: must be at least 1".into());
    }
    std::fs::create_dir_all(&a.out)
        .map_err(|e| format!("--out: cannot create {}: {e}", a.out.display()))?;
    let exe = current_exe()?;
    let cells = grid.cells();
    let json_of = |c: &suites::stability_map::Cell| a.out.join(format!("{}.json", c.file_stem()));
    let todo: Vec<_> = cells
        .iter()
        .filter(|c| a.force || !json_of(c).exists())
        .cloned()
        .collect();
    let kept = cells.len() - todo.len();
    if kept > 0 {
        eprintln!(
            "{kept} of {} cells have their result in {} already (--force runs them again)",
            cells.len(),
            a.out.display()
        );
    }
    let terminal = std::io::stderr().is_terminal();
    let started = std::time::Instant::now();
    let mut queue = todo.into_iter();
    let mut running: Vec<(suites::stability_map::Cell, std::process::Child)> = Vec::new();
    let (mut done, total) = (0usize, cells.len() - kept);
    let mut crashed = Vec::new();
    loop {
        while running.len() < a.jobs {
            let Some(cell) = queue.next() else { break };
            let log_path = a.out.join(format!("{}.log", cell.file_stem()));
            let log = std::fs::File::create(&log_path)
                .map_err(|e| format!("cannot write {}: {e}", log_path.display()))?;
            let child = Command::new(&exe)
                .args(cell.args(&json_of(&cell)))
                .stdout(Stdio::null())
                .stderr(log)
                .spawn()
                .map_err(|e| format!("cannot start {exe}: {e}"))?;
            running.push((cell, child));
        }
        if running.is_empty() {
            break;
        }
        let mut i = 0;
        let mut finished = false;
        while i < running.len() {
            match running[i].1.try_wait()? {
                Some(status) => {
                    let (cell, _) = running.swap_remove(i);
                    done += 1;
                    finished = true;
                    let line = match std::fs::read_to_string(json_of(&cell))
                        .ok()
                        .and_then(|t| SuiteResult::from_json(&t).ok())
                    {
                        Some(r) if status.success() => {
                            let row = &r.rows[0];
                            let reason = row.get("reason").and_then(|v| v.as_str()).unwrap_or("");
                            let t = row
                                .get("t_reached")
                                .and_then(|v| v.as_f64())
                                .unwrap_or(f64::NAN);
                            let wall = row
                                .get("wall_s")
                                .and_then(|v| v.as_f64())
                                .unwrap_or(f64::NAN);
                            format!(
                                "{}: {} at t = {t:.2}, {wall:.1} s",
                                cell.file_stem(),
                                if reason.is_empty() {
                                    "ran to T"
                                } else {
                                    reason
                                }
                            )
                        }
                        _ => {
                            // no result: the process failed; record it as a cell that crashed
                            let message = format!(
                                "the cell's process ended with {status} without a result (log: {})",
                                a.out.join(format!("{}.log", cell.file_stem())).display()
                            );
                            crashed.push(failure_row(&cell, Reason::Crashed, &message));
                            format!("{}: crashed ({status})", cell.file_stem())
                        }
                    };
                    let progress = format!(
                        "[{done}/{total}] {} running, {:.0} s",
                        running.len(),
                        started.elapsed().as_secs_f64()
                    );
                    if terminal {
                        eprint!("\r\x1b[2K{progress}  {line}");
                    } else {
                        eprintln!("{progress}  {line}");
                    }
                }
                None => i += 1,
            }
        }
        if !finished {
            std::thread::sleep(std::time::Duration::from_millis(100));
        }
    }
    if terminal {
        eprintln!();
    }
    // the grid's cells only (the folder may hold others from another grid)
    let files: Vec<PathBuf> = cells.iter().map(json_of).filter(|p| p.exists()).collect();
    let mut merged = merge_paths(&files)?;
    suites::stability_map::merge_rows(&mut merged, &result_of(&crashed));
    suites::stability_map::sort_rows(&mut merged);
    let path = a.out.join(format!("{}.json", suites::stability_map::NAME));
    write_result(&path, &merged)?;
    eprintln!(
        "{} in {:.0} s; merged into {} (`eulerfsi report --with {}`)",
        summary_line(&merged),
        started.elapsed().as_secs_f64(),
        path.display(),
        path.display()
    );
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod sweep_tests {
    use super::*;
    use clap::Parser;

    /// `sweep cell` as the binary parses it.
    #[derive(clap::Parser)]
    struct CellCommand {
        #[command(flatten)]
        cell: SweepCellArgs,
    }

    /// Splits a command line as a POSIX shell does for the quoting `shell_quote` writes
    /// (plain words and single-quoted ones).
    fn shell_words(line: &str) -> Vec<String> {
        let (mut words, mut word, mut quoted, mut any) = (Vec::new(), String::new(), false, false);
        for c in line.chars() {
            match c {
                '\'' => {
                    quoted = !quoted;
                    any = true;
                }
                ' ' if !quoted => {
                    if any || !word.is_empty() {
                        words.push(std::mem::take(&mut word));
                    }
                    any = false;
                }
                _ => word.push(c),
            }
        }
        if any || !word.is_empty() {
            words.push(word);
        }
        words
    }

    /// Every line of the quick and nightly plans is `EXE sweep cell stability-map …` whose
    /// options parse back into the cell it was planned for, each with its own JSON file.
    #[test]
    fn every_plan_line_parses_back_into_its_cell() {
        use suites::stability_map::{plan_lines, Grid};
        for profile in Profile::ALL {
            let grid = Grid::of(profile);
            let dir = Path::new("/tmp/a dir/cells");
            let lines = plan_lines(&grid, "/opt/eu lerfsi", dir);
            let cells = grid.cells();
            assert_eq!(lines.len(), cells.len());
            let mut files = std::collections::BTreeSet::new();
            for (line, cell) in lines.iter().zip(&cells) {
                let words = shell_words(line);
                assert_eq!(
                    words[..4],
                    ["/opt/eu lerfsi", "sweep", "cell", "stability-map"]
                );
                let parsed = CellCommand::try_parse_from(
                    std::iter::once("cell").chain(words[3..].iter().map(String::as_str)),
                )
                .unwrap_or_else(|e| panic!("{line}: {e}"))
                .cell;
                let back = parsed.cell();
                assert_eq!(&back, cell, "{line}");
                let json = parsed.json.unwrap();
                assert!(json.starts_with(dir), "{line}");
                assert!(files.insert(json), "two cells share a file: {line}");
            }
        }
    }

    #[test]
    fn bad_grid_options_are_one_line_errors() {
        let args = |f: &dyn Fn(&mut SweepGridArgs)| {
            let mut a = SweepGridArgs {
                suite: "stability-map".into(),
                profile: Profile::Quick,
                scene: Vec::new(),
                dt: Vec::new(),
                shear_modulus: Vec::new(),
                v_wall: Vec::new(),
                level: None,
                formulation: Vec::new(),
                reinit: Vec::new(),
                t_end: None,
                check_every: None,
            };
            f(&mut a);
            a.grid()
        };
        assert!(args(&|_| {}).is_ok());
        assert!(args(&|a| a.suite = "area-table".into())
            .unwrap_err()
            .starts_with("unknown sweep `area-table`"));
        assert!(args(&|a| a.dt = vec![-1.0])
            .unwrap_err()
            .starts_with("--dt:"));
        assert!(args(&|a| a.level = Some("4..2".into()))
            .unwrap_err()
            .starts_with("--level:"));
        assert!(args(&|a| a.scene = vec!["dfg-2d1".into()])
            .unwrap_err()
            .starts_with("--scene:"));
        assert_eq!(parse_level_list("3..5").unwrap(), vec![3, 4, 5]);
        assert_eq!(parse_level_list("2,4").unwrap(), vec![2, 4]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::common::HarnessError;
    use crate::scene::run::RunError;
    use eulerfsi::linsolve::LinearSolverError;

    /// A failed solve keeps exit 3 inside a scene run's error, as `eulerfsi run` returns
    /// it, and when a suite takes the harness error back out of it; a scene that cannot be
    /// set up stays refused input.
    #[test]
    fn a_scene_runs_failed_solve_is_a_failed_computation() {
        let singular = || {
            HarnessError::Linear(LinearSolverError::Singular {
                solver: "faer",
                detail: "zero pivot".into(),
            })
        };
        assert!(is_failed_computation(&singular()));
        let in_run = RunError::Harness(singular());
        assert!(is_failed_computation(&in_run));
        assert!(HarnessError::from(in_run).is_failed_computation());
        let setup = || RunError::Setup {
            scene: "s.toml".into(),
            message: "diagnostics[0].at: outside the mesh".into(),
        };
        assert!(!is_failed_computation(&setup()));
        assert!(!HarnessError::from(setup()).is_failed_computation());
    }
}
