//! Resampling the IMU onto the mocap time grid by linear interpolation between the two
//! bracketing samples, as MATLAB's `interp1(t, y, tq)` (default `'linear'`) does: `NaN`
//! outside `[t_first, t_last]`. Here a query that falls inside an interval the IMU clock
//! marks as a gap (dropped packets) is `NaN` too (a query exactly on a sample is that sample), so no value is made up across a gap.

/// Position of `tq` in `t` (sorted): `Some((j, w))` with `t[j] <= tq <= t[j+1]` and the
/// weight `w = (tq − t[j])/(t[j+1] − t[j])` of `t[j+1]`; at `tq == t_last`, `j = len − 2`
/// and `w = 1`. `None` outside the range. `hint` speeds up monotone queries.
pub fn locate(t: &[f64], tq: f64, hint: &mut usize) -> Option<(usize, f64)> {
    let n = t.len();
    if n < 2 || !(tq >= t[0] && tq <= t[n - 1]) {
        return None;
    }
    let mut j = (*hint).min(n - 2);
    if t[j] > tq {
        j = t.partition_point(|&x| x <= tq).saturating_sub(1).min(n - 2);
    }
    // Walk forward (monotone queries move at most a few samples).
    let mut steps = 0;
    while j + 2 < n && t[j + 1] <= tq {
        j += 1;
        steps += 1;
        if steps > 64 {
            j = t.partition_point(|&x| x <= tq).saturating_sub(1).min(n - 2);
            break;
        }
    }
    *hint = j;
    let w = (tq - t[j]) / (t[j + 1] - t[j]);
    Some((j, w.clamp(0.0, 1.0)))
}

/// Linear interpolation of 3-vectors at a sorted list of query times, `NaN` outside the
/// range or inside an interval `j` with `gap_after[j]`.
pub fn interp3(
    t: &[f64],
    y: &[[f64; 3]],
    gap_after: &[bool],
    tq: impl Iterator<Item = f64>,
) -> Vec<[f64; 3]> {
    let mut hint = 0;
    tq.map(|q| match locate(t, q, &mut hint) {
        Some((j, w)) if !(gap_after.get(j).copied().unwrap_or(false) && w > 0.0 && w < 1.0) => {
            let (a, b) = (y[j], y[j + 1]);
            [a[0] + w * (b[0] - a[0]), a[1] + w * (b[1] - a[1]), a[2] + w * (b[2] - a[2])]
        }
        _ => [f64::NAN; 3],
    })
    .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_interp1() {
        // MATLAB / numpy.interp: t = [0, 1, 3], y = [0, 10, 30]; at 0.5 → 5, 2 → 20, 3 → 30.
        let t = [0.0, 1.0, 3.0];
        let y = [[0.0, 1.0, 0.0], [10.0, 1.0, -1.0], [30.0, 1.0, -3.0]];
        let r = interp3(&t, &y, &[false, false], [-0.1, 0.0, 0.5, 2.0, 3.0, 3.1].into_iter());
        assert!(r[0][0].is_nan() && r[5][0].is_nan());
        assert_eq!([r[1][0], r[2][0], r[3][0], r[4][0]], [0.0, 5.0, 20.0, 30.0]);
        assert_eq!(r[3][2], -2.0);
    }

    #[test]
    fn gaps_are_not_bridged() {
        let t = [0.0, 1.0, 5.0, 6.0];
        let y = [[0.0; 3], [1.0; 3], [5.0; 3], [6.0; 3]];
        let r = interp3(&t, &y, &[false, true, false], [0.5, 1.0, 3.0, 5.5].into_iter());
        assert_eq!(r[0][0], 0.5);
        assert_eq!(r[1][0], 1.0);
        assert!(r[2][0].is_nan());
        assert_eq!(r[3][0], 5.5);
    }

    #[test]
    fn locate_handles_unsorted_hints() {
        let t: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let mut h = 90;
        assert_eq!(locate(&t, 3.25, &mut h), Some((3, 0.25)));
        assert_eq!(locate(&t, 80.5, &mut h), Some((80, 0.5)));
        assert_eq!(locate(&t, 99.0, &mut h), Some((98, 1.0)));
    }
}
