//! Paired two-tailed Student t-test, as MATLAB `[h,p,ci,stats] = ttest(x, y)` and SciPy
//! `ttest_rel(x, y)`: d = x − y, t = mean(d) / (s_d / √n), n − 1 degrees of freedom,
//! p = 2 · (1 − F_t(|t|; n − 1)), 95 % confidence interval of mean(d).

use statrs::distribution::{ContinuousCDF, StudentsT};

/// Result of a paired t-test.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct PairedT {
    pub n: usize,
    /// Mean of the differences x − y.
    pub mean_diff: f64,
    /// Sample standard deviation of the differences.
    pub sd_diff: f64,
    pub t: f64,
    pub df: f64,
    /// Two-tailed p-value.
    pub p: f64,
    /// Confidence interval of the mean difference at level 1 − alpha.
    pub ci: [f64; 2],
    pub alpha: f64,
    /// `true` when the null hypothesis (equal means) is rejected at `alpha`.
    pub h: bool,
}

/// Paired two-tailed t-test of `x` against `y` at significance level `alpha`.
///
/// Errors when the lengths differ, n < 2, alpha is outside (0, 1), or every difference
/// is the same (zero variance: t undefined, as MATLAB returns NaN).
pub fn ttest_paired(x: &[f64], y: &[f64], alpha: f64) -> Result<PairedT, String> {
    if x.len() != y.len() {
        return Err(format!("paired t-test needs samples of equal size (got {} and {})", x.len(), y.len()));
    }
    let n = x.len();
    if n < 2 {
        return Err(format!("paired t-test needs at least 2 pairs (got {n})"));
    }
    if !(alpha > 0.0 && alpha < 1.0) {
        return Err(format!("significance level must be in (0, 1) (got {alpha})"));
    }
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    let mean_diff = super::mean(&d).unwrap_or(f64::NAN);
    let sd_diff = super::std(&d).unwrap_or(f64::NAN);
    if sd_diff.is_nan() || sd_diff <= 0.0 {
        return Err("paired t-test undefined: all differences are equal (zero variance)".into());
    }
    let se = sd_diff / (n as f64).sqrt();
    let t = mean_diff / se;
    let df = (n - 1) as f64;
    let dist = StudentsT::new(0.0, 1.0, df).map_err(|e| e.to_string())?;
    // sf(|t|) computed as cdf(−|t|) to keep precision for tiny p-values.
    let p = (2.0 * dist.cdf(-t.abs())).min(1.0);
    let q = dist.inverse_cdf(1.0 - alpha / 2.0);
    Ok(PairedT {
        n,
        mean_diff,
        sd_diff,
        t,
        df,
        p,
        ci: [mean_diff - q * se, mean_diff + q * se],
        alpha,
        h: p < alpha,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    // Reference values: scripts/score/reference_stats.py, scipy 1.17.1 stats.ttest_rel.
    // ttest_rel(IMU, VICON): t=-0.18994819444810226 p=0.8506730707470622 df=29
    //   ci=(-0.004781740180954866, 0.003969023717121513)
    // ttest_rel(NORMAL30, UNIFORM30): t=11.171833094085137 p=5.042731024054099e-12
    include!("ttest_data.rs");

    #[test]
    fn matches_scipy_ttest_rel() {
        let r = ttest_paired(&IMU, &VICON, 0.05).unwrap();
        assert_eq!(r.n, 30);
        assert_eq!(r.df, 29.0);
        assert!((r.t - -0.18994819444810226).abs() < 1e-12, "{}", r.t);
        assert!((r.p - 0.8506730707470622).abs() < 1e-10, "{}", r.p);
        assert!((r.ci[0] - -0.004781740180954866).abs() < 1e-12, "{:?}", r.ci);
        assert!((r.ci[1] - 0.003969023717121513).abs() < 1e-12, "{:?}", r.ci);
        assert!(!r.h);
        let r = ttest_paired(
            &super::super::lilliefors::tests_data::NORMAL30,
            &super::super::lilliefors::tests_data::UNIFORM30,
            0.05,
        )
        .unwrap();
        assert!((r.t - 11.171833094085137).abs() < 1e-10, "{}", r.t);
        assert!((r.p / 5.042731024054099e-12 - 1.0).abs() < 1e-6, "{}", r.p);
        assert!(r.h);
    }

    #[test]
    fn swapping_the_samples_flips_t_not_p() {
        let a = ttest_paired(&IMU, &VICON, 0.05).unwrap();
        let b = ttest_paired(&VICON, &IMU, 0.05).unwrap();
        assert_eq!(a.t, -b.t);
        assert_eq!(a.p, b.p);
    }

    #[test]
    fn refuses_what_it_cannot_compute() {
        assert!(ttest_paired(&[1.0, 2.0], &[1.0], 0.05).unwrap_err().contains("equal size"));
        assert!(ttest_paired(&[1.0], &[1.0], 0.05).unwrap_err().contains("at least 2"));
        assert!(ttest_paired(&[1.0, 2.0], &[0.0, 1.0], 0.05).unwrap_err().contains("zero variance"));
        assert!(ttest_paired(&[1.0, 2.0], &[0.0, 1.5], 1.5).unwrap_err().contains("(0, 1)"));
    }
}
