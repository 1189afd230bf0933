#!/usr/bin/env python3
"""Inclination error of `orient` against BROAD's optical truth, per trial and β.

Usage: scripts/broad_inclination.py [--json OUT]
For each of the four BROAD trials (one task from the first sample; the leading static
period gives the initial attitude and, by default, the gyroscope bias), runs
`target/release/orient` for each β and each gyroscope-bias option, and computes the
inclination error: the angle between the gravity direction in the sensor frame from
orient's q and from the optical `opt_quat` (both sensor → a z-up frame), i.e. the error
with heading removed. RMS over the samples with movement == 1 and a finite opt_quat,
degrees. Prints a Markdown table (copied into docs/orient.md) and the best β (smallest
mean RMS over the four trials). Then the same error for every `--method` that runs on a
stream without segmentation labels (madgwick, vqf, vqf-offline; rest-anchored needs
`task`/`phase`/`moving`, which BROAD lacks) and, when the PyPI package `vqf` is installed,
for the reference VQF (`VQF(Ts).updateBatch`, `offlineVQF`) as a cross-check. Exits 77
when the data or Python packages are missing.
"""

import argparse
import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
try:
    import numpy as np
    import broad
except ImportError as e:  # pragma: no cover
    print(f"broad_inclination: skipped: {e}", file=sys.stderr)
    sys.exit(77)

METHODS = ["madgwick", "vqf", "vqf-offline"]
BETAS = [0.005, 0.01, 0.02, 0.025, 0.03, 0.035, 0.04, 0.05, 0.1, 0.2]


def inclination_rms(q, d):
    ok = (d["movement"] == 1) & np.all(np.isfinite(d["opt_quat"]), axis=1)
    a = broad.gravity_in_sensor(q[ok])
    b = broad.gravity_in_sensor(d["opt_quat"][ok] / np.linalg.norm(d["opt_quat"][ok], axis=1)[:, None])
    c = np.sum(a * b, axis=1)
    s = np.linalg.norm(np.cross(a, b), axis=1)
    e = np.degrees(np.arctan2(s, c))
    return float(np.sqrt(np.mean(e * e))), int(ok.sum())


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json")
    a = ap.parse_args()
    if not all(os.path.exists(os.path.join(broad.DATA, t + ".mat")) for t in broad.TRIALS):
        print(f"broad_inclination: skipped: BROAD trials missing in {broad.DATA}", file=sys.stderr)
        sys.exit(77)
    res = {}
    for t in broad.TRIALS:
        d = broad.load(t)
        stream = broad.to_ndjson(d, mag=False)
        # The whole trial is one task held in memory (--gravity mean, and the methods that
        # hold a segment): more than orient's default --max-task-samples.
        hold = ["--max-task-samples", str(len(d["acc"]) + 1)]
        for bias in [True, False]:
            for beta in BETAS:
                args = ["--beta", str(beta)] + ([] if bias else ["--no-gyro-bias"])
                q = broad.run_orient(stream, args + hold)
                rms, n = inclination_rms(q, d)
                res.setdefault(t, {}).setdefault("bias" if bias else "no_bias", {})[beta] = {"rms_deg": rms, "samples": n}
        for m in METHODS:
            q = broad.run_orient(stream, ["--method", m] + hold)
            rms, n = inclination_rms(q, d)
            res[t].setdefault("methods", {})[m] = {"rms_deg": rms, "samples": n}
        try:
            import vqf
        except ImportError:
            vqf = None
        if vqf is not None:
            ts, gyr, acc = 1.0 / d["fs"], np.ascontiguousarray(d["gyr"]), np.ascontiguousarray(d["acc"])
            for name, q in [("reference VQF (PyPI vqf)", vqf.VQF(ts).updateBatch(gyr, acc)["quat6D"]),
                            ("reference offlineVQF (PyPI vqf)", vqf.offlineVQF(gyr, acc, None, ts)["quat6D"])]:
                rms, n = inclination_rms(q, d)
                res[t]["methods"][name] = {"rms_deg": rms, "samples": n}
        print(f"{t}: done", file=sys.stderr)
    mean = {(k, b): np.mean([res[t][k][b]["rms_deg"] for t in broad.TRIALS]) for k in ["bias", "no_bias"] for b in BETAS}
    best = {k: min(BETAS, key=lambda b: mean[(k, b)]) for k in ["bias", "no_bias"]}
    print("| trial | samples (movement = 1) | β = 0.03, bias removed | β = 0.03, `--no-gyro-bias` | "
          f"β = {best['bias']} (best), bias removed | β = {best['no_bias']} (best), `--no-gyro-bias` |")
    print("|---|---|---|---|---|---|")
    for t in broad.TRIALS:
        r = res[t]
        print(f"| {t} | {r['bias'][0.03]['samples']} | {r['bias'][0.03]['rms_deg']:.2f}° | {r['no_bias'][0.03]['rms_deg']:.2f}° | "
              f"{r['bias'][best['bias']]['rms_deg']:.2f}° | {r['no_bias'][best['no_bias']]['rms_deg']:.2f}° |")
    print(f"| mean | | {mean[('bias', 0.03)]:.2f}° | {mean[('no_bias', 0.03)]:.2f}° | "
          f"{mean[('bias', best['bias'])]:.2f}° | {mean[('no_bias', best['no_bias'])]:.2f}° |")
    print()
    print("Mean RMS over the four trials by β (bias removed / --no-gyro-bias): " + ", ".join(
        f"{b}: {mean[('bias', b)]:.2f}° / {mean[('no_bias', b)]:.2f}°" for b in BETAS))
    print()
    names = list(res[broad.TRIALS[0]]["methods"])
    print("Inclination RMS by `--method` (defaults; madgwick β = 0.03, static-period bias removed):")
    print()
    print("| trial | " + " | ".join(f"`{m}`" if m in METHODS else m for m in names) + " |")
    print("|---|" + "--:|" * len(names))
    for t in broad.TRIALS:
        print(f"| {t} | " + " | ".join(f"{res[t]['methods'][m]['rms_deg']:.3f}°" for m in names) + " |")
    for label, f in [("mean", np.mean), ("median", np.median)]:
        print(f"| {label} | " + " | ".join(f"{f([res[t]['methods'][m]['rms_deg'] for t in broad.TRIALS]):.3f}°" for m in names) + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"betas": BETAS, "best": best, "trials": {t: {k: ({str(b): v for b, v in r.items()} if k != "methods" else r) for k, r in res[t].items()} for t in res}}, f, indent=1)


if __name__ == "__main__":
    main()
