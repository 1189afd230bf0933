//! Cumulative trapezoidal integration, like MATLAB's `cumtrapz(t, x)` and SciPy's
//! `cumulative_trapezoid(x, t, initial=0)`: `y₀ = 0`, `yᵢ = yᵢ₋₁ + (tᵢ − tᵢ₋₁)(xᵢ + xᵢ₋₁)/2`.

/// Cumulative trapezoid of 3-vectors sampled at `t` (same length; extra items ignored).
pub fn cumtrapz(t: &[f64], x: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut y = Vec::with_capacity(x.len());
    let mut acc = [0.0; 3];
    for (i, (ti, xi)) in t.iter().zip(x).enumerate() {
        if i > 0 {
            let h = 0.5 * (ti - t[i - 1]);
            let xp = x[i - 1];
            for k in 0..3 {
                acc[k] += h * (xi[k] + xp[k]);
            }
        }
        y.push(acc);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SciPy 1.17.1: `cumulative_trapezoid(x, t, initial=0)` with
    /// `t = [0, .1, .25, .3, .7]`, `x = [1, -2, .5, 3, 4]`, and the same applied twice.
    #[test]
    fn matches_scipy_on_uneven_steps() {
        let t = [0.0, 0.1, 0.25, 0.3, 0.7];
        let x: Vec<[f64; 3]> = [1.0, -2.0, 0.5, 3.0, 4.0].iter().map(|&v| [v, -v, 2.0 * v]).collect();
        let once = [0.0, -0.05, -0.16249999999999998, -0.075, 1.325];
        let twice =
            [0.0, -0.0025000000000000005, -0.018437499999999996, -0.024374999999999994, 0.22562499999999996];
        let y = cumtrapz(&t, &x);
        let z = cumtrapz(&t, &y);
        for i in 0..5 {
            assert!((y[i][0] - once[i]).abs() < 1e-15 && (y[i][1] + once[i]).abs() < 1e-15);
            assert!((y[i][2] - 2.0 * once[i]).abs() < 1e-15);
            assert!((z[i][0] - twice[i]).abs() < 1e-15, "{i}: {} {}", z[i][0], twice[i]);
        }
        assert!(cumtrapz(&[], &[]).is_empty());
    }

    #[test]
    fn exact_for_linear_integrands() {
        // ∫₀ᵗ (2 + 3s) ds = 2t + 1.5t², exact for the trapezoid rule.
        let t: Vec<f64> = (0..50).map(|i| (i as f64 * 0.037).powf(1.3)).collect();
        let x: Vec<[f64; 3]> = t.iter().map(|s| [2.0 + 3.0 * s, 0.0, 0.0]).collect();
        for (ti, yi) in t.iter().zip(cumtrapz(&t, &x)) {
            assert!((yi[0] - (2.0 * ti + 1.5 * ti * ti)).abs() < 1e-12);
        }
    }
}
