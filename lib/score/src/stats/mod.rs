//! Statistics the thesis used: sample mean and standard deviation (MATLAB `mean`, `std`
//! with the n − 1 normalisation), the Lilliefors normality test (MATLAB `lillietest`) and
//! the paired two-tailed Student t-test (MATLAB `ttest(x, y)`).

pub mod lilliefors;
pub mod ttest;

pub use lilliefors::{Lilliefors, PClip, lillietest};
pub use ttest::{PairedT, ttest_paired};

/// Arithmetic mean; `None` for an empty slice.
pub fn mean(x: &[f64]) -> Option<f64> {
    if x.is_empty() {
        return None;
    }
    Some(x.iter().sum::<f64>() / x.len() as f64)
}

/// Sample standard deviation with the n − 1 normalisation (MATLAB `std(x)`, NumPy
/// `std(x, ddof=1)`); `None` for fewer than two values. Two-pass for accuracy.
pub fn std(x: &[f64]) -> Option<f64> {
    if x.len() < 2 {
        return None;
    }
    let m = mean(x)?;
    let ss: f64 = x.iter().map(|v| (v - m) * (v - m)).sum();
    Some((ss / (x.len() - 1) as f64).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mean_and_std_match_numpy() {
        // numpy: np.mean([2,4,4,4,5,5,7,9]) = 5.0, np.std(..., ddof=1) = 2.138089935299395
        let x = [2.0, 4.0, 4.0, 4.0, 5.0, 5.0, 7.0, 9.0];
        assert_eq!(mean(&x), Some(5.0));
        assert!((std(&x).unwrap() - 2.138089935299395).abs() < 1e-15);
        assert_eq!(std(&[1.0]), None);
        assert_eq!(mean(&[]), None);
    }
}
