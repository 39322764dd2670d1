//! Periodic boundaries (`fem::periodic`, identified in the dof map): a periodic channel
//! driven by a body force gives Poiseuille flow exactly (it lies in Q2/P1disc), a periodic
//! manufactured Stokes solution converges at the optimal rate (so the coupling across the
//! seam is right, not only invisible), a disk carried once across a periodic box comes back,
//! VTK output draws both sides, and a pair that does not match is a one-line error.

use std::path::PathBuf;

use eulerfsi::fem::cell_map::CellGeometry;
use eulerfsi::fem::dofmap::Field;
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::fem::norms::{field_error, ExactScalar};
use eulerfsi::fem::quadrature::QuadratureRule;
use eulerfsi::flow::boundary::VelocityBc;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::linsolve::faer_lu::FaerLu;
use eulerfsi::newton::NewtonSettings;
use eulerfsi_harness::scene::load_str;
use eulerfsi_harness::scene::run::{run, RunOptions};

fn scratch_dir(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("eulerfsi-periodic-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn options(out: &std::path::Path) -> RunOptions {
    RunOptions {
        out: out.to_path_buf(),
        progress: false,
        verbose: false,
    }
}

fn periodic_channel(level: usize) -> QuadMesh {
    let mut m = QuadMesh::rectangle([0.0, 2.0], [0.0, 1.0], 2, 1);
    m.set_periodic("left", "right").unwrap();
    m.refined(level)
}

fn walls() -> Vec<(&'static str, VelocityBc<'static>)> {
    static ZERO: fn([f64; 2], f64) -> [f64; 2] = |_, _| [0.0, 0.0];
    vec![
        ("bottom", VelocityBc::Dirichlet(&ZERO)),
        ("top", VelocityBc::Dirichlet(&ZERO)),
    ]
}

/// ‖u − u_exact‖_L2 (both components) of a flow solution.
fn velocity_l2_error(
    mesh: &QuadMesh,
    dofs: &eulerfsi::fem::dofmap::DofMap,
    x: &[f64],
    exact: &(dyn Fn([f64; 2]) -> [f64; 2] + Sync),
) -> f64 {
    let geo = CellGeometry::new(mesh, QuadratureRule::gauss_square(5));
    let mut sum = 0.0;
    for (i, f) in [Field::U1, Field::U2].into_iter().enumerate() {
        let value = |p: [f64; 2]| exact(p)[i];
        let e = field_error(
            dofs,
            &geo,
            x,
            f.name(),
            &ExactScalar {
                value: &value,
                gradient: None,
            },
        );
        sum += e.l2 * e.l2;
    }
    sum.sqrt()
}

/// Navier–Stokes in a channel periodic in x between no-slip walls, driven by f = (1, 0):
/// u = (y(1−y)/(2ν), 0), p constant. No inflow condition anywhere. The exact solution is in
/// Q2/P1disc, so the discrete one is it to round-off at every level (the pressure is pinned,
/// every non-periodic part being Dirichlet, and shifted to zero mean).
#[test]
fn a_periodic_channel_gives_poiseuille_flow_exactly() {
    let nu = 0.1;
    let force = |_: [f64; 2]| [1.0, 0.0];
    let exact = |p: [f64; 2]| [p[1] * (1.0 - p[1]) / (2.0 * nu), 0.0];
    for level in 1..=3 {
        let mesh = periodic_channel(level);
        let flow = SteadyFlow {
            nu,
            convection: true,
            viscous: ViscousForm::Gradient,
            forcing: Some(&force),
            boundary: walls(),
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let sol = flow.solve(&mesh, &mut FaerLu::new()).unwrap();
        assert!(sol.disc.pinned_pressure.is_some(), "level {level}");
        let e = velocity_l2_error(&mesh, sol.dofs(), &sol.x, &exact);
        let p = sol.dofs().get(Field::P).unwrap();
        let p_max = sol.x[p.range()].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        eprintln!(
            "periodic Poiseuille level {level}: ‖u − u_exact‖ = {e:.2e}, max|p| = {p_max:.2e}"
        );
        assert!(e < 1e-11, "level {level}: {e:e}");
        assert!(p_max < 1e-10, "level {level}: {p_max:e}");
        // one dof per node pair: the right side has no nodes of its own
        let side = (1usize << (level + 1)) + 1;
        let natural = sol.dofs().periodic.as_ref().unwrap().node_of.len();
        assert_eq!(natural - sol.dofs().n_q2_nodes, side);
    }
}

/// A manufactured Stokes solution periodic in x (period 2) between no-slip walls: stream
/// function ψ = sin(πx) y²(1−y)², p = cos(πx)(y − ½), f = −νΔu + ∇p with ν = 1. The L2
/// velocity error must fall as h³ (Q2): a seam coupled wrongly would leave an O(1) error
/// there.
#[test]
fn a_periodic_manufactured_stokes_solution_converges_at_third_order() {
    use std::f64::consts::PI;
    let g = |y: f64| {
        [
            y * y * (1.0 - y) * (1.0 - y),
            2.0 * y - 6.0 * y * y + 4.0 * y * y * y,
            2.0 - 12.0 * y + 12.0 * y * y,
            -12.0 + 24.0 * y,
        ]
    };
    let exact = move |p: [f64; 2]| {
        let [g0, g1, ..] = g(p[1]);
        [(PI * p[0]).sin() * g1, -PI * (PI * p[0]).cos() * g0]
    };
    let force = move |p: [f64; 2]| {
        let [g0, g1, g2, g3] = g(p[1]);
        let (s, c) = (PI * p[0]).sin_cos();
        let lap_u1 = s * (g3 - PI * PI * g1);
        let lap_u2 = -PI * c * (g2 - PI * PI * g0);
        [-lap_u1 - PI * s * (p[1] - 0.5), -lap_u2 + c]
    };
    let mut errors = Vec::new();
    for level in 2..=4 {
        let mesh = periodic_channel(level);
        let flow = SteadyFlow {
            nu: 1.0,
            convection: false,
            viscous: ViscousForm::Gradient,
            forcing: Some(&force),
            boundary: walls(),
            time: 0.0,
            quadrature: 3,
            newton: NewtonSettings::default(),
        };
        let sol = flow.solve(&mesh, &mut FaerLu::new()).unwrap();
        errors.push(velocity_l2_error(&mesh, sol.dofs(), &sol.x, &exact));
    }
    let rates: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    eprintln!("periodic MMS ‖u − u_h‖: {errors:.3?}, rates {rates:.3?}");
    assert!(rates.iter().all(|&r| r > 2.85), "{errors:?} → {rates:?}");
}

const PERIODIC_BOX: &str = r#"
description = "a disk carried once across a box periodic in x"
level = 4
[mesh]
geometry = "rectangle"
x = [0, 2]
y = [0, 1]
cells = [2, 1]
periodic = ["left", "right"]
[physics]
model = "transport"
[velocity]
u = ["1", "0"]
[[solid]]
centre = [0.5, 0.5]
radius = 0.25
[time]
scheme = "cn"
dt = 0.015625
t-end = 2
[output]
every = 64
fields = ["phi"]
[[diagnostics]]
type = "shape"
"#;

/// The first and last rows of a transport run, as the values of `columns`.
fn first_and_last<const N: usize>(
    scene_text: &str,
    tag: &str,
    columns: [&str; N],
) -> ([f64; N], [f64; N], PathBuf) {
    let scene = load_str(scene_text, tag, &format!("{tag}.toml"), None, &[]).unwrap();
    let out = scratch_dir(tag);
    let summary = run(&scene, &options(&out)).unwrap();
    assert!(summary.failure.is_none(), "{:?}", summary.failure);
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&summary.json).unwrap()).unwrap();
    let rows = doc["rows"].as_array().unwrap();
    let v = |r: &serde_json::Value| {
        columns.map(|k| r[k].as_f64().unwrap_or_else(|| panic!("{tag}: {k} in {r}")))
    };
    (v(&rows[0]), v(rows.last().unwrap()), out)
}

