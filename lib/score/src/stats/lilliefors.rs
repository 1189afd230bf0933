//! Lilliefors test of normality, compatible with MATLAB `[h,p,kstat,critval] = lillietest(x)`
//! (Lilliefors 1967, JASA 62(318):399–402).
//!
//! The statistic is the two-sided Kolmogorov–Smirnov distance between the empirical CDF of
//! z = (x − mean) / std (n − 1 normalisation) and the standard normal CDF. Like MATLAB, the
//! p-value comes from a table of Monte-Carlo critical values: inverse (linear) interpolation
//! between the tabulated significance levels 0.001 … 0.5, clipped to [0.001, 0.5] with a
//! warning when the statistic is outside the table (MATLAB: "P is less than the smallest
//! tabulated value, returning 0.001" / "greater than the largest …, returning 0.5").
//!
//! MATLAB's own table lives in its licensed source and is not public, so the critical values
//! below are the statsmodels 0.15.0 table (`_lilliefors_critical_values.py`, 10 000 000
//! simulations per sample size, BSD-3; figures only), restricted to the levels MATLAB uses.
//! Between tabulated sample sizes we interpolate √n·cv linearly in 1/√n (the statistic
//! scales as 1/√n), which is much closer to Monte-Carlo truth than interpolating cv
//! linearly in n: at n = 150 it gives p = 0.0235 against a 400 000-sample Monte-Carlo
//! 0.0223, where statsmodels' linear-in-n gives 0.0372; at n = 398 the 5 % critical value
//! is 0.0451, the value MATLAB's documentation prints for `lillietest(MPG)` on carbig.
//! Above n = 1600 the statsmodels asymptotic fit log cv = b_α + c₁ log n + c₂ log² n is used.
//! At tabulated n the p-value equals statsmodels `lilliefors(x, pvalmethod='table')`
//! whenever that lies in [0.001, 0.5].

use statrs::function::erf::erfc;

/// Significance levels (right-tail probabilities) of the table columns, increasing.
pub const ALPHAS: [f64; 10] = [0.001, 0.003, 0.005, 0.01, 0.025, 0.05, 0.075, 0.1, 0.25, 0.5];

/// Sample sizes of the table rows.
pub const SIZES: [f64; 26] = [
    4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0, 16.0, 17.0, 18.0, 19.0, 20.0, 25.0,
    30.0, 40.0, 50.0, 100.0, 200.0, 400.0, 800.0, 1600.0,
];

