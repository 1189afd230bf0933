//! Zero-velocity detectors of Skog, Händel, Nilsson, Rantakokko, "Zero-velocity
//! detection — an algorithm evaluation", IEEE Trans. Biomed. Eng. 57(11), 2010,
//! doi:10.1109/TBME.2010.2060723 (the detectors of its section III, written here in its
//! notation; equation numbers are not quoted because they were not checked). Each computes a test statistic `T(n)`
//! over a window of `W` samples and declares zero velocity where `T(n) < γ`:
//!
//! - SHOE (the GLRT): `1/W Σ ( ‖y_a,k − g ȳ_a/‖ȳ_a‖‖²/σ_a² + ‖y_ω,k‖²/σ_ω² )`
//! - ARE, angular rate energy: `1/(σ_ω² W) Σ ‖y_ω,k‖²`
//! - MV, acceleration moving variance: `1/(σ_a² W) Σ ‖y_a,k − ȳ_a‖²`
//! - MAG, acceleration magnitude: `1/(σ_a² W) Σ (‖y_a,k‖ − g)²`
//!
//! `ȳ_a` is the window's mean specific force. Skog's window starts at n
//! (`Ω_n = {n, …, n+W−1}`); here it is centred on n (`n − ⌊(W−1)/2⌋ …`) so the detection
//! is not shifted by half a window, and shifted inwards at the ends of the signal.

/// Which statistic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Detector {
    Shoe,
    Are,
    Mv,
    Mag,
}

/// Detector parameters (Skog's symbols).
#[derive(Debug, Clone, Copy)]
pub struct Params {
    pub kind: Detector,
    /// W, samples (≥ 1).
    pub window: usize,
    /// γ.
    pub threshold: f64,
    /// σ_a, m/s².
    pub sigma_a: f64,
    /// σ_ω, rad/s.
    pub sigma_g: f64,
    /// g, m/s².
    pub g: f64,
}

fn sq(v: [f64; 3]) -> f64 {
    v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
}

/// Test statistic T(n) for every sample (`acc`, `gyr` in the sensor frame).
pub fn statistic(p: &Params, acc: &[[f64; 3]], gyr: &[[f64; 3]]) -> Vec<f64> {
    let n = acc.len().min(gyr.len());
    let w = p.window.max(1).min(n.max(1));
    let (sa2, sg2) = (p.sigma_a * p.sigma_a, p.sigma_g * p.sigma_g);
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let lo = i.saturating_sub((w - 1) / 2).min(n - w);
        let win = lo..lo + w;
        let mean = |v: &[[f64; 3]]| {
            let mut m = [0.0; 3];
            for x in &v[win.clone()] {
                for k in 0..3 {
                    m[k] += x[k] / w as f64;
                }
            }
            m
        };
        let t = match p.kind {
            Detector::Shoe => {
                let m = mean(acc);
                let mn = sq(m).sqrt();
                let u = if mn > 0.0 { [m[0] / mn, m[1] / mn, m[2] / mn] } else { [0.0; 3] };
                win.clone()
                    .map(|k| {
                        let a = acc[k];
                        let d = [a[0] - p.g * u[0], a[1] - p.g * u[1], a[2] - p.g * u[2]];
                        sq(d) / sa2 + sq(gyr[k]) / sg2
                    })
                    .sum::<f64>()
                    / w as f64
            }
            Detector::Are => win.clone().map(|k| sq(gyr[k])).sum::<f64>() / (sg2 * w as f64),
            Detector::Mv => {
                let m = mean(acc);
                win.clone().map(|k| sq([acc[k][0] - m[0], acc[k][1] - m[1], acc[k][2] - m[2]])).sum::<f64>()
                    / (sa2 * w as f64)
            }
            Detector::Mag => {
                win.clone().map(|k| (sq(acc[k]).sqrt() - p.g).powi(2)).sum::<f64>() / (sa2 * w as f64)
            }
        };
        out.push(t);
    }
    out
}

/// Zero-velocity flags `T(n) < γ`.
pub fn detect(p: &Params, acc: &[[f64; 3]], gyr: &[[f64; 3]]) -> Vec<bool> {
    statistic(p, acc, gyr).into_iter().map(|t| t < p.threshold).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(kind: Detector) -> Params {
        Params { kind, window: 3, threshold: 1.0, sigma_a: 0.5, sigma_g: 0.2, g: 9.81 }
    }

    #[test]
    fn statistics_by_hand() {
        let acc = [[0.0, 0.0, 9.81], [0.0, 1.0, 9.81], [0.0, 0.0, 10.81], [0.0, 0.0, 9.81]];
        let gyr = [[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.0, 0.4, 0.0], [0.0, 0.0, 0.0]];
        // ARE at n = 1 (window 0..3): (0 + 0.04 + 0.16) / (0.04 · 3) = 5/3.
        let are = statistic(&params(Detector::Are), &acc, &gyr);
        assert!((are[1] - 5.0 / 3.0).abs() < 1e-12);
        // At n = 0 the window is shifted inwards: also 0..3.
        assert_eq!(are[0], are[1]);
        // Window 1..4 at n = 2 and n = 3 (shifted): (0.04 + 0.16 + 0) / 0.12.
        assert!((are[3] - 5.0 / 3.0).abs() < 1e-12);
        // MAG at n = 1: (‖(0,1,9.81)‖ − 9.81)² + 0 + 1², over 0.25 · 3.
        let mag = statistic(&params(Detector::Mag), &acc, &gyr);
        let d = (1.0f64 + 9.81 * 9.81).sqrt() - 9.81;
        assert!((mag[1] - (d * d + 1.0) / 0.75).abs() < 1e-12);
        // MV at n = 1: mean (0, 1/3, 9.81 + 1/3); squared deviations summed.
        let mv = statistic(&params(Detector::Mv), &acc, &gyr);
        let m = [0.0, 1.0 / 3.0, 9.81 + 1.0 / 3.0];
        let dev: f64 = acc[..3].iter().map(|a| (a[1] - m[1]).powi(2) + (a[2] - m[2]).powi(2)).sum();
        assert!((mv[1] - dev / 0.75).abs() < 1e-12);
        // SHOE: at rest and upright, T is the gyro term only.
        let still = [[0.0, 0.0, 9.81]; 4];
        let shoe = statistic(&params(Detector::Shoe), &still, &gyr);
        assert!((shoe[1] - 5.0 / 3.0).abs() < 1e-12);
        assert_eq!(detect(&params(Detector::Shoe), &still, &[[0.0; 3]; 4]), vec![true; 4]);
        assert_eq!(detect(&params(Detector::Are), &acc, &gyr), vec![false; 4]);
        // Fewer samples than the window: the whole signal is the window.
        assert_eq!(statistic(&params(Detector::Are), &acc[..1], &gyr[..1]), vec![0.0]);
        assert!(statistic(&params(Detector::Are), &[], &[]).is_empty());
    }
}
