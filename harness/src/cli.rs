//! The commands of the `eulerfsi` binary, kept in the library so tests can call them.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use crate::results::SuiteResult;
use crate::suites::mms::{self, FlowKind, MmsConfig};
use crate::suites::{lu_crosscheck, Levels};

pub type CliResult = Result<ExitCode, Box<dyn std::error::Error>>;

/// The suites `eulerfsi verify` knows.
pub const SUITES: [&str; 3] = ["mms-stokes", "mms-ns", "lu-crosscheck"];

pub struct VerifyArgs {
    pub suite: String,
    pub levels: Option<Levels>,
    pub json: Option<PathBuf>,
    pub repeats: usize,
    pub solver: String,
    pub quadrature: usize,
    pub verbose: bool,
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
        other => {
            return Err(format!("unknown suite `{other}`; available: {}", SUITES.join(", ")).into())
        }
    };
    Ok(result)
}

pub fn verify(args: &VerifyArgs) -> CliResult {
    if args.suite == "lu-crosscheck" && !lu_crosscheck::umfpack_built() {
        eprintln!("note: UMFPACK is not built (rebuild with `--features umfpack`); faer alone is timed");
    }
    let result = run_suite(args)?;
    print!("{}", crate::text_table(&result));
    if let Some(path) = &args.json {
        let mut f = std::fs::File::create(path).map_err(|e| format!("cannot write {}: {e}", path.display()))?;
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

pub fn report(out: &Path, baseline: Option<&Path>, max_level: usize, repeats: usize, verbose: bool) -> CliResult {
    let _ = (out, baseline, max_level, repeats, verbose);
    Err("report: not wired yet".into())
}

pub fn compare(base: &Path, new: &Path, tolerance: f64) -> CliResult {
    let _ = (base, new, tolerance);
    Err("compare: not wired yet".into())
}

pub fn export_matrix(level: usize, out: &Path) -> CliResult {
    let (a, _) = lu_crosscheck::mms_jacobian(level)?;
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(out).map_err(|e| format!("cannot write {}: {e}", out.display()))?,
    );
    writeln!(w, "%%MatrixMarket matrix coordinate real general")?;
    writeln!(w, "% eulerfsi MMS Navier–Stokes Jacobian, unit square level {level}")?;
    writeln!(w, "{} {} {}", a.n(), a.n(), a.nnz())?;
    let (cp, ri) = (a.pattern.col_ptr(), a.pattern.row_idx());
    for j in 0..a.n() {
        for k in cp[j]..cp[j + 1] {
            writeln!(w, "{} {} {:e}", ri[k] + 1, j + 1, a.values[k])?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
