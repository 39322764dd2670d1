//! θ-scheme orders on a small case: the exact solution lies in Q2/P1disc in
//! space, so the error at T is the time error alone; orders fitted from 5 and 10 steps to
//! T = 1 must reach BE ≥ 0.9, CN ≥ 1.9, FS ≥ 1.9 (and stay below order + 0.5).

use eulerfsi::time::scheme::TimeScheme;
use eulerfsi_harness::suites::theta_order::{run, ThetaOrderConfig};

#[test]
fn theta_schemes_reach_their_orders() {
    let cfg = ThetaOrderConfig {
        level: 1,
        steps: vec![5, 10],
        ..ThetaOrderConfig::default()
    };
    let r = run(&cfg).expect("suite runs");
    for s in [
        TimeScheme::BackwardEuler,
        TimeScheme::CrankNicolson,
        TimeScheme::FractionalStep,
    ] {
        let order = r.summary[&format!("order_{}", s.name())].as_f64().unwrap();
        assert!(
            order >= s.order() - 0.1 && order <= s.order() + 0.5,
            "{s:?}: order {order:.3}"
        );
    }
}
