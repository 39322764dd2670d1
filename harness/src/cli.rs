//! The commands of the `eulerfsi` binary, kept in the library so tests can call them.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::results::SuiteResult;
use crate::suites::mms::{self, FlowKind, MmsConfig};
use crate::suites::{lu_crosscheck, Levels};

pub type CliResult = Result<ExitCode, Box<dyn std::error::Error>>;

/// The suites `eulerfsi verify` knows.
pub const SUITES: [&str; 10] = [
    "mms-stokes",
    "mms-ns",
    "lu-crosscheck",
    "theta-order",
    "dfg-2d1",
    "jacobian-check",
    "levelset-area",
    "area-table",
    "shear-sweeps",
    "dfg-2d2",
];

/// `eulerfsi verify`: run one verification suite and print its table.
#[derive(clap::Args, Debug, Clone)]
pub struct VerifyArgs {
    /// Suite name (see `SUITES`: mms-stokes, mms-ns, lu-crosscheck, theta-order, dfg-2d1,
    /// dfg-2d2, jacobian-check, levelset-area, area-table, shear-sweeps).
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
    /// Linear solver: faer (METIS ordering), faer-colamd, faer-metis, umfpack (with the
    /// feature), `+sc` for static
    /// condensation.
    #[arg(long, default_value = "faer+sc")]
    pub solver: String,
    /// Gauss points per direction in assembly.
    #[arg(long, default_value_t = 3)]
    pub quadrature: usize,
    /// Print Newton residuals and per-level lines.
    #[arg(short, long)]
    pub verbose: bool,
    /// Formulations of the elastic suites (area-table, shear-sweeps): comma-separated from
    /// thesis, thesis-sharp, blended.
    #[arg(long, value_delimiter = ',')]
    pub formulation: Vec<String>,
    /// Time steps of the unsteady suites (dfg-2d2), comma-separated: each level is run with
    /// each, and two or more give the Δt → 0 extrapolation.
    #[arg(long, value_delimiter = ',')]
    pub dt: Vec<f64>,
    /// Newton keeps the factorisation while ‖R‖ contracts by this factor per step (dfg-2d1,
    /// dfg-2d2); 0 = exact Newton. Default: the suite's own.
    #[arg(long)]
    pub jacobian_reuse: Option<f64>,
    /// Coarse mesh of the DFG suites, `key=value,…` from per-side, layers, grading,
    /// left-cols, rows-below, rows-above, growth, max-dx (keys not given keep the default,
    /// `eulerfsi::geometries::DfgChannelMesh`).
    #[arg(long)]
    pub dfg_mesh: Option<eulerfsi::geometries::DfgChannelMesh>,
}

/// Runs one suite by name with its defaults where `levels` is None.
pub fn run_suite(args: &VerifyArgs) -> Result<SuiteResult, Box<dyn std::error::Error>> {
    let mms_cfg = |kind| {
        let mut c = MmsConfig::new(kind);
        if let Some(l) = args.levels {
            c.levels = l;
        }
        c.repeats = args.repeats;
        c.solver = args.solver.clone();
        c.quadrature = args.quadrature;
        c.verbose = args.verbose;
        c
    };
    let result = match args.suite.as_str() {
        "mms-stokes" => mms::run(&mms_cfg(FlowKind::Stokes))?,
        "mms-ns" => mms::run(&mms_cfg(FlowKind::NavierStokes))?,
        "lu-crosscheck" => {
            let levels = args.levels.unwrap_or(Levels { first: 3, last: 6 });
            lu_crosscheck::run(levels, args.verbose)?
        }
        "dfg-2d1" => {
            let levels = args.levels.unwrap_or(Levels { first: 1, last: 3 });
            let cfg = crate::suites::dfg::Dfg1Config {
                solver: args.solver.clone(),
                reuse: match args.jacobian_reuse {
                    Some(r) if r > 0.0 => Some(r),
                    Some(_) => None,
                    None => crate::suites::dfg::Dfg1Config::default().reuse,
                },
                quadrature: args.quadrature,
                verbose: args.verbose,
                mesh: args.dfg_mesh.clone().unwrap_or_default(),
            };
            crate::suites::dfg::run(levels, &cfg)?
        }
        "dfg-2d2" => {
            let levels = args.levels.unwrap_or(Levels { first: 2, last: 2 });
            let reuse = match args.jacobian_reuse {
                Some(r) if r > 0.0 => Some(r),
                Some(_) => None,
                None => Some(0.5),
            };
            let dts = if args.dt.is_empty() {
                vec![crate::suites::dfg_2d2::DEFAULT_DT]
            } else {
                args.dt.clone()
            };
            let mesh = args.dfg_mesh.clone().unwrap_or_default();
            crate::suites::dfg_2d2::run(levels, &dts, &mesh, &args.solver, reuse, args.verbose)?
        }
        "area-table" => {
            let cfg = crate::suites::area_table::AreaTableConfig {
                levels: args.levels.unwrap_or(Levels { first: 3, last: 5 }),
                solver: args.solver.clone(),
                verbose: args.verbose,
                jacobian_reuse: args.jacobian_reuse.unwrap_or(
                    crate::suites::area_table::AreaTableConfig::default().jacobian_reuse,
                ),
                ..Default::default()
            };
            let cfg = if args.formulation.is_empty() {
                cfg
            } else {
                crate::suites::area_table::AreaTableConfig {
                    formulations: args.formulation.clone(),
                    ..cfg
                }
            };
            crate::suites::area_table::run(&cfg)?
        }
        "shear-sweeps" => crate::suites::area_table::run_sweeps(
            args.levels.map(|l| l.last).unwrap_or(4),
            args.formulation.first().map_or("thesis", |f| f.as_str()),
            &args.solver,
            args.verbose,
        )?,
        "levelset-area" => {
            let levels = args.levels.unwrap_or(Levels { first: 3, last: 6 });
            crate::suites::level_set::run(levels, &args.solver, args.verbose)?
        }
        "theta-order" => {
            let mut c = crate::suites::theta_order::ThetaOrderConfig::default();
            if let Some(l) = args.levels {
                c.level = l.last;
            }
            c.solver = args.solver.clone();
            crate::suites::theta_order::run(&c)?
        }
        "jacobian-check" => {
            crate::suites::jacobian_check::run(args.levels.map(|l| l.last).unwrap_or(2))?
        }
        other => {
            return Err(format!("unknown suite `{other}`; available: {}", SUITES.join(", ")).into())
        }
    };
    Ok(result)
}

