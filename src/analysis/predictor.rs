//! The trackers' predictor along a sweep: when the inputs of the last answers and the new
//! inputs lie on one line (a ramp of v, a sweep of the field), the new answer is extrapolated
//! by the Lagrange polynomial through the last ones in the distance along that line (through
//! three points its error is of the order of the step cubed).

/// The Lagrange weights at `at` of the polynomial through `points` (oldest first, the newest
/// last) in the coordinate along the line from the newest point to `at`; None when fewer than
/// two points are given, `at` is the newest point, or a point lies off that line (by more than
/// 1e-9 of the distances).
pub(super) fn weights<const D: usize>(points: &[[f64; D]], at: [f64; D]) -> Option<Vec<f64>> {
    let last = points.last()?;
    if points.len() < 2 {
        return None;
    }
    let d: [f64; D] = std::array::from_fn(|i| at[i] - last[i]);
    let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm == 0.0 {
        return None;
    }
    let mut s = Vec::with_capacity(points.len());
    for p in points {
        let r: [f64; D] = std::array::from_fn(|i| p[i] - last[i]);
        let along = r.iter().zip(&d).map(|(a, b)| a * b).sum::<f64>() / norm;
        let off = r.iter().zip(&d).map(|(a, b)| (a - along * b / norm).powi(2)).sum::<f64>().sqrt();
        if off > 1e-9 * norm.max(along.abs()) {
            return None;
        }
        s.push(along);
    }
    let w: Vec<f64> = (0..s.len()).map(|i| (0..s.len()).filter(|&j| j != i).map(|j| (norm - s[j]) / (s[i] - s[j])).product()).collect();
    w.iter().all(|x| x.is_finite()).then_some(w)
}

/// `sum_i w_i values_i`, component by component.
pub(super) fn combine<'a>(w: &[f64], values: impl Iterator<Item = &'a [f64]>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for (wi, v) in w.iter().zip(values) {
        if out.is_empty() {
            out = vec![0.0; v.len()];
        }
        for (o, x) in out.iter_mut().zip(v) {
            *o += wi * x;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A quadratic along a line is reproduced exactly by three points; off the line, no weights.
    #[test]
    fn three_points_reproduce_a_parabola_along_a_line() {
        let f = |t: f64| [1.0 + 2.0 * t - 3.0 * t * t, t * t];
        let at = |t: f64| [0.5 + t, 2.0 - 2.0 * t];
        let pts = [at(0.0), at(0.1), at(0.25)];
        let w = weights(&pts, at(0.4)).unwrap();
        let vals = [f(0.0), f(0.1), f(0.25)];
        let got = combine(&w, vals.iter().map(|v| &v[..]));
        for (g, e) in got.iter().zip(f(0.4)) {
            assert!((g - e).abs() < 1e-13, "{g} against {e}");
        }
        assert!(weights(&[at(0.0), [9.0, 9.0]], at(0.4)).is_none());
        assert!(weights(&[at(0.0)], at(0.4)).is_none());
    }
}
