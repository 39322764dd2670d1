//! The MMS rates on low levels: fitted from the computed errors between levels 3
//! and 4 and asserted against the theoretical ones with the floors of the suite
//! (‖u−u_h‖_L2 ≥ 2.85, |u−u_h|_H1 ≥ 1.9, ‖p−p_h‖_L2 ≥ 1.9) and an upper bound of
//! theory + 0.7, which pre-asymptotic Navier–Stokes levels stay under.

use eulerfsi::fem::element::PressureBasis;
use eulerfsi_harness::suites::mms::{self, FlowKind, MeshKind, MmsConfig, RATE_FLOORS};
use eulerfsi_harness::suites::Levels;

/// The observed rates (u L2, u H1, p L2) between the two finest of `levels`.
fn rates(kind: FlowKind, mesh: MeshKind, basis: PressureBasis, levels: Levels) -> [f64; 3] {
    let mut cfg = MmsConfig::new(kind);
    cfg.levels = levels;
    cfg.meshes = vec![mesh];
    cfg.pressure_bases = vec![basis];
    cfg.repeats = 1;
    let r = mms::run(&cfg).expect("suite runs");
    let suffix = mms::summary_suffix(mesh, basis);
    ["rate_u_l2", "rate_u_h1", "rate_p_l2"]
        .map(|k| r.summary[&format!("{k}{suffix}")].as_f64().unwrap())
}

fn check(kind: FlowKind, mesh: MeshKind) {
    let r = rates(
        kind,
        mesh,
        PressureBasis::NonParametric,
        Levels { first: 3, last: 4 },
    );
    for (rate, (floor, theory)) in r.iter().zip(RATE_FLOORS.into_iter().zip([3.0, 2.0, 2.0])) {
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
fn stokes_rates_trapezoid() {
    check(FlowKind::Stokes, MeshKind::Trapezoid);
}

#[test]
fn navier_stokes_rates_uniform() {
    check(FlowKind::NavierStokes, MeshKind::Uniform);
}

#[test]
fn navier_stokes_rates_distorted() {
    check(FlowKind::NavierStokes, MeshKind::Distorted);
}

#[test]
fn navier_stokes_rates_trapezoid() {
    check(FlowKind::NavierStokes, MeshKind::Trapezoid);
}

/// The trapezoid mesh stays non-affine at every level, so it separates the two P1disc
/// pressure bases (SPEC §2; Arnold, Boffi & Falk 2002): between levels 4 and 5 the
/// non-parametric one keeps the optimal rates (measured 3.01 / 2.00 / 2.10 for Stokes) and
/// the mapped one loses the pressure rate (measured ‖p − p_h‖ rate 1.23, tending to 1 on
/// finer levels: 1.06 between 5 and 6). The bound 1.5 for the mapped basis is one the
/// non-parametric basis fails by a wide margin, so the test shows the mesh can tell them
/// apart, the gate the distorted mesh (mapped: 2.03) cannot give.
#[test]
fn stokes_mapped_pressure_loses_its_rate_on_trapezoids() {
    let levels = Levels { first: 3, last: 5 };
    let np = rates(
        FlowKind::Stokes,
        MeshKind::Trapezoid,
        PressureBasis::NonParametric,
        levels,
    );
    let mapped = rates(
        FlowKind::Stokes,
        MeshKind::Trapezoid,
        PressureBasis::Mapped,
        levels,
    );
    for (rate, floor) in np.iter().zip(RATE_FLOORS) {
        assert!(
            *rate >= floor,
            "non-parametric: {np:?} below {RATE_FLOORS:?}"
        );
    }
    const MAPPED_P_RATE_CEILING: f64 = 1.5;
    assert!(
        mapped[2] <= MAPPED_P_RATE_CEILING,
        "mapped basis: ‖p − p_h‖ rate {:.3} above {MAPPED_P_RATE_CEILING} (all {mapped:?}; \
         non-parametric {np:?})",
        mapped[2]
    );
    assert!(np[2] > MAPPED_P_RATE_CEILING + 0.4);
}

/// The same for Navier–Stokes at ν = 0.01, where the pressure error of the mapped basis
/// pollutes the velocity: between levels 4 and 5 |u − u_h|_H1 converges at 0.98 (and
/// ‖u − u_h‖_L2 at 1.97) against 2.28 (3.24) with the non-parametric basis.
#[test]
fn navier_stokes_mapped_pressure_loses_the_velocity_rate_on_trapezoids() {
    let levels = Levels { first: 3, last: 5 };
    let np = rates(
        FlowKind::NavierStokes,
        MeshKind::Trapezoid,
        PressureBasis::NonParametric,
        levels,
    );
    let mapped = rates(
        FlowKind::NavierStokes,
        MeshKind::Trapezoid,
        PressureBasis::Mapped,
        levels,
    );
    for (rate, floor) in np.iter().zip(RATE_FLOORS) {
        assert!(
            *rate >= floor,
            "non-parametric: {np:?} below {RATE_FLOORS:?}"
        );
    }
    const MAPPED_H1_RATE_CEILING: f64 = 1.4;
    assert!(
        mapped[1] <= MAPPED_H1_RATE_CEILING,
        "mapped basis: |u − u_h|_H1 rate {:.3} above {MAPPED_H1_RATE_CEILING} (all {mapped:?}; \
         non-parametric {np:?})",
        mapped[1]
    );
    assert!(np[1] > MAPPED_H1_RATE_CEILING + 0.4);
}
