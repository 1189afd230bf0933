#!/usr/bin/env python3
"""Reference values for lib/score/src/stats/*.rs tests (run once; numbers pasted into the tests).

statsmodels 0.15.0 lilliefors(pvalmethod='table') and scipy 1.17.1 ttest_rel. The samples
are printed with 17 significant digits so the Rust tests use exactly the same numbers.
"""
import numpy as np
from scipy import stats
from statsmodels.stats.diagnostic import lilliefors

rng = np.random.default_rng(20250101)
samples = {
    "normal30": rng.normal(1.2, 0.3, 30),
    "uniform30": rng.uniform(0.0, 1.0, 30),
    "expo20": rng.exponential(1.0, 20),
    "skew10": np.r_[rng.normal(0, 1, 8), 3.5, 4.0],
    "normal75": rng.normal(-2.0, 5.0, 75),
    "uniform150": rng.uniform(-1.0, 1.0, 150),
    "expo100": rng.exponential(1.0, 100),
}
# a tabulated size with p > 0.5 (MATLAB clips to 0.5): normal quantiles, nearly perfect fit
samples["quantiles20"] = stats.norm.ppf((np.arange(1, 21) - 0.5) / 20) * 2.0 + 10.0

for name, x in samples.items():
    d, p = lilliefors(x, dist="norm", pvalmethod="table")
    print(f"// {name}: n={len(x)} D={float(d)!r} p_table={float(p)!r}")
    print("const %s: [f64; %d] = [%s];" % (name.upper(), len(x), ", ".join(f"{v:.17g}" for v in x)))

# paired t-test on two 30-slide distributions (IMU vs Vicon displacement, m)
vicon = rng.normal(0.15, 0.004, 30)
imu = vicon + rng.normal(0.002, 0.01, 30)
r = stats.ttest_rel(imu, vicon)
ci = r.confidence_interval(0.95)
print(f"// ttest_rel(imu, vicon): t={float(r.statistic)!r} p={float(r.pvalue)!r} df={int(r.df)} ci=({float(ci.low)!r}, {float(ci.high)!r})")
print("const IMU: [f64; 30] = [%s];" % ", ".join(f"{v:.17g}" for v in imu))
print("const VICON: [f64; 30] = [%s];" % ", ".join(f"{v:.17g}" for v in vicon))
r = stats.ttest_rel(samples["normal30"], samples["uniform30"])
print(f"// ttest_rel(normal30, uniform30): t={float(r.statistic)!r} p={float(r.pvalue)!r}")

# Monte-Carlo check of the interpolation between table rows (n = 150 is not a row):
# P(D > D_obs) under normality, 400 000 samples of n = 150, seed 7.
def ks_norm(z):
    n = z.shape[1]
    z = np.sort((z - z.mean(1, keepdims=True)) / z.std(1, ddof=1, keepdims=True), axis=1)
    f = stats.norm.cdf(z)
    i = np.arange(1, n + 1)
    return np.maximum((i / n - f).max(1), (f - (i - 1) / n).max(1))
for name in ["uniform150", "normal75"]:
    x = samples[name]
    d_obs = lilliefors(x, pvalmethod="table")[0]
    mc = np.random.default_rng(7)
    hits = sum(int((ks_norm(mc.normal(size=(50000, len(x)))) > d_obs).sum()) for _ in range(8))
    print(f"// Monte Carlo P(D > {float(d_obs)!r} | n={len(x)}) = {hits / 400000!r} (400000 samples, seed 7)")
