//! A report profile run end to end: every suite's runs ([`Suite::runs`]) merged into its
//! result, the companions, results run separately (`--with`), the report written, and the
//! comparison with the baseline (the committed `reports/` by default).

use std::path::PathBuf;
use std::time::Instant;

use super::info::RunInfo;
use super::render::write_report;
use crate::compare::{compare, load_results, Tolerances};
use crate::progress::duration_text;
use crate::results::{failed_floors, SuiteResult};
use crate::suites::{self, ReportPlan, Suite, SuiteOptions};

/// The committed report, the baseline of every profile (relative to the repository root,
/// where `cargo run` starts).
pub const COMMITTED: &str = "reports";

/// What `eulerfsi report` was asked to do.
#[derive(Debug, Clone)]
pub struct ReportRequest {
    pub plan: ReportPlan,
    /// The report directory (README.md, plots/, results/).
    pub out: PathBuf,
    /// Results to compare with (a report directory or JSON); `None`: [`COMMITTED`], read
    /// before the report is written (the nightly profile writes over it).
    pub baseline: Option<PathBuf>,
    /// Run nothing: re-render the results stored here.
    pub from: Option<PathBuf>,
    /// Results run separately to merge in (or add).
    pub with: Vec<PathBuf>,
    /// Run only these suites (empty: all).
    pub only: Vec<String>,
    /// Notes for the report header (solver, BLAS, …).
    pub notes: Vec<String>,
}

/// How it went: the failed floors and ceilings and the regressions, one line each.
#[derive(Debug, Clone, Default)]
pub struct ReportOutcome {
    pub failures: Vec<String>,
    pub results: Vec<SuiteResult>,
}

