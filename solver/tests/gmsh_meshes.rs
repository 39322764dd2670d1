//! Gmsh meshes of a rectangle with a hole, written by Gmsh 4.15 itself
//! (`tests/data/gmsh/generate.py`): the domain follows the hole's circle, with the file's
//! second-order nodes or with the exact circle attached to the physical group, and every
//! encoding (ASCII and binary, format 2.2 and 4.1) gives the same mesh.
//!
//! `cargo test -p eulerfsi --test gmsh_meshes -- --nocapture --test-threads 1` prints the
//! area tables.
//!
//! The areas are those of the domain the solver integrates over, Σ ∫ |det J| of the
//! isoparametric Q2 cell maps. Theory for their error, h the size of the cells on the hole:
//! the polygon of nodes on the circle (first-order cells, no curve) misses the circular
//! segments, O(h²); the Q2 cells' boundary is the quadratic interpolant of the circle, whose
//! error u(u − h/2)(u − h) f'''/6 + O(h⁴) has its leading term odd about each edge's
//! midpoint, so the enclosed area is off by O(h⁴) only (the area is Simpson's rule applied to
//! the curve).

use std::path::PathBuf;

use eulerfsi::fem::cell_map::CellGeometry;
use eulerfsi::fem::mesh::{Curve, QuadMesh};
use eulerfsi::fem::quadrature::QuadratureRule;
use eulerfsi::io::gmsh::read_msh;

/// [0, 2] × [0, 1] less the disk of radius 0.2 around (1, 0.5).
const EXACT_AREA: f64 = 2.0 - std::f64::consts::PI * 0.04;

const CIRCLE: Curve = Curve::Circle {
    centre: [1.0, 0.5],
    radius: 0.2,
};

const ENCODINGS: [(&str, &str); 4] = [
    ("2.2", "ascii"),
    ("2.2", "binary"),
    ("4.1", "ascii"),
    ("4.1", "binary"),
];

/// File resolutions r = 0, 1, 2 in tests/data/gmsh: 3·2^r cells on each quarter of the hole.
const RESOLUTIONS: usize = 3;

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/gmsh")
        .join(name)
}

/// The holed rectangle at file resolution r, element order `order`.
fn holed_rectangle(r: usize, order: usize, version: &str, encoding: &str) -> QuadMesh {
    let name = format!("holed_rectangle_r{r}_o{order}_v{version}_{encoding}.msh");
    read_msh(&path(&name)).unwrap_or_else(|e| panic!("{e}"))
}

/// The area of the domain the solver integrates over: Σ ∫ |det J| of the isoparametric cell
/// maps, by the 3 × 3 Gauss rule (exact: det J of a Q2 map has degree ≤ 3 in each variable).
fn area(mesh: &QuadMesh) -> f64 {
    let g = CellGeometry::new(mesh, QuadratureRule::gauss_square(3));
    (0..mesh.n_cells())
        .flat_map(|c| g.cell(c).iter().map(|p| p.jxw))
        .sum()
}

/// Prints the table (level, cells, area, error, rate) of meshes whose h halves from one to
/// the next and returns the errors.
fn table(title: &str, level: &str, meshes: impl Iterator<Item = QuadMesh>) -> Vec<f64> {
    println!(
        "\n{title}\n{level:>5}  {:>7}  {:>17}  {:>9}  {:>5}",
        "cells", "area", "error", "rate"
    );
    let mut errors: Vec<f64> = Vec::new();
    for (k, m) in meshes.enumerate() {
        let a = area(&m);
        let e = (a - EXACT_AREA).abs();
        let rate = errors.last().map(|&e0| format!("{:>5.2}", (e0 / e).log2()));
        println!(
            "{k:>5}  {:>7}  {a:>17.15}  {e:>9.3e}  {}",
            m.n_cells(),
            rate.unwrap_or_default()
        );
        errors.push(e);
    }
    errors
}

