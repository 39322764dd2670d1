//! Patch tests: a solution inside the discrete space is reproduced to round-off,
//! on the distorted mesh whose cells are general quadrilaterals.
//!
//! u = (x² + y, x − 2xy) is divergence-free and quadratic, p = x − y is linear with zero
//! mean on [0,1]². On bilinearly mapped cells Q2 contains every quadratic and the
//! non-parametric P1disc every linear function, so the discrete solution must be the exact
//! one. With 3×3 Gauss points every Stokes integrand (times det J) is a polynomial of degree
//! ≤ 5 per direction, so quadrature is exact too; the convective term needs 4×4.

use eulerfsi::fem::cell_map::CellGeometry;
use eulerfsi::fem::mesh::QuadMesh;
use eulerfsi::fem::norms::{field_error, ExactScalar};
use eulerfsi::fem::quadrature::QuadratureRule;
use eulerfsi::flow::boundary::dirichlet_everywhere;
use eulerfsi::flow::navier_stokes::ViscousForm;
use eulerfsi::flow::steady::SteadyFlow;
use eulerfsi::linsolve::default_solver;
use eulerfsi::newton::NewtonSettings;

fn u(p: [f64; 2]) -> [f64; 2] {
    [p[0] * p[0] + p[1], p[0] - 2.0 * p[0] * p[1]]
}

fn grad_u(p: [f64; 2]) -> [[f64; 2]; 2] {
    [[2.0 * p[0], 1.0], [1.0 - 2.0 * p[1], -2.0 * p[0]]]
}

fn check(convection: bool, viscous: ViscousForm, quadrature: usize) {
    let nu = 0.7;
    let mesh = QuadMesh::distorted_unit_square(3);
    // f = −ν Δu + (u·∇)u + ∇p with Δu = (2, 0), ∇p = (1, −1); the symmetric form gives the
    // same f because ∇·u = 0.
    let f = move |p: [f64; 2]| {
        let mut f = [-2.0 * nu + 1.0, -1.0];
        if convection {
            let (v, g) = (u(p), grad_u(p));
            f[0] += v[0] * g[0][0] + v[1] * g[0][1];
            f[1] += v[0] * g[1][0] + v[1] * g[1][1];
        }
        f
    };
    let problem = SteadyFlow {
        nu,
        convection,
        viscous,
        forcing: Some(&f),
        boundary: dirichlet_everywhere(&mesh, &|p, _t| u(p)),
        time: 0.0,
        quadrature,
        newton: NewtonSettings {
            abs_tol: 1e-13,
            ..NewtonSettings::default()
        },
    };
    let mut lu = default_solver();
    let sol = problem.solve(&mesh, lu.as_mut()).expect("solve");
    let geo = CellGeometry::new(&mesh, QuadratureRule::gauss_square(5));
    for (i, name) in ["u1", "u2"].iter().enumerate() {
        let v = move |p: [f64; 2]| u(p)[i];
        let g = move |p: [f64; 2]| grad_u(p)[i];
        let e = field_error(
            sol.dofs(),
            &geo,
            &sol.x,
            name,
            &ExactScalar {
                value: &v,
                gradient: Some(&g),
            },
        );
        assert!(e.l2 < 1e-11 && e.h1_semi < 1e-10, "{name}: {e:?}");
    }
    let p = |x: [f64; 2]| x[0] - x[1];
    let e = field_error(
        sol.dofs(),
        &geo,
        &sol.x,
        "p",
        &ExactScalar {
            value: &p,
            gradient: None,
        },
    );
    assert!(e.l2 < 1e-10, "p: {e:?}");
}

#[test]
fn stokes_patch_test_on_distorted_mesh() {
    check(false, ViscousForm::Gradient, 3);
    check(false, ViscousForm::Symmetric, 3);
}

#[test]
fn navier_stokes_patch_test_on_distorted_mesh() {
    check(true, ViscousForm::Gradient, 4);
}

/// The test must be able to fail: a pressure outside P1 (quadratic) is not reproduced.
#[test]
fn patch_test_detects_a_solution_outside_the_space() {
    let mesh = QuadMesh::distorted_unit_square(2);
    let nu = 1.0;
    // u = 0, p = x² − 1/3 (zero mean): f = ∇p = (2x, 0)
    let f = |p: [f64; 2]| [2.0 * p[0], 0.0];
    let zero = |_: [f64; 2], _t: f64| [0.0, 0.0];
    let problem = SteadyFlow {
        nu,
        convection: false,
        viscous: ViscousForm::Gradient,
        forcing: Some(&f),
        boundary: dirichlet_everywhere(&mesh, &zero),
        time: 0.0,
        quadrature: 3,
        newton: NewtonSettings::default(),
    };
    let mut lu = default_solver();
    let sol = problem.solve(&mesh, lu.as_mut()).unwrap();
    let geo = CellGeometry::new(&mesh, QuadratureRule::gauss_square(5));
    let p = |x: [f64; 2]| x[0] * x[0] - 1.0 / 3.0;
    let e = field_error(
        sol.dofs(),
        &geo,
        &sol.x,
        "p",
        &ExactScalar {
            value: &p,
            gradient: None,
        },
    );
    assert!(
        e.l2 > 1e-4,
        "a quadratic pressure cannot be exact in P1disc: {e:?}"
    );
}