/// Every suite of a profile with its runs.
pub type ProfileRuns = Vec<(&'static dyn Suite, Vec<SuiteOptions>)>;

/// The runs of the plan, suite by suite in the report's order: every registered suite, or
/// those named in `only` (an unknown name is an error naming the known ones).
pub fn runs(plan: &ReportPlan, only: &[String]) -> Result<ProfileRuns, String> {
    for name in only {
        if suites::by_name(name).is_none() {
            return Err(format!(
                "--only: unknown suite `{name}`; available: {}",
                suites::names()
            ));
        }
    }
    Ok(suites::ALL
        .iter()
        .copied()
        .filter(|s| only.is_empty() || only.iter().any(|n| n == s.name()))
        .map(|s| (s, s.runs(plan)))
        .collect())
}

/// `levels 3..4, Δt 0.05, 0.025, viscous=gradient`: what one run does beyond the defaults.
pub fn describe(o: &SuiteOptions) -> String {
    let mut parts = Vec::new();
    if let Some(l) = o.levels {
        parts.push(format!("levels {}..{}", l.first, l.last));
    }
    if !o.meshes.is_empty() {
        let m: Vec<&str> = o.meshes.iter().map(|m| m.name()).collect();
        parts.push(format!("mesh {}", m.join(", ")));
    }
    if !o.pressure_bases.is_empty() {
        let b: Vec<&str> = o.pressure_bases.iter().map(|b| b.name()).collect();
        parts.push(format!("pressure basis {}", b.join(", ")));
    }
    if !o.dts.is_empty() {
        let d: Vec<String> = o.dts.iter().map(|d| d.to_string()).collect();
        parts.push(format!("Δt {}", d.join(", ")));
    }
    let variant = crate::suites::area_table::variant_label(&o.elastic_model());
    if !variant.is_empty() {
        parts.push(variant);
    }
    parts.join(", ")
}

/// Runs (or re-reads) the results, writes the report, compares with the baseline.
pub fn run(req: &ReportRequest) -> Result<ReportOutcome, Box<dyn std::error::Error>> {
    let started = Instant::now();
    let baseline_path = req
        .baseline
        .clone()
        .unwrap_or_else(|| PathBuf::from(COMMITTED));
    let baseline = if baseline_path.exists() {
        Some(load_results(&baseline_path)?)
    } else {
        eprintln!(
            "note: no baseline at {}; the report will not compare",
            baseline_path.display()
        );
        None
    };
    let plan = runs(&req.plan, &req.only)?;
    let mut results = Vec::new();
    if let Some(dir) = &req.from {
        // re-render stored results (e.g. to merge heavy runs done since) without running;
        // the derived results (companions) are derived again from the stored ones, so that
        // they follow the current references and labels
        let stored = load_results(dir)?;
        let mut derived: Vec<(usize, Vec<SuiteResult>)> = Vec::new();
        for (i, r) in stored.iter().enumerate() {
            if let Some(suite) = suites::by_name(&r.suite) {
                derived.push((i, suite.companions(r)?));
            }
        }
        let is_derived = |name: &str| {
            derived
                .iter()
                .any(|(_, d)| d.iter().any(|x| x.suite == name))
        };
        for (i, r) in stored.iter().enumerate() {
            if !is_derived(&r.suite) {
                results.push(r.clone());
            }
            // each companion right after the suite it is derived from
            if let Some((_, d)) = derived.iter().find(|(j, _)| *j == i) {
                results.extend(d.iter().cloned());
            }
        }
    } else {
        let n = plan.len();
        for (k, (suite, options)) in plan.iter().enumerate() {
            let suite_started = Instant::now();
            let mut merged: Option<SuiteResult> = None;
            for o in options {
                eprintln!(
                    "running {} ({}/{n}, {} profile): {}",
                    suite.name(),
                    k + 1,
                    req.plan.profile,
                    describe(o)
                );
                let r = suite.run(o)?;
                match &mut merged {
                    None => merged = Some(r),
                    Some(into) => {
                        if !suite.merge(into, &r) {
                            return Err(format!(
                                "{}: the profile runs it {} times, but its results cannot be merged",
                                suite.name(),
                                options.len()
                            )
                            .into());
                        }
                    }
                }
            }
            let Some(mut r) = merged else { continue };
            r.set_bounds(suite.bounds(&r));
            let companions = suite.companions(&r)?;
            eprintln!(
                "finished {} in {} ({} rows)",
                suite.name(),
                duration_text(suite_started.elapsed().as_secs_f64()),
                r.rows.len()
            );
            results.push(r);
            results.extend(companions);
        }
    }
    // a folder stands for its `*.json` results (the cells of `eulerfsi sweep run`)
    let mut with = Vec::new();
    for path in &req.with {
        if path.is_dir() {
            let mut files: Vec<PathBuf> = std::fs::read_dir(path)
                .map_err(|e| format!("--with {}: cannot read: {e}", path.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|x| x == "json"))
                .collect();
            files.sort();
            with.extend(files);
        } else {
            with.push(path.clone());
        }
    }
    for path in &with {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("--with {}: cannot read: {e}", path.display()))?;
        let other = SuiteResult::from_json(&text)
            .map_err(|e| format!("--with {}: not a suite result: {e}", path.display()))?;
        match results.iter_mut().find(|r| r.suite == other.suite) {
            Some(r) => {
                let suite = suites::by_name(&r.suite);
                if !suite.is_some_and(|s| s.merge(r, &other)) {
                    return Err(format!(
                        "--with {}: suite `{}` was run by this report already, and its results \
                         cannot be merged (area-table and the MMS suites can)",
                        path.display(),
                        other.suite
                    )
                    .into());
                }
                if let Some(s) = suite {
                    r.set_bounds(s.bounds(r));
                }
            }
            None => {
                // a suite run separately (`verify --json`) is judged by its own bounds here
                let mut other = other;
                if let Some(s) = suites::by_name(&other.suite) {
                    other.set_bounds(s.bounds(&other));
                }
                results.push(other)
            }
        }
    }
    let mut info = RunInfo::collect();
    if let Some(dir) = &req.from {
        // nothing ran: the header must not describe this binary's runs
        info = info.with_note(format!(
            "Re-rendered from the stored results in `{}`: no suite was run by this report; \
             each section names the commit, machine and date of its results.",
            dir.display()
        ));
        for note in req
            .notes
            .iter()
            .filter(|n| n.contains("UMFPACK is not built"))
        {
            info = info.with_note(note.clone());
        }
    } else {
        info = info.with_note(format!(
            "Profile `{}`{}.",
            req.plan.profile,
            if req.plan.is_quick() {
                ": every suite on low levels, minutes (`eulerfsi report --profile nightly` \
                 runs the full set)"
            } else {
                ": every suite on its full levels"
            }
        ));
        for note in &req.notes {
            info = info.with_note(note.clone());
        }
    }
    write_report(&results, baseline.as_deref(), &req.out, &info)
        .map_err(|e| format!("cannot write the report to {}: {e}", req.out.display()))?;
    eprintln!(
        "report written to {} in {}",
        req.out.join("README.md").display(),
        duration_text(started.elapsed().as_secs_f64())
    );
    let mut failures = results.iter().flat_map(failed_floors).collect::<Vec<_>>();
    if let Some(base) = &baseline {
        let cmp = compare(base, &results, &Tolerances::default());
        failures.extend(cmp.regressions().iter().map(|r| format!("regression: {r}")));
    }
    Ok(ReportOutcome { failures, results })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::suites::Profile;

    #[test]
    fn the_quick_profile_runs_every_registered_suite() {
        let plan = runs(&ReportPlan::new(Profile::Quick), &[]).unwrap();
        let planned: Vec<&str> = plan.iter().map(|(s, _)| s.name()).collect();
        for s in suites::ALL {
            assert!(
                planned.contains(&s.name()),
                "the quick profile leaves out `{}`",
                s.name()
            );
            let (_, options) = plan.iter().find(|(p, _)| p.name() == s.name()).unwrap();
            assert!(!options.is_empty(), "`{}` has no run", s.name());
        }
        assert_eq!(planned.len(), suites::ALL.len());
    }

    #[test]
    fn the_nightly_profile_has_the_recent_additions() {
        let plan = runs(&ReportPlan::new(Profile::Nightly), &[]).unwrap();
        let of = |name: &str| {
            plan.iter()
                .find(|(s, _)| s.name() == name)
                .unwrap()
                .1
                .clone()
        };
        let rest = of("rest-state");
        assert_eq!(rest[0].levels.map(|l| (l.first, l.last)), Some((3, 5)));
        let area = of("area-table");
        let described: Vec<String> = area.iter().map(describe).collect();
        for needle in [
            "levels 3..6",
            "levels 3..4, Δt 0.05, 0.025, 0.0125",
            "levels 3..4, viscous=gradient",
            "levels 3..4, b=supg(1)",
            "levels 3..4, b=sd(1)",
        ] {
            assert!(
                described.iter().any(|d| d == needle),
                "{needle}: {described:?}"
            );
        }
        let mms = of("mms-stokes");
        assert!(
            mms.iter()
                .any(|o| describe(o) == "levels 2..7, mesh trapezoid, pressure basis mapped"),
            "{:?}",
            mms.iter().map(describe).collect::<Vec<_>>()
        );
    }

    #[test]
    fn only_runs_the_named_suites_and_rejects_unknown_names() {
        let plan = ReportPlan::new(Profile::Quick);
        let some = runs(&plan, &["dfg-2d1".into(), "mms-ns".into()]).unwrap();
        let names: Vec<&str> = some.iter().map(|(s, _)| s.name()).collect();
        assert_eq!(names, ["mms-ns", "dfg-2d1"], "in the report's order");
        let Err(e) = runs(&plan, &["nope".into()]) else {
            panic!("an unknown suite is an error")
        };
        assert!(
            e.contains("unknown suite `nope`") && e.contains("mms-stokes"),
            "{e}"
        );
    }
}
