//! The MMS rates on low levels (issue #2): fitted from the computed errors between levels 3
//! and 4 and asserted against the theoretical ones with the floors of the suite
//! (‖u−u_h‖_L2 ≥ 2.85, |u−u_h|_H1 ≥ 1.9, ‖p−p_h‖_L2 ≥ 1.9) and an upper bound of
//! theory + 0.7, which pre-asymptotic Navier–Stokes levels stay under.

use eulerfsi_harness::suites::mms::{self, FlowKind, MeshKind, MmsConfig};
use eulerfsi_harness::suites::Levels;

fn rates(kind: FlowKind, mesh: MeshKind) -> [f64; 3] {
    let mut cfg = MmsConfig::new(kind);
    cfg.levels = Levels { first: 3, last: 4 };
    cfg.meshes = vec![mesh];
    cfg.repeats = 1;
    let r = mms::run(&cfg).expect("suite runs");
    let suffix = match mesh {
        MeshKind::Uniform => "",
        MeshKind::Distorted => "_distorted",
    };
    ["rate_u_l2", "rate_u_h1", "rate_p_l2"]
        .map(|k| r.summary[&format!("{k}{suffix}")].as_f64().unwrap())
}

fn check(kind: FlowKind, mesh: MeshKind) {
    let r = rates(kind, mesh);
    for (rate, (floor, theory)) in r.iter().zip([(2.85, 3.0), (1.9, 2.0), (1.9, 2.0)]) {
        assert!(
            *rate >= floor && *rate <= theory + 0.7,
            "{kind:?} {mesh:?}: rate {rate:.3} outside [{floor}, {}] (all: {r:?})",
            theory + 0.7
        );
    }
}

#[test]
fn stokes_rates_uniform() {
    check(FlowKind::Stokes, MeshKind::Uniform);
}

#[test]
fn stokes_rates_distorted() {
    check(FlowKind::Stokes, MeshKind::Distorted);
}

#[test]
fn navier_stokes_rates_uniform() {
    check(FlowKind::NavierStokes, MeshKind::Uniform);
}

#[test]
fn navier_stokes_rates_distorted() {
    check(FlowKind::NavierStokes, MeshKind::Distorted);
}