/// One period of uniform transport, u = (1, 0) over the box [0, 2] × [0, 1] periodic in x:
/// the disk (r = 0.25 at (0.5, 0.5)) leaves through the right side, enters through the left
/// and is back at t = 2. Level 4 (h = 1/16), 128 CN steps (CFL 0.25), Galerkin, no
/// reinitialisation; φ starts as the distance on the periodic domain (to the disk and its
/// images). The reference without a seam: the box unrolled to five periods, [−4, 6], with
/// the disk and its images (at −3.5, −1.5, 0.5, 2.5, 4.5), the middle one carried from 0.5
/// to 2.5 (`type = "solids"`): the same φ, the same distance, no identified nodes. The
/// periodic run matches it to 0.028 % of A and 6.5e-5 in the centroid (bounds 0.05 % and
/// 1e-4); with three periods ([−2, 4]) the difference was 0.095 % and 1.2e-4, so what is
/// left is the unrolled run's own inflow and outflow, not the seam. Both come back within
/// 1.5 % area and 0.01 (h/6) of the start (periodic: −0.22 %, 7.9e-4).
#[test]
fn a_disk_carried_once_across_a_periodic_box_comes_back() {
    let (first, last, out) = first_and_last(PERIODIC_BOX, "periodic-box", ["area", "cx", "cy"]);
    let area_change = 100.0 * (last[0] - first[0]) / first[0];
    let drift = (last[1] - first[1]).hypot(last[2] - first[2]);
    eprintln!(
        "periodic box, one period: area {:.6} → {:.6} ({area_change:+.3} %), centroid ({:.5}, {:.5}) → ({:.5}, {:.5}), drift {drift:.2e}",
        first[0], last[0], first[1], first[2], last[1], last[2]
    );
    let disks: String = [-3.5, -1.5, 0.5, 2.5, 4.5]
        .map(|x| format!("[[solid]]\ncentre = [{x}, 0.5]\nradius = 0.25\n"))
        .concat();
    let long = PERIODIC_BOX
        .replace("x = [0, 2]", "x = [-4, 6]")
        .replace("cells = [2, 1]", "cells = [10, 1]")
        .replace("periodic = [\"left\", \"right\"]\n", "")
        .replace("[[solid]]\ncentre = [0.5, 0.5]\nradius = 0.25\n", &disks)
        .replace("type = \"shape\"", "type = \"solids\"");
    let (lfirst, llast, lout) = first_and_last(&long, "long-box", ["area_3", "cx_3", "cy_3"]);
    let l_change = 100.0 * (llast[0] - lfirst[0]) / lfirst[0];
    let l_drift = (llast[1] - 2.0 - lfirst[1]).hypot(llast[2] - lfirst[2]);
    let seam_centroid = (last[1] - (llast[1] - 2.0)).hypot(last[2] - llast[2]);
    eprintln!(
        "five periods without seam, same distance: area change {l_change:+.4} %, drift {l_drift:.2e}; periodic − unrolled: area {:.2e} %, centroid {seam_centroid:.2e}",
        area_change - l_change
    );
    let _ = std::fs::remove_dir_all(&lout);
    assert!(
        (area_change - l_change).abs() < 0.05,
        "{area_change} vs {l_change}"
    );
    assert!(seam_centroid < 1e-4, "{seam_centroid}");
    assert!(area_change.abs() < 1.5, "{area_change}");
    assert!(drift < 0.01, "{drift}");

    // VTK: the nodes of both sides are written, each at its own position
    let vtu = std::fs::read_dir(&out)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|e| e == "vtu"))
        .unwrap();
    let grid = eulerfsi_tests::vtu::read_vtu(&vtu).unwrap();
    let n = (1usize << 5) + 1; // Q2 nodes per unit length at level 4 on 2 × 1 cells
    assert_eq!(grid.points.len(), (2 * (n - 1) + 1) * n);
    assert!(grid.points.iter().any(|p| p[0] == 2.0));
    let _ = std::fs::remove_dir_all(&out);
}

