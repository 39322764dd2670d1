use eulerfsi_harness::suites::mms::{self, FlowKind, MmsConfig};
fn main() {
    let kind = if std::env::args().nth(1).as_deref() == Some("ns") { FlowKind::NavierStokes } else { FlowKind::Stokes };
    let mut cfg = MmsConfig::new(kind);
    cfg.levels = std::env::args().nth(2).unwrap_or("2..5".into()).parse().unwrap();
    cfg.verbose = true;
    cfg.repeats = 1;
    let r = mms::run(&cfg).unwrap();
    println!("{}", serde_json::to_string_pretty(&r.summary).unwrap());
}
