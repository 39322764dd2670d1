//! The verification suites (SPEC §5), each registered once in [`ALL`]: `eulerfsi verify`,
//! the report profiles and the report's rendering all go through the [`Suite`] trait
//! (`suite.rs`), so a new suite is a module and one line here.

pub mod area_table;
pub mod dfg;
pub mod dfg_2d2;
pub mod jacobian_check;
pub mod level_set;
pub mod lu_crosscheck;
pub mod manufactured;
pub mod mms;
pub mod particle_races;
pub mod rest_state;
pub mod scaling;
pub mod shear_sweeps;
pub mod speed;
pub mod stability_map;
pub mod suite;
pub mod theta_order;

pub use suite::{ElasticOptions, Profile, ReportPlan, Suite, SuiteOptions};

// Where these lived before the layering (suites, scenes and the report share them); kept
// so that `suites::Levels` and `suites::cylinder_shear` still name them.
pub use crate::common::{HarnessError, Levels};
pub use crate::setups::cylinder_shear;

/// Every suite, in the order of the report.
pub static ALL: [&dyn Suite; 15] = [
    &mms::MmsStokes,
    &mms::MmsNavierStokes,
    &lu_crosscheck::LuCrosscheck,
    &theta_order::ThetaOrder,
    &dfg::Dfg2d1,
    &dfg_2d2::Dfg2d2,
    &jacobian_check::JacobianCheck,
    &rest_state::RestState,
    &level_set::LevelSetArea,
    &area_table::AreaTable,
    &shear_sweeps::ShearSweeps,
    &particle_races::CouetteRace,
    &particle_races::TwoBallsShear,
    &stability_map::StabilityMap,
    &scaling::Scaling,
];

/// The suite of this name.
pub fn by_name(name: &str) -> Option<&'static dyn Suite> {
    ALL.iter().copied().find(|s| s.name() == name)
}

/// The names of every suite, comma-separated (for error messages and help).
pub fn names() -> String {
    ALL.iter().map(|s| s.name()).collect::<Vec<_>>().join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_suite_is_registered_once_and_every_profile_runs_it() {
        let mut seen = std::collections::BTreeSet::new();
        for s in ALL {
            assert!(seen.insert(s.name()), "{} registered twice", s.name());
            assert!(!s.description().is_empty(), "{}", s.name());
            assert!(std::ptr::eq(by_name(s.name()).unwrap(), s));
            for p in Profile::ALL {
                let runs = s.runs(&ReportPlan::new(p));
                assert!(
                    !runs.is_empty(),
                    "{} has no run in the {p} profile",
                    s.name()
                );
                for r in &runs {
                    let l = r.levels.expect("a report run states its levels");
                    assert!(l.first <= l.last, "{}: {l:?}", s.name());
                }
            }
        }
        assert!(by_name("no-such-suite").is_none());
    }

    #[test]
    fn the_quick_profile_stays_below_the_nightly_one() {
        // the quick profile's levels never exceed the nightly profile's, suite by suite
        let (q, n) = (
            ReportPlan::new(Profile::Quick),
            ReportPlan::new(Profile::Nightly),
        );
        for s in ALL {
            let finest = |p: &ReportPlan| {
                s.runs(p)
                    .iter()
                    .filter_map(|r| r.levels.map(|l| l.last))
                    .max()
                    .unwrap()
            };
            assert!(finest(&q) <= finest(&n), "{}", s.name());
        }
    }
}
