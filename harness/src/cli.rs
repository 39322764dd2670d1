//! The commands of the `eulerfsi` binary, kept in the library so tests can call them.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::results::SuiteResult;
use crate::suites::mms::{self, FlowKind, MmsConfig};
use crate::suites::{lu_crosscheck, Levels};

pub type CliResult = Result<ExitCode, Box<dyn std::error::Error>>;

/// The suites `eulerfsi verify` knows.
pub const SUITES: [&str; 6] = [
    "mms-stokes",
    "mms-ns",
    "lu-crosscheck",
    "theta-order",
    "dfg-2d1",
    "dfg-2d2",
];

/// `eulerfsi verify`: run one verification suite and print its table.
#[derive(clap::Args, Debug, Clone)]
pub struct VerifyArgs {
    /// Suite name (mms-stokes, mms-ns, lu-crosscheck, theta-order, dfg-2d1, dfg-2d2).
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
    /// Time step of the unsteady suites (dfg-2d2).
    #[arg(long)]
    pub dt: Option<f64>,
    /// Newton keeps the factorisation while ‖R‖ contracts by this factor per step (dfg-2d1,
    /// dfg-2d2); 0 = exact Newton. Default: the suite's own.
    #[arg(long)]
    pub jacobian_reuse: Option<f64>,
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
                reuse: args.jacobian_reuse.filter(|r| *r > 0.0),
                quadrature: args.quadrature,
                verbose: args.verbose,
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
            let dt = args.dt.unwrap_or(crate::suites::dfg_2d2::DEFAULT_DT);
            crate::suites::dfg_2d2::run(levels, dt, &args.solver, reuse, args.verbose)?
        }
        "theta-order" => {
            let mut c = crate::suites::theta_order::ThetaOrderConfig::default();
            if let Some(l) = args.levels {
                c.level = l.last;
            }
            c.solver = args.solver.clone();
            crate::suites::theta_order::run(&c)?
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
        // one shedding run of about a minute; the finer levels are `verify dfg-2d2`
        ("dfg-2d2", Levels { first: 2, last: 2 }),
    ];
    for (suite, levels) in runs {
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
            dt: None,
            jacobian_reuse: None,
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

pub fn export_matrix(level: usize, out: &Path) -> CliResult {
    let (a, _) = lu_crosscheck::mms_jacobian(level)?;
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(out).map_err(|e| format!("cannot write {}: {e}", out.display()))?,
    );
    writeln!(w, "%%MatrixMarket matrix coordinate real general")?;
    writeln!(
        w,
        "% eulerfsi MMS Navier–Stokes Jacobian, unit square level {level}"
    )?;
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
