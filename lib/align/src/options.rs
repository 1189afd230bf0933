//! The settings of one `vicon-align` run ([`Options`], the tool's flags) and their check.

use std::path::PathBuf;

use imutraj_core::error::{Error, Result};

/// Settings of one run (the flags of `vicon-align`).
#[derive(Debug, Clone)]
pub struct Options {
    /// Mocap stream: `markers` per frame, or a rigid-body `ref_q` (+ `ref_pos`).
    pub mocap: PathBuf,
    /// JSON report path.
    pub report: Option<PathBuf>,
    /// Correlation window (s).
    pub window_s: f64,
    /// Cluster marker names O, X, Y.
    pub cluster: [String; 3],
    /// Marker whose position is `ref_pos` (default: the cluster's O).
    pub origin: Option<String>,
    /// Butterworth cut-off (Hz, 0 = no filter) and order (before the forward-backward pass).
    pub cutoff_hz: f64,
    pub order: usize,
    /// Longest marker occlusion filled (s).
    pub max_gap_s: f64,
    /// Largest |delay| searched (s).
    pub max_lag_s: f64,
    /// Estimate clock drift when the overlap is long enough.
    pub drift: bool,
    /// Weakest accepted peak correlation, and the largest accepted rival peak as a
    /// fraction of the best.
    pub min_peak: f64,
    pub max_second: f64,
    /// An IMU interval longer than this many median intervals is a gap (a paused recording or
    /// a long loss); shorter steps (up to 5 lost BLE packets) are interpolated by the resampling.
    pub gap_factor: f64,
    /// Largest accepted residual ratio of the angular velocities after alignment
    /// ([`crate::pairing`]); infinite accepts any pairing.
    pub max_residual: f64,
    /// Express the reference in the sensor's frame: turn `ref_q` and `ref_gyr` by the
    /// IMU-to-cluster rotation the pairing check fits ([`crate::pairing`], issue 20 item 5).
    pub mount: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            mocap: PathBuf::new(),
            report: None,
            window_s: 120.0,
            cluster: ["O".into(), "X".into(), "Y".into()],
            origin: None,
            cutoff_hz: 6.0,
            order: 2,
            max_gap_s: 0.1,
            max_lag_s: 600.0,
            drift: true,
            min_peak: 0.5,
            max_second: 0.95,
            gap_factor: 6.5,
            max_residual: crate::pairing::DEFAULT_MAX_RESIDUAL,
            mount: false,
        }
    }
}

/// Every setting in its range (a usage error names the flag).
pub(crate) fn check(o: &Options) -> Result<()> {
    let pos = |v: f64, what: &str| {
        if v.is_finite() && v > 0.0 {
            Ok(())
        } else {
            Err(Error::usage(format!("{what} must be a positive number, got {v}")))
        }
    };
    pos(o.window_s, "--window")?;
    pos(o.max_lag_s, "--max-lag")?;
    pos(o.gap_factor, "--gap-factor")?;
    if !(o.max_gap_s.is_finite() && o.max_gap_s >= 0.0) {
        return Err(Error::usage(format!("--max-gap must be ≥ 0 s, got {}", o.max_gap_s)));
    }
    if !(o.cutoff_hz.is_finite() && o.cutoff_hz >= 0.0) {
        return Err(Error::usage(format!("--cutoff must be ≥ 0 Hz (0 = no filter), got {}", o.cutoff_hz)));
    }
    if !(o.min_peak > 0.0 && o.min_peak <= 1.0) {
        return Err(Error::usage(format!("--min-peak must be in (0, 1], got {}", o.min_peak)));
    }
    if !(o.max_second > 0.0 && o.max_second <= 1.0) {
        return Err(Error::usage(format!("--max-second must be in (0, 1], got {}", o.max_second)));
    }
    if !(o.max_residual > 0.0) {
        return Err(Error::usage(format!(
            "--max-residual must be > 0 (inf = no check), got {}",
            o.max_residual
        )));
    }
    let [a, b, c] = &o.cluster;
    if a == b || a == c || b == c {
        return Err(Error::usage(format!(
            "--cluster {a},{b},{c}: O, X and Y must be three distinct markers (the axes are X − O and Y − O)"
        )));
    }
    Ok(())
}

/// The markers read from each frame: the cluster's three, then the origin when it is
/// another one.
pub(crate) fn marker_names(opts: &Options) -> Vec<String> {
    let mut names: Vec<String> = opts.cluster.to_vec();
    if let Some(o) = opts.origin.as_ref().filter(|o| !names.contains(o)) {
        names.push(o.clone());
    }
    names
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cluster_markers_must_be_distinct() {
        for c in [["O", "O", "O"], ["O", "O", "Y"], ["O", "X", "O"], ["O", "X", "X"]] {
            let o = Options { cluster: c.map(String::from), ..Options::default() };
            let e = check(&o).unwrap_err();
            assert_eq!(e.exit_code(), 2);
            assert!(e.to_string().contains("must be three distinct markers"), "{e}");
        }
        assert!(check(&Options::default()).is_ok());
    }
}
