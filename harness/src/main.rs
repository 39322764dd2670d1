//! `eulerfsi`: verification suites, the report profiles, run comparison, scenes.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use eulerfsi_harness::cli;

#[derive(Parser)]
#[command(
    name = "eulerfsi",
    version,
    about = "Eulerian FEM for flows with elastic particles: verification, report, runs"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Threads of assembly and factorisation (rayon); the results do not depend on it.
    /// Every figure of the report is a one-thread figure unless this is given.
    #[arg(long, global = true, default_value_t = 1)]
    threads: usize,
}

#[derive(Subcommand)]
enum Command {
    /// Run one verification suite and print its table.
    Verify(Box<cli::VerifyArgs>),
    /// Run every suite on the levels of a profile and write the report (Markdown + SVG +
    /// JSON): `quick` (default, minutes, into target/report) or `nightly` (hours, over the
    /// committed reports/); compared with the committed reports/results.
    Report(cli::ReportArgs),
    /// List the suites: what each checks and the levels of each report profile.
    Suites,
    /// Compare two results (JSON files or report directories); non-zero exit on an accuracy
    /// regression.
    Compare {
        base: PathBuf,
        new: PathBuf,
        /// Allowed relative increase of an error.
        #[arg(long, default_value_t = 0.02)]
        tolerance: f64,
    },
    /// Write a Jacobian of a level as MatrixMarket (for external solvers): the MMS
    /// Navier–Stokes one, or the fluid–elastic cylinder-shear one after 3 steps.
    ExportMatrix {
        #[arg(long)]
        level: usize,
        #[arg(long)]
        out: PathBuf,
        /// mms-ns, cylinder-shear-thesis or cylinder-shear-blended
        #[arg(long, default_value = "mms-ns")]
        problem: String,
    },
    /// List the built-in scenes.
    Scenes,
    /// One cell of the `scaling` suite (run by the suite in a child process, so that its
    /// peak memory is its own): prints its outcome as one JSON line.
    #[command(hide = true)]
    ScalingCell {
        /// mms-stokes, mms-ns or cylinder-shear
        #[arg(long)]
        problem: String,
        #[arg(long)]
        solver: String,
        #[arg(long)]
        level: usize,
    },
    /// Run a scene (built-in name or scene file): VTK output and a CSV/JSON time series;
    /// exit 3 when a step cannot be solved.
    Run(cli::RunArgs),
    /// A suite's grid of independent runs (stability-map): `plan` prints one command per
    /// cell, `cell` runs one, `run -j N` runs them here, `merge` joins their results.
    Sweep(cli::SweepArgs),
}

fn main() -> ExitCode {
    let args = Cli::parse();
    if let Err(e) = eulerfsi::threads::set(args.threads) {
        eprintln!("error: --{e} (allowed: 1 to the number of cores)");
        return ExitCode::from(2);
    }
    let outcome = match args.command {
        Command::Verify(args) => cli::verify(&args),
        Command::Report(args) => cli::report(&args),
        Command::Suites => cli::list_suites(),
        Command::Compare {
            base,
            new,
            tolerance,
        } => cli::compare(&base, &new, tolerance),
        Command::ExportMatrix {
            level,
            out,
            problem,
        } => cli::export_matrix(level, &out, &problem),
        Command::Scenes => cli::list_scenes(),
        Command::Run(args) => cli::run_scene(&args),
        Command::Sweep(args) => cli::sweep(&args),
        Command::ScalingCell {
            problem,
            solver,
            level,
        } => eulerfsi_harness::suites::scaling::cell_command(&problem, &solver, level)
            .map(|line| {
                println!("{line}");
                ExitCode::SUCCESS
            })
            .map_err(Into::into),
    };
    match outcome {
        Ok(code) => code,
        // a closed stdout (`eulerfsi compare … | head -1`) ends the command quietly
        Err(e) if eulerfsi_harness::output::is_broken_pipe(&*e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            let mut source = std::error::Error::source(&*e);
            while let Some(s) = source {
                eprintln!("  caused by: {s}");
                source = s.source();
            }
            // a computation that failed is not refused input
            if cli::is_failed_computation(&*e) {
                ExitCode::from(cli::EXIT_RUN_FAILED)
            } else {
                ExitCode::from(2)
            }
        }
    }
}
