//! Gauss–Legendre quadrature on [−1, 1] and its tensor product on the reference square.
//!
//! The n-point rule integrates polynomials of degree 2n − 1 exactly. Assembly of Q2/P1disc
//! uses 3×3 points (exact for the Q2 mass matrix on affine cells, thesis §2.5); error norms
//! use a finer rule so the quadrature error stays below the discretisation error.

/// A quadrature rule: points and weights on the reference square [−1, 1]².
#[derive(Debug, Clone, PartialEq)]
pub struct QuadratureRule {
    pub points: Vec<[f64; 2]>,
    pub weights: Vec<f64>,
}

impl QuadratureRule {
    /// Tensor-product Gauss rule with `n` points per direction.
    pub fn gauss_square(n: usize) -> Self {
        let (x, w) = gauss_legendre(n);
        let mut points = Vec::with_capacity(n * n);
        let mut weights = Vec::with_capacity(n * n);
        for j in 0..n {
            for i in 0..n {
                points.push([x[i], x[j]]);
                weights.push(w[i] * w[j]);
            }
        }
        Self { points, weights }
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}

/// Nodes and weights of the n-point Gauss–Legendre rule on [−1, 1].
///
/// Newton's iteration on the Legendre polynomial P_n from the Chebyshev guesses
/// cos(π(i − ¼)/(n + ½)) (Abramowitz & Stegun 25.4.29 / Numerical Recipes `gauleg`);
/// converges to round-off in a few steps for every n used here.
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(n >= 1, "a quadrature rule needs at least one point");
    if n == 1 {
        return (vec![0.0], vec![2.0]);
    }
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // Three-term recurrence (k+1) P_{k+1} = (2k+1) z P_k − k P_{k−1}.
            let (mut p_prev, mut p) = (1.0, z);
            for k in 1..n {
                let p_next = ((2 * k + 1) as f64 * z * p - k as f64 * p_prev) / (k + 1) as f64;
                p_prev = p;
                p = p_next;
            }
            // P_n'(z) = n (z P_n − P_{n−1}) / (z² − 1)
            dp = n as f64 * (z * p - p_prev) / (z * z - 1.0);
            let dz = p / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        let wi = 2.0 / ((1.0 - z * z) * dp * dp);
        w[i] = wi;
        w[n - 1 - i] = wi;
    }
    (x, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_rules_integrate_their_degree_exactly() {
        for n in 1..=8 {
            let (x, w) = gauss_legendre(n);
            for deg in 0..(2 * n) {
                let num: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                assert!(
                    (num - exact).abs() < 1e-14,
                    "n={n} deg={deg}: {num} vs {exact}"
                );
            }
            // and not one degree more (for even 2n): the rule is not exact there
            let deg = 2 * n;
            let num: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
            assert!((num - 2.0 / (deg as f64 + 1.0)).abs() > 1e-6);
        }
    }

    #[test]
    fn square_rule_weights_sum_to_area() {
        let q = QuadratureRule::gauss_square(4);
        assert_eq!(q.len(), 16);
        assert!((q.weights.iter().sum::<f64>() - 4.0).abs() < 1e-14);
    }
}