/// A pair whose nodes do not match is a one-line error naming the file and the key: the
/// two circles of an annulus (as many nodes, but no translation maps one onto the other),
/// and two sides with different node counts. A periodic part takes no condition.
#[test]
fn a_periodic_pair_that_does_not_match_is_a_one_line_error() {
    let annulus = PERIODIC_BOX
        .replace("geometry = \"rectangle\"", "geometry = \"annulus\"")
        .replace(
            "x = [0, 2]\ny = [0, 1]\ncells = [2, 1]",
            "r-inner = 0.3\nr-outer = 0.5",
        )
        .replace(
            "periodic = [\"left\", \"right\"]",
            "periodic = [\"inner\", \"outer\"]",
        );
    let e = load_str(&annulus, "bad", "bad.toml", None, &[])
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("bad.toml: mesh.periodic: the node ("), "{e}");
    assert!(e.contains("has no partner on part \"inner\""), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    let counts = PERIODIC_BOX.replace(
        "periodic = [\"left\", \"right\"]",
        "periodic = [\"left\", \"top\"]",
    );
    let e = load_str(&counts, "bad", "bad.toml", None, &[])
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("bad.toml: mesh.periodic: parts \"left\" and \"top\""),
        "{e}"
    );
    let flow = r#"
level = 1
[mesh]
geometry = "rectangle"
x = [0, 2]
y = [0, 1]
periodic = ["left", "right"]
[physics]
model = "stokes"
nu = 1
[boundary]
left = { type = "no-slip" }
top = { type = "no-slip" }
bottom = { type = "no-slip" }
"#;
    let e = load_str(flow, "f", "f.toml", None, &[])
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("f.toml: boundary.left: "), "{e}");
}
