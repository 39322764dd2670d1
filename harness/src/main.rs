//! `eulerfsi`: verification suites, the nightly report, run comparison.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use eulerfsi_harness::cli;
use eulerfsi_harness::suites::Levels;

#[derive(Parser)]
#[command(
    name = "eulerfsi",
    version,
    about = "Eulerian FEM for flows with elastic particles: verification, report, runs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one verification suite and print its table (mms-stokes, mms-ns, lu-crosscheck).
    Verify {
        /// Suite name.
        suite: String,
        /// Refinement levels, `A..B` inclusive.
        #[arg(long)]
        levels: Option<Levels>,
        /// Write the result as JSON to this path.
        #[arg(long)]
        json: Option<PathBuf>,
        /// Timing repeats per level (median and spread are reported).
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Linear solver: faer or umfpack (with the feature), `+sc` for static condensation.
        #[arg(long, default_value = "faer+sc")]
        solver: String,
        /// Gauss points per direction in assembly.
        #[arg(long, default_value_t = 3)]
        quadrature: usize,
        /// Print Newton residuals and per-level lines.
        #[arg(short, long)]
        verbose: bool,
    },
    /// Run all suites and write the report (Markdown + SVG + JSON) to DIR.
    Report {
        #[arg(long, default_value = "reports")]
        out: PathBuf,
        /// Baseline to compare against (report directory or JSON); default: the committed
        /// results in OUT/results, read before they are overwritten.
        #[arg(long)]
        baseline: Option<PathBuf>,
        /// Finest level of the MMS suites.
        #[arg(long, default_value_t = 7)]
        max_level: usize,
        #[arg(long, default_value_t = 3)]
        repeats: usize,
        /// Linear solver of the MMS suites.
        #[arg(long, default_value = "faer+sc")]
        solver: String,
        #[arg(short, long)]
        verbose: bool,
    },
    /// Compare two results (JSON files or report directories); non-zero exit on an accuracy
    /// regression.
    Compare {
        base: PathBuf,
        new: PathBuf,
        /// Allowed relative increase of an error.
        #[arg(long, default_value_t = 0.02)]
        tolerance: f64,
    },
    /// Write the MMS Navier–Stokes Jacobian of a level as MatrixMarket (for external solvers).
    ExportMatrix {
        #[arg(long)]
        level: usize,
        #[arg(long)]
        out: PathBuf,
    },
}

fn main() -> ExitCode {
    let args = Cli::parse();
    let outcome = match args.command {
        Command::Verify {
            suite,
            levels,
            json,
            repeats,
            solver,
            quadrature,
            verbose,
        } => cli::verify(&cli::VerifyArgs {
            suite,
            levels,
            json,
            repeats,
            solver,
            quadrature,
            verbose,
        }),
        Command::Report {
            out,
            baseline,
            max_level,
            repeats,
            solver,
            verbose,
        } => cli::report(&cli::ReportArgs {
            out,
            baseline,
            max_level,
            repeats,
            solver,
            verbose,
        }),
        Command::Compare {
            base,
            new,
            tolerance,
        } => cli::compare(&base, &new, tolerance),
        Command::ExportMatrix { level, out } => cli::export_matrix(level, &out),
    };
    match outcome {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e}");
            let mut source = std::error::Error::source(&*e);
            while let Some(s) = source {
                eprintln!("  caused by: {s}");
                source = s.source();
            }
            ExitCode::from(2)
        }
    }
}