/// Critical values: row = sample size (`SIZES`), column = significance level (`ALPHAS`).
/// Source: statsmodels 0.15.0 `normal_crit_vals` (percentiles 99.9 … 50).
#[rustfmt::skip]
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
const CRIT: [[f64; 10]; 26] = [
    [0.43265213, 0.4261507, 0.42157653, 0.41307904, 0.39563998, 0.37521968, 0.35917374, 0.34532673, 0.29341032, 0.25828924], // n = 4
    [0.4386304, 0.42293504, 0.41322814, 0.39671728, 0.36727643, 0.34309223, 0.32936832, 0.31900772, 0.27766941, 0.2333944], // n = 5
    [0.42304439, 0.40001813, 0.38760943, 0.37038945, 0.3456671, 0.32338252, 0.30829444, 0.29713753, 0.2585473, 0.2186713], // n = 6
    [0.40078798, 0.37908881, 0.3678189, 0.35070348, 0.32532967, 0.3042307, 0.29068512, 0.28031415, 0.24243592, 0.20617949], // n = 7
    [0.38252055, 0.3603517, 0.34911188, 0.33279908, 0.30862157, 0.28804474, 0.27501697, 0.2652001, 0.22936164, 0.19477376], // n = 8
    [0.36524182, 0.34406772, 0.33312043, 0.31708299, 0.29383667, 0.27415243, 0.26161129, 0.25223085, 0.21822055, 0.18510669], // n = 9
    [0.35061378, 0.32960742, 0.31888089, 0.30341763, 0.2809226, 0.26202351, 0.25001629, 0.24098605, 0.20848607, 0.17679904], // n = 10
    [0.33743951, 0.31678589, 0.30646087, 0.29148756, 0.26961902, 0.25142048, 0.23987246, 0.23119563, 0.19993088, 0.1695621], // n = 11
    [0.32558601, 0.30538827, 0.29526801, 0.28077229, 0.25959488, 0.24194831, 0.23082937, 0.22244871, 0.19233706, 0.16313672], // n = 12
    [0.31445229, 0.29504428, 0.28519234, 0.27100552, 0.25054975, 0.23346007, 0.22267463, 0.21463087, 0.18555597, 0.15739248], // n = 13
    [0.30466148, 0.28555592, 0.2760657, 0.26231339, 0.2423819, 0.22585144, 0.21536969, 0.2075745, 0.17944478, 0.15221479], // n = 14
    [0.29551017, 0.27706522, 0.26772298, 0.25427802, 0.23499116, 0.21891697, 0.20879449, 0.2011939, 0.17390304, 0.14751778], // n = 15
    [0.28745211, 0.26913735, 0.26003621, 0.24703504, 0.22822187, 0.21257643, 0.20274039, 0.19537444, 0.16885124, 0.14327014], // n = 16
    [0.2798316, 0.26200104, 0.25306469, 0.2402864, 0.22204864, 0.20683438, 0.19722541, 0.1900207, 0.16422592, 0.13936135], // n = 17
    [0.27285099, 0.25527246, 0.24665892, 0.23420221, 0.2163409, 0.20145911, 0.1921063, 0.18509495, 0.15996707, 0.13575222], // n = 18
    [0.26624557, 0.24912401, 0.24068403, 0.22854301, 0.21105313, 0.19652196, 0.18736281, 0.18052002, 0.15602767, 0.1324079], // n = 19
    [0.2602868, 0.24349604, 0.23513834, 0.22327259, 0.20610189, 0.19190794, 0.18297149, 0.1762829, 0.15236687, 0.12930804], // n = 20
    [0.2350391, 0.21979198, 0.21221932, 0.2013265, 0.18582499, 0.17300926, 0.16493761, 0.15889286, 0.1373056, 0.11656692], // n = 25
    [0.21612086, 0.20198353, 0.19492393, 0.18492078, 0.17058849, 0.15878307, 0.15138566, 0.14586121, 0.12603791, 0.10701841], // n = 30
    [0.18870328, 0.17633078, 0.17009968, 0.16131916, 0.14877502, 0.13850018, 0.13202416, 0.12719016, 0.10994266, 0.09339439], // n = 40
    [0.16985345, 0.15854061, 0.15299605, 0.14504504, 0.1337458, 0.12444044, 0.11863768, 0.11431303, 0.09882109, 0.08395875], // n = 50
    [0.12161442, 0.11338394, 0.10937278, 0.10373761, 0.09564506, 0.08900091, 0.08483991, 0.08173283, 0.07068396, 0.06011456], // n = 100
    [0.08663425, 0.08074047, 0.07788879, 0.0738379, 0.06809025, 0.06336215, 0.06041126, 0.05820564, 0.05036816, 0.04286406], // n = 200
    [0.06145404, 0.05733374, 0.05530289, 0.0524239, 0.04834792, 0.04500619, 0.04290933, 0.04135097, 0.03580284, 0.03049198], // n = 400
    [0.04361741, 0.0406419, 0.03922491, 0.03718247, 0.03429131, 0.03192094, 0.03043873, 0.02933599, 0.02540595, 0.02164634], // n = 800
    [0.03088286, 0.02879721, 0.02777611, 0.02634302, 0.02429563, 0.02262168, 0.02157469, 0.02079512, 0.0180115, 0.0153528], // n = 1600
];

/// Asymptotic fit for n > 1600: log cv = B[α] + C1 log n + C2 (log n)² (statsmodels
/// `normal_asymp_crit_vals`).
#[rustfmt::skip]
#[allow(clippy::excessive_precision, clippy::unreadable_literal)]
const ASYM_B: [f64; 10] =
    [0.04129756, -0.0281863, -0.06398777, -0.11709649, -0.1979977, -0.26969888, -0.31737193, -0.35446139, -0.49861004, -0.6607348];