/// The exponent k of e ≈ C h^k, h ∝ 2^−level: the least-squares slope of −log2 e.
fn fitted_rate(errors: &[f64]) -> f64 {
    let n = errors.len() as f64;
    let xs: Vec<f64> = (0..errors.len()).map(|l| l as f64).collect();
    let ys: Vec<f64> = errors.iter().map(|e| -e.log2()).collect();
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

fn assert_rate(errors: &[f64], expected: f64, tolerance: f64, what: &str) {
    let k = fitted_rate(errors);
    assert!(
        (k - expected).abs() <= tolerance,
        "{what}: fitted rate {k:.3}, expected {expected} ± {tolerance} (errors {errors:?})"
    );
}

/// Largest distance between corresponding points of two meshes' geometry (vertices, edge
/// and centre nodes); panics unless the topology is the same.
fn geometry_difference(a: &QuadMesh, b: &QuadMesh) -> f64 {
    assert_eq!(a.cells, b.cells);
    assert_eq!(a.edges, b.edges);
    assert_eq!(a.edge_boundary, b.edge_boundary);
    assert_eq!(a.boundary_parts, b.boundary_parts);
    assert_eq!(a.geometry_nodes.is_some(), b.geometry_nodes.is_some());
    let points = |m: &QuadMesh| -> Vec<[f64; 2]> {
        let mut p = m.vertices.clone();
        if let Some(g) = &m.geometry_nodes {
            p.extend(&g.edge);
            p.extend(&g.centre);
        }
        p
    };
    points(a)
        .iter()
        .zip(points(b))
        .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn every_encoding_gives_the_same_mesh() {
    for r in 0..RESOLUTIONS {
        for order in [1, 2] {
            let meshes: Vec<QuadMesh> = ENCODINGS
                .iter()
                .map(|(v, enc)| holed_rectangle(r, order, v, enc))
                .collect();
            let [ascii22, binary22, ascii41, binary41] = &meshes[..] else {
                unreachable!()
            };
            let what = format!("r{r}, order {order}");
            // binary files hold the doubles themselves: bit for bit the same mesh
            assert_eq!(geometry_difference(binary22, binary41), 0.0, "{what}");
            // Gmsh's ASCII holds 16 significant digits (%.16g), one fewer than a double needs
            // to round-trip: coordinates in [0, 2] agree to half a unit in the 16th digit
            assert_eq!(geometry_difference(ascii22, ascii41), 0.0, "{what}");
            let d = geometry_difference(ascii41, binary41);
            assert!(d <= 1e-15, "{what}: ASCII and binary differ by {d:e}");
            assert_eq!(binary41.geometry_nodes.is_some(), order == 2, "{what}");
            let names: Vec<&str> = binary41
                .boundary_parts
                .iter()
                .map(|p| p.name.as_str())
                .collect();
            assert_eq!(names, ["cylinder", "wall", "inflow", "outflow"]);
        }
    }
}

#[test]
fn without_a_curve_first_order_files_converge_at_second_and_second_order_files_at_fourth_order() {
    for (v, enc) in ENCODINGS {
        // h halves from one file to the next
        let polygon = table(
            &format!("first-order files, {v} {enc}, file resolution r"),
            "r",
            (0..RESOLUTIONS).map(|r| holed_rectangle(r, 1, v, enc)),
        );
        assert_rate(&polygon, 2.0, 0.05, "first order");
        let quadratic = table(
            &format!("second-order files, {v} {enc}, file resolution r"),
            "r",
            (0..RESOLUTIONS).map(|r| holed_rectangle(r, 2, v, enc)),
        );
        assert_rate(&quadratic, 4.0, 0.05, "second order");
    }
}

#[test]
fn refinement_keeps_the_curve_of_the_second_order_nodes() {
    for (v, enc) in ENCODINGS {
        let coarse = holed_rectangle(0, 2, v, enc);
        let errors = table(
            &format!("second-order file r0, {v} {enc}, refined"),
            "level",
            (0..4).map(|l| coarse.refined(l)),
        );
        // refinement subdivides the file's Q2 cells: the domain stays the file's, bounded
        // by the quadratics through its nodes (a polygon of the refined nodes would lose
        // area like h² instead)
        for (l, e) in errors.iter().enumerate() {
            assert!(
                (e - errors[0]).abs() < 1e-13,
                "{v} {enc} level {l}: error {e:e}, level 0 {:e}",
                errors[0]
            );
        }
        // the first refinement's new hole vertices are the file's edge nodes, on the circle
        let fine = coarse.refined(1);
        let cylinder = fine.boundary_part("cylinder").unwrap();
        let g = coarse.geometry_nodes.as_ref().unwrap();
        for e in 0..fine.edges.len() {
            if fine.edge_boundary[e] != Some(cylinder) {
                continue;
            }
            for v in fine.edges[e] {
                let p = fine.vertices[v];
                let r = (p[0] - 1.0).hypot(p[1] - 0.5);
                assert!((r - 0.2).abs() < 1e-15, "vertex {p:?} at r = {r}");
                assert!(
                    v < coarse.vertices.len() || g.edge.contains(&p),
                    "{p:?} is no file node"
                );
            }
        }
    }
}

#[test]
fn with_the_exact_circle_every_level_converges_at_fourth_order() {
    for order in [1, 2] {
        for (v, enc) in ENCODINGS {
            let mut coarse = holed_rectangle(0, order, v, enc);
            coarse.attach_curve("cylinder", CIRCLE).unwrap();
            let errors = table(
                &format!("order {order} file r0 + circle, {v} {enc}, refined"),
                "level",
                (0..5).map(|l| coarse.refined(l)),
            );
            assert_rate(&errors, 4.0, 0.05, "exact circle");
            // the hole's vertices and edge nodes lie on the circle at every level
            let fine = coarse.refined(3);
            let cylinder = fine.boundary_part("cylinder").unwrap();
            for e in 0..fine.edges.len() {
                if fine.edge_boundary[e] == Some(cylinder) {
                    let [a, b] = fine.edges[e].map(|v| fine.vertices[v]);
                    for p in [a, b, fine.edge_midpoint(e)] {
                        let r = (p[0] - 1.0).hypot(p[1] - 0.5);
                        assert!((r - 0.2).abs() < 1e-15, "{p:?} at r = {r}");
                    }
                }
            }
        }
    }
}

/// A curve that does not pass through its group's nodes is refused: the node and distance
/// are named, and the mesh is unchanged.
#[test]
fn a_curve_off_the_groups_nodes_is_refused() {
    let mut m = holed_rectangle(0, 2, "4.1", "binary");
    let before = m.clone();
    let wrong = Curve::Circle {
        centre: [1.0, 0.5],
        radius: 0.21,
    };
    let e = m.attach_curve("cylinder", wrong).unwrap_err().to_string();
    assert!(
        e.contains("of boundary part \"cylinder\" is 1.000e-2 from the curve"),
        "{e}"
    );
    let e = m.attach_curve("hole", CIRCLE).unwrap_err().to_string();
    assert_eq!(
        e,
        "the mesh has no boundary part \"hole\"; it has: cylinder, wall, inflow, outflow"
    );
    let e = m
        .attach_curve(
            "cylinder",
            Curve::Circle {
                centre: [1.0, 0.5],
                radius: -0.2,
            },
        )
        .unwrap_err()
        .to_string();
    assert_eq!(e, "the radius must be a positive finite number, got -0.2");
    assert_eq!(geometry_difference(&m, &before), 0.0);
    assert_eq!(m.boundary_parts, before.boundary_parts);
    // a straight part takes the exact line through its nodes: the wall y = 0
    let e = m
        .attach_curve(
            "wall",
            Curve::Line {
                from: [0.0, 0.0],
                to: [2.0, 0.0],
            },
        )
        .unwrap_err()
        .to_string();
    // … but the group "wall" is also y = 1, which is 1 from that line
    assert!(e.contains("is 1.000e0 from the curve"), "{e}");
    m.attach_curve(
        "inflow",
        Curve::Line {
            from: [0.0, 0.0],
            to: [0.0, 1.0],
        },
    )
    .unwrap();
    // on a straight part the line changes nothing but rounding
    assert!((area(&m.refined(2)) - area(&before.refined(2))).abs() < 1e-14);
}
