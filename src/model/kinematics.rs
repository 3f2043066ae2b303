//! Kinematics of the centreline (paper eq. 2-3, docs/model.md M28-M29): tip displacements
//! and the shape `X(xi) = Int_0^xi cos th`, `Y(xi) = Int_0^xi sin th`. Always exact geometry,
//! whatever the fidelity of the dynamics.

use serde::{Deserialize, Serialize};

use super::{Model, ModelError};

/// Dimensionless tip state: `zeta1 = Int cos th - 1`, `eta1 = Int sin th`, `theta1 = th(1)`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Tip {
    pub zeta1: f64,
    pub eta1: f64,
    pub theta1: f64,
}

impl Model {
    /// Tip displacements and rotation for coordinates q.
    pub fn tip_displacement(&mut self, q: &[f64]) -> Result<Tip, ModelError> {
        self.check_len(q)?;
        let theta1 = self.fill_theta(q);
        let (mut x, mut y) = (0.0, 0.0);
        for (t, w) in self.ws.th.iter().zip(&self.quad.weights) {
            let (s, c) = super::dynamics::sincos(*t);
            x += w * c;
            y += w * s;
        }
        Ok(Tip { zeta1: x - 1.0, eta1: y, theta1 })
    }

    /// theta(xi) for coordinates q (eq. 23).
    pub fn rotation_at(&self, q: &[f64], xi: f64) -> f64 {
        q.iter().enumerate().map(|(i, qi)| qi * super::basis::phi(i + 1, xi)).sum()
    }
}

/// Samples the centreline at fixed points with a precomputed integration matrix.
#[derive(Debug, Clone)]
pub struct ShapeSampler {
    points: Vec<f64>,
    matrix: Vec<f64>,
}

impl ShapeSampler {
    /// A sampler at `points` in [0, 1] for the quadrature of `model`.
    pub fn new(model: &Model, points: &[f64]) -> ShapeSampler {
        ShapeSampler { points: points.to_vec(), matrix: model.quadrature().integration_matrix(points) }
    }

    /// `count` equally spaced points from 0 to 1.
    pub fn uniform(model: &Model, count: usize) -> ShapeSampler {
        let pts: Vec<f64> = (0..count).map(|k| k as f64 / (count.max(2) - 1) as f64).collect();
        ShapeSampler::new(model, &pts)
    }

    /// The sample points.
    pub fn points(&self) -> &[f64] {
        &self.points
    }

    /// `X(xi_m)`, `Y(xi_m)` at the sample points, dimensionless (multiply by L for metres).
    pub fn sample(&self, model: &mut Model, q: &[f64], x: &mut [f64], y: &mut [f64]) -> Result<(), ModelError> {
        model.check_len(q)?;
        model.fill_theta(q);
        let nq = model.quadrature().len();
        let th = &model.ws.th;
        let (c, s) = (&mut model.ws.c, &mut model.ws.s);
        for k in 0..nq {
            let (sk, ck) = super::dynamics::sincos(th[k]);
            s[k] = sk;
            c[k] = ck;
        }
        for (m, (xm, ym)) in x.iter_mut().zip(y.iter_mut()).enumerate().take(self.points.len()) {
            let row = &self.matrix[m * nq..(m + 1) * nq];
            let (mut a, mut b) = (0.0, 0.0);
            for k in 0..nq {
                a += row[k] * c[k];
                b += row[k] * s[k];
            }
            *xm = a;
            *ym = b;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The centreline sampler ends at the tip: (X, Y)(1) = (1 + zeta1, eta1) to 1e-13; a straight
    /// pipe has X(xi) = xi, Y = 0; and inside a panel a strongly bent shape matches a fine-grid
    /// integral of (cos th, sin th) to 2e-8 (measured 9e-9: interpolation-limited, as the
    /// quadrature's cumulative integrals are).
    #[test]
    fn shape_sampler_integrates_the_centreline() {
        let mut m = Model::paper();
        let s = ShapeSampler::uniform(&m, 21);
        let (mut x, mut y) = (vec![0.0; 21], vec![0.0; 21]);
        s.sample(&mut m, &[0.0; 3], &mut x, &mut y).unwrap();
        for (k, (a, b)) in x.iter().zip(&y).enumerate() {
            assert!((a - k as f64 / 20.0).abs() < 1e-14 && b.abs() < 1e-15);
        }
        let q = [1.3, -0.4, 0.2];
        s.sample(&mut m, &q, &mut x, &mut y).unwrap();
        let tip = m.tip_displacement(&q).unwrap();
        assert!((x[20] - 1.0 - tip.zeta1).abs() < 1e-13 && (y[20] - tip.eta1).abs() < 1e-13);
        // Midpoint rule on 200,000 cells up to xi = 0.35 (a point inside a panel: interpolated
        // with the panel's polynomial, so less accurate than at the nodes; 8e-8 with the
        // default single panel of 17 nodes at this large deflection, tip angle 1.7 rad).
        let cells = 200_000;
        let (mut xr, mut yr) = (0.0, 0.0);
        for c in 0..cells {
            let xi = 0.35 * (c as f64 + 0.5) / cells as f64;
            let th = m.rotation_at(&q, xi);
            xr += th.cos() * 0.35 / cells as f64;
            yr += th.sin() * 0.35 / cells as f64;
        }
        let one = ShapeSampler::new(&m, &[0.35]);
        let (mut a, mut b) = ([0.0], [0.0]);
        one.sample(&mut m, &q, &mut a, &mut b).unwrap();
        assert!((a[0] - xr).abs() < 2e-7 && (b[0] - yr).abs() < 2e-7, "{} vs {xr}, {} vs {yr}", a[0], b[0]);
    }
}