const ASYM_C1: f64 = -0.45068579;
const ASYM_C2: f64 = -0.00356741;

/// Why a p-value was clipped to the table's range.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PClip {
    /// The statistic exceeds the 0.001 critical value: p < 0.001, reported as 0.001.
    BelowTable,
    /// The statistic is below the 0.5 critical value: p > 0.5, reported as 0.5.
    AboveTable,
}

impl PClip {
    /// The warning MATLAB prints in the same situation.
    pub fn warning(self) -> &'static str {
        match self {
            PClip::BelowTable => "p is less than the smallest tabulated value, returning 0.001",
            PClip::AboveTable => "p is greater than the largest tabulated value, returning 0.5",
        }
    }
}

/// Result of a Lilliefors test.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Lilliefors {
    pub n: usize,
    /// Kolmogorov–Smirnov statistic with estimated mean and standard deviation.
    pub kstat: f64,
    /// Critical value at `alpha`.
    pub critval: f64,
    pub alpha: f64,
    /// p-value from the table, in [0.001, 0.5].
    pub p: f64,
    /// Set when `p` is a bound of the table rather than an interpolated value.
    pub p_clip: Option<PClip>,
    /// `true` when normality is rejected at `alpha` (kstat > critval).
    pub h: bool,
}

fn norm_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / std::f64::consts::SQRT_2)
}

/// The Lilliefors (KS) statistic of `x`; `None` when n < 2 or the spread is zero.
pub fn kstat(x: &[f64]) -> Option<f64> {
    let m = super::mean(x)?;
    let s = super::std(x)?;
    if s.is_nan() || s <= 0.0 {
        return None;
    }
    let mut z: Vec<f64> = x.iter().map(|v| (v - m) / s).collect();
    z.sort_by(f64::total_cmp);
    let n = z.len() as f64;
    let mut d = 0.0f64;
    // Tied values share F; the maxima over all i already take the first and last index of
    // each tie group, which is the ECDF step there.
    for (i, zi) in z.iter().enumerate() {
        let f = norm_cdf(*zi);
        d = d.max((i + 1) as f64 / n - f).max(f - i as f64 / n);
    }
    Some(d)
}

/// Critical values of every tabulated level for sample size `n` (≥ 4).
pub fn critical_row(n: usize) -> [f64; 10] {
    let nf = n as f64;
    if nf > SIZES[SIZES.len() - 1] {
        let l = nf.ln();
        return ASYM_B.map(|b| (b + ASYM_C1 * l + ASYM_C2 * l * l).exp());
    }
    let j = SIZES.iter().position(|&s| s >= nf).unwrap_or(SIZES.len() - 1);
    if SIZES[j] == nf || j == 0 {
        return CRIT[j];
    }
    let (n1, n2) = (SIZES[j - 1], SIZES[j]);
    let u = (1.0 / nf.sqrt() - 1.0 / n1.sqrt()) / (1.0 / n2.sqrt() - 1.0 / n1.sqrt());
    let mut row = [0.0; 10];
    for (k, r) in row.iter_mut().enumerate() {
        let a = CRIT[j - 1][k] * n1.sqrt();
        let b = CRIT[j][k] * n2.sqrt();
        *r = (a + u * (b - a)) / nf.sqrt();
    }
    row
}

/// Critical value at significance level `alpha` ∈ [0.001, 0.5] for sample size `n`,
/// linear in alpha between tabulated levels.
pub fn critical_value(n: usize, alpha: f64) -> f64 {
    let row = critical_row(n);
    let k = ALPHAS.iter().position(|&a| a >= alpha).unwrap_or(ALPHAS.len() - 1).max(1);
    let (a1, a2) = (ALPHAS[k - 1], ALPHAS[k]);
    let u = ((alpha - a1) / (a2 - a1)).clamp(0.0, 1.0);
    row[k - 1] + u * (row[k] - row[k - 1])
}