pub fn verify(args: &VerifyArgs) -> CliResult {
    if args.suite == "lu-crosscheck" && !lu_crosscheck::umfpack_built() {
        eprintln!(
            "note: UMFPACK is not built (rebuild with `--features umfpack`); faer alone is timed"
        );
    }
    let result = run_suite(args)?;
    print!("{}", crate::text_table(&result));
    if let Some(path) = &args.json {
        let mut f = std::fs::File::create(path)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        f.write_all(result.to_json_pretty().as_bytes())?;
    }
    let failures = crate::failed_floors(&result);
    if failures.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        for f in &failures {
            eprintln!("FAILED: {f}");
        }
        Ok(ExitCode::from(1))
    }
}

/// The nightly job: every suite on its report levels, the report written to `out`, compared
/// with the baseline (by default the results committed in `out/results`, read before they
/// are overwritten). Exit code 1 when a floor fails or accuracy regressed against the
/// baseline; the report is written either way.
pub fn report(opts: &ReportArgs) -> CliResult {
    let baseline_path = opts
        .baseline
        .clone()
        .unwrap_or_else(|| opts.out.join("results"));
    let baseline = if baseline_path.exists() {
        Some(crate::compare::load_results(&baseline_path)?)
    } else {
        eprintln!(
            "note: no baseline at {}; the report will not compare",
            baseline_path.display()
        );
        None
    };
    let mut results = Vec::new();
    let runs: Vec<(&str, Levels)> = vec![
        (
            "mms-stokes",
            Levels {
                first: 2,
                last: opts.max_level,
            },
        ),
        (
            "mms-ns",
            Levels {
                first: 2,
                last: opts.max_level,
            },
        ),
        // UMFPACK (default control) loses accuracy on the level-7 Jacobian (rcond ~1e-20,
        // residual ~1e-2 where faer's is ~1e-13): the cross-check stops at level 6.
        (
            "lu-crosscheck",
            Levels {
                first: 3.min(opts.max_level),
                last: opts.max_level.min(6),
            },
        ),
        ("theta-order", Levels { first: 2, last: 2 }),
        (
            "dfg-2d1",
            Levels {
                first: 1,
                last: opts.max_level.min(4),
            },
        ),
        // level 2 with three time steps (dfg_2d2::REPORT_DTS, about 8 minutes); the finer
        // levels are `verify dfg-2d2 --levels 3..4`
        ("dfg-2d2", Levels { first: 2, last: 2 }),
        // the elastic particle (issue #4): Jacobian check on a small mesh, the area table
        // against thesis Table 4.1, and the sweeps at maximum stretch
        ("jacobian-check", Levels { first: 2, last: 2 }),
        ("levelset-area", Levels { first: 3, last: 6 }),
        (
            "area-table",
            Levels {
                first: 3,
                last: opts.area_max_level.max(3),
            },
        ),
        ("shear-sweeps", Levels { first: 4, last: 4 }),
    ];
    if let Some(dir) = &opts.from {
        // re-render stored results (e.g. to merge heavy runs done since) without running
        results = crate::compare::load_results(dir)?;
    }
    for (suite, levels) in runs.into_iter().filter(|_| opts.from.is_none()) {
        eprintln!(
            "running {suite} on levels {}..{}",
            levels.first, levels.last
        );
        let r = run_suite(&VerifyArgs {
            suite: suite.to_string(),
            levels: Some(levels),
            json: None,
            repeats: opts.repeats,
            solver: opts.solver.clone(),
            quadrature: 3,
            verbose: opts.verbose,
            formulation: Vec::new(),
            dt: if suite == "dfg-2d2" {
                crate::suites::dfg_2d2::REPORT_DTS.to_vec()
            } else {
                Vec::new()
            },
            jacobian_reuse: None,
            dfg_mesh: None,
        })?;
        if suite == "mms-stokes" {
            let speed = crate::suites::speed_against_ngsolve(&r)?;
            results.push(r);
            if !speed.rows.is_empty() {
                results.push(speed);
            }
        } else {
            results.push(r);
        }
    }
    for path in &opts.with {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("--with {}: cannot read: {e}", path.display()))?;
        let other = SuiteResult::from_json(&text)
            .map_err(|e| format!("--with {}: not a suite result: {e}", path.display()))?;
        match results.iter_mut().find(|r| r.suite == other.suite) {
            Some(r) if r.suite == "area-table" => crate::suites::area_table::merge(r, &other),
            Some(_) => {
                return Err(format!(
                    "--with {}: suite `{}` was run by this report already; only area-table \
                     results are merged",
                    path.display(),
                    other.suite
                )
                .into())
            }
            None => results.push(other),
        }
    }
    let mut info = crate::report::RunInfo::collect()
        .with_note(format!(
            "Linear solver of the MMS suites: `{}`, one thread.",
            opts.solver
        ))
        .with_note(format!("UMFPACK's BLAS: {}.", lu_crosscheck::blas_note()));
    if !lu_crosscheck::umfpack_built() {
        info = info.with_note("UMFPACK is not built in this binary: the LU cross-check shows faer alone (build with `--features umfpack`).");
    }
    crate::report::write_report(&results, baseline.as_deref(), &opts.out, &info)
        .map_err(|e| format!("cannot write the report to {}: {e}", opts.out.display()))?;
    eprintln!("report written to {}", opts.out.join("README.md").display());
    let mut failed = results
        .iter()
        .flat_map(crate::failed_floors)
        .collect::<Vec<_>>();
    if let Some(base) = &baseline {
        let cmp = crate::compare::compare(base, &results, &crate::compare::Tolerances::default());
        failed.extend(cmp.regressions().iter().map(|r| format!("regression: {r}")));
    }
    for f in &failed {
        eprintln!("FAILED: {f}");
    }
    Ok(if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

/// `eulerfsi report`: run all suites and write the report (Markdown + SVG + JSON).
#[derive(clap::Args, Debug, Clone)]
pub struct ReportArgs {
    #[arg(long, default_value = "reports")]
    pub out: PathBuf,
    /// Baseline to compare against (report directory or JSON); default: the committed
    /// results in OUT/results, read before they are overwritten.
    #[arg(long)]
    pub baseline: Option<PathBuf>,
    /// Finest level of the MMS suites.
    #[arg(long, default_value_t = 7)]
    pub max_level: usize,
    /// Finest level of the cylinder-shear area table (level 6 is the thesis' finest and
    /// takes the longest part of the report).
    #[arg(long, default_value_t = 6)]
    pub area_max_level: usize,
    /// Suite results run separately (`eulerfsi verify … --json FILE`) to include: an
    /// `area-table` result is merged into this run's area table (e.g. level 6, which takes
    /// longest); any other suite is added as its own section.
    #[arg(long = "with")]
    pub with: Vec<PathBuf>,
    /// Run nothing: re-render the report from the results stored in this directory (or
    /// JSON file), merged with `--with`.
    #[arg(long)]
    pub from: Option<PathBuf>,
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Linear solver of the MMS suites.
    #[arg(long, default_value = "faer+sc")]
    pub solver: String,
    #[arg(short, long)]
    pub verbose: bool,
}

/// `eulerfsi compare BASE NEW`: the table of changes; exit 1 on an accuracy regression.
pub fn compare(base: &Path, new: &Path, tolerance: f64) -> CliResult {
    let b = crate::compare::load_results(base)?;
    let n = crate::compare::load_results(new)?;
    let tol = crate::compare::Tolerances {
        rel_error_increase: tolerance,
        ..Default::default()
    };
    let cmp = crate::compare::compare(&b, &n, &tol);
    println!("# {} → {}\n", base.display(), new.display());
    println!("{}", cmp.to_markdown());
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

/// `eulerfsi scenes`: the built-in scenes, one line each.
pub fn list_scenes() -> CliResult {
    let rows = crate::scene::list_builtin();
    let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
    for (name, steady, level, description) in rows {
        let kind = if steady { "steady" } else { "unsteady" };
        println!("{name:<width$}  {kind:<8}  level {level}  {description}");
    }
    println!("\nrun one with `eulerfsi run NAME` (or a path to a scene file)");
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
        "{}: level {}, {} dofs, {} steps, {} Newton iterations, t = {}, {:.2} s \
         (assembly {:.2} s, factorisation {:.2} s, solves {:.2} s); last: {}",
        scene.name,
        scene.level(),
        summary.ndof,
        summary.steps,
        summary.newton_iterations,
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
        None => Ok(ExitCode::SUCCESS),
        Some(f) => {
            eprintln!("error: {}: {f}", scene.name);
            Ok(ExitCode::from(EXIT_RUN_FAILED))
        }
    }
}