/// p-value of statistic `d` for sample size `n` by inverse interpolation in the table.
pub fn p_value(n: usize, d: f64) -> (f64, Option<PClip>) {
    let row = critical_row(n);
    // Critical values decrease as alpha increases.
    if d > row[0] {
        return (ALPHAS[0], Some(PClip::BelowTable));
    }
    if d < row[ALPHAS.len() - 1] {
        return (ALPHAS[ALPHAS.len() - 1], Some(PClip::AboveTable));
    }
    for k in 1..ALPHAS.len() {
        if d >= row[k] {
            let u = (row[k - 1] - d) / (row[k - 1] - row[k]);
            return (ALPHAS[k - 1] + u * (ALPHAS[k] - ALPHAS[k - 1]), None);
        }
    }
    (ALPHAS[ALPHAS.len() - 1], None)
}

/// Lilliefors test of the composite hypothesis "`x` is normal" at level `alpha`
/// (MATLAB's default 0.05; MATLAB accepts 0.001 ≤ alpha ≤ 0.5, and so do we).
pub fn lillietest(x: &[f64], alpha: f64) -> Result<Lilliefors, String> {
    if x.len() < 4 {
        return Err(format!("Lilliefors test needs at least 4 values (got {})", x.len()));
    }
    if !(0.001..=0.5).contains(&alpha) {
        return Err(format!("Lilliefors significance level must be in [0.001, 0.5] (got {alpha})"));
    }
    let kstat = kstat(x).ok_or("Lilliefors test undefined: all values are equal (zero variance)")?;
    let critval = critical_value(x.len(), alpha);
    let (p, p_clip) = p_value(x.len(), kstat);
    Ok(Lilliefors { n: x.len(), kstat, critval, alpha, p, p_clip, h: kstat > critval })
}

#[cfg(test)]
pub(crate) mod tests_data {
    include!("lilliefors_data.rs");
}

#[cfg(test)]
mod tests {
    use super::tests_data::*;
    use super::*;

    // statsmodels 0.15.0 lilliefors(x, dist='norm', pvalmethod='table'), computed once by
    // scripts/score/reference_stats.py on the samples in lilliefors_data.rs:
    //   normal30   n=30  D=0.12509452346396488 p=0.26240025416066565
    //   uniform30  n=30  D=0.13610515491585273 p=0.1738226361212356
    //   expo20     n=20  D=0.19112702399828607 p=0.05218463708103872
    //   skew10     n=10  D=0.2165730499425192  p=0.2126754542194217
    //   normal75   n=75  D=0.07192029331397765 p=0.5027510155635424  (> 0.5: MATLAB clips)
    //   uniform150 n=150 D=0.07910140932921422 p=0.03716226195689418 (n not in the table)
    //   expo100    n=100 D=0.17832004828844183 p=0.001 (bound)
    //   quantiles20 n=20 D=0.0264603072321703 p=0.99 (statsmodels' upper bound; MATLAB 0.5)
    //   Monte Carlo P(D > 0.0791014 | n = 150) = 0.022255 (400 000 samples, seed 7)
    //   Monte Carlo P(D > 0.0719203 | n = 75) = 0.4347475 (400 000 samples, seed 7)

    #[test]
    fn statistic_matches_statsmodels() {
        let cases: [(&[f64], f64); 7] = [
            (&NORMAL30, 0.12509452346396488),
            (&UNIFORM30, 0.13610515491585273),
            (&EXPO20, 0.19112702399828607),
            (&SKEW10, 0.2165730499425192),
            (&NORMAL75, 0.07192029331397765),
            (&UNIFORM150, 0.07910140932921422),
            (&EXPO100, 0.17832004828844183),
        ];
        for (x, d) in cases {
            assert!((kstat(x).unwrap() - d).abs() < 1e-9, "n={} {} vs {d}", x.len(), kstat(x).unwrap());
        }
    }

    #[test]
    fn p_values_at_tabulated_sizes_match_statsmodels_table() {
        for (x, p) in [
            (&NORMAL30[..], 0.26240025416066565),
            (&UNIFORM30[..], 0.1738226361212356),
            (&EXPO20[..], 0.05218463708103872),
            (&SKEW10[..], 0.2126754542194217),
        ] {
            let r = lillietest(x, 0.05).unwrap();
            assert!((r.p - p).abs() < 1e-9, "n={} p={} want {p}", x.len(), r.p);
            assert_eq!(r.p_clip, None);
            assert_eq!(r.h, r.p < 0.05);
        }
    }

    #[test]
    fn p_values_are_clipped_like_matlab() {
        let r = lillietest(&QUANTILES20, 0.05).unwrap();
        assert!((r.kstat - 0.0264603072321703).abs() < 1e-9);
        assert_eq!((r.p, r.p_clip, r.h), (0.5, Some(PClip::AboveTable), false));
        let r = lillietest(&EXPO100, 0.05).unwrap();
        assert_eq!((r.p, r.p_clip, r.h), (0.001, Some(PClip::BelowTable), true));
        assert!(PClip::BelowTable.warning().contains("returning 0.001"));
    }

    #[test]
    fn interpolation_between_sizes_is_close_to_monte_carlo() {
        // Monte Carlo 0.022255 ± 0.00023 (1 s.e.); the table interpolation adds its own
        // error from interpolating linearly in alpha between 0.01 and 0.025.
        let r = lillietest(&UNIFORM150, 0.05).unwrap();
        assert!((r.p - 0.022255).abs() < 0.0015, "p = {}", r.p);
        assert!(r.h);
        // statsmodels' linear-in-n interpolation gives 0.5028 here; Monte Carlo 0.4347.
        let r = lillietest(&NORMAL75, 0.05).unwrap();
        assert!((r.p - 0.4347475).abs() < 0.01, "p = {}", r.p);
        assert_eq!(r.p_clip, None);
    }

    #[test]
    fn critical_values_match_matlab_documentation() {
        // MATLAB doc, lillietest(MPG) on carbig (398 values): c = 0.0451.
        assert!((critical_value(398, 0.05) - 0.0451).abs() < 0.00005, "{}", critical_value(398, 0.05));
        // At tabulated sizes the row is the table itself.
        assert_eq!(critical_value(30, 0.05), 0.15878307);
        assert_eq!(critical_value(20, 0.001), 0.2602868);
        // Lilliefors (1967) Table 1, n = 30, alpha = 0.05: 0.161 (1000-sample Monte Carlo).
        assert!((critical_value(30, 0.05) - 0.161).abs() < 0.004);
        // Beyond the table, the asymptotic fit joins the last row continuously.
        let (a, b) = (critical_row(1600), critical_row(1601));
        for k in 0..10 {
            assert!((a[k] - b[k]).abs() / a[k] < 0.005, "{k}: {} {}", a[k], b[k]);
        }
        // Rows decrease with alpha and with n (not from n = 4 to 5 at alpha = 0.001: the
        // statistic of 4 values is bounded, so the table row is too).
        for n in [7, 22, 33, 120, 555, 999, 5000] {
            let r = critical_row(n);
            assert!(r.windows(2).all(|w| w[0] > w[1]), "n={n} {r:?}");
            let r2 = critical_row(n + 1);
            assert!(r.iter().zip(&r2).all(|(a, b)| a > b), "n={n}");
        }
    }

    #[test]
    fn p_value_is_continuous_and_decreasing_in_the_statistic() {
        let mut last = 1.0;
        for i in 0..400 {
            let d = 0.05 + i as f64 * 0.0005;
            let (p, _) = p_value(60, d);
            assert!(p <= last + 1e-15, "d={d}");
            assert!((last - p) < 0.02 || last == 1.0, "jump at d={d}: {last} -> {p}");
            last = p;
        }
    }

    #[test]
    fn refuses_what_it_cannot_compute() {
        assert!(lillietest(&[1.0, 2.0, 3.0], 0.05).unwrap_err().contains("at least 4"));
        assert!(lillietest(&[1.0; 5], 0.05).unwrap_err().contains("zero variance"));
        assert!(lillietest(&NORMAL30, 0.6).unwrap_err().contains("[0.001, 0.5]"));
    }
}
