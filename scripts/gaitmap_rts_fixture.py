#!/usr/bin/env python3
"""Produce testdata/rts/: gaitmap's RtsKalman (defaults) on the shared gaitmap walk.

Usage: python3 scripts/gaitmap_rts_fixture.py [--data /work/shared/data/gaitmap] [--n 3000]
       [--every 4] [--out testdata/rts]

Needs `pip install gaitmap` (2.6.0 was used; its code is not part of this repository, only
the outputs). Input: the left foot sensor of imu_sample.csv (204.8 Hz, acc m/s², gyr deg/s),
its first N samples, rounded to 6 decimals (the rounded values are what gaitmap is run on and
what is stored, so the fixture is self-consistent). Writes:

- gaitmap_imu.csv: acc_x..acc_z (m/s²), gyr_x..gyr_z (deg/s), zupt (0/1: gaitmap's default
  NormZuptDetector output, `per_sample_zupts_`), one row per IMU sample;
- gaitmap_rts.csv: every EVERY-th state of RtsKalman's output (N + 1 states: state 0 is the
  initial one, state i + 1 follows sample i) plus the last: state, pos (m), vel (m/s), and the
  orientation quaternion x, y, z, w (gaitmap's order);
- PROVENANCE: versions and parameters.
"""
import argparse
import os

import numpy as np
import pandas as pd

import gaitmap
from gaitmap.trajectory_reconstruction import RtsKalman


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", default="/work/shared/data/gaitmap")
    ap.add_argument("--n", type=int, default=3000)
    ap.add_argument("--every", type=int, default=4)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "testdata", "rts"))
    a = ap.parse_args()
    raw = pd.read_csv(os.path.join(a.data, "imu_sample.csv"), header=[0, 1], index_col=0)
    cols = ["acc_x", "acc_y", "acc_z", "gyr_x", "gyr_y", "gyr_z"]
    left = raw["left_sensor"][cols].iloc[: a.n].round(6).reset_index(drop=True)
    rts = RtsKalman().estimate(left, sampling_rate_hz=204.8)
    # The detector's per-sample output, exactly as the filter used it.
    det = rts.zupt_detector.clone().detect(left, sampling_rate_hz=204.8)
    zupt = np.asarray(det.per_sample_zupts_, dtype=int)
    os.makedirs(a.out, exist_ok=True)
    imu = left.copy()
    imu["zupt"] = zupt
    imu.to_csv(os.path.join(a.out, "gaitmap_imu.csv"), index=False, float_format="%.6f")
    pos = rts.position_.to_numpy()
    vel = rts.velocity_.to_numpy()
    q = rts.orientation_object_.as_quat()
    idx = list(range(0, len(pos), a.every))
    if idx[-1] != len(pos) - 1:
        idx.append(len(pos) - 1)
    out = pd.DataFrame(
        np.column_stack([pos[idx], vel[idx], q[idx]]),
        columns=["pos_x", "pos_y", "pos_z", "vel_x", "vel_y", "vel_z", "q_x", "q_y", "q_z", "q_w"],
    )
    out.insert(0, "state", idx)
    out.to_csv(os.path.join(a.out, "gaitmap_rts.csv"), index=False, float_format="%.9g")
    with open(os.path.join(a.out, "PROVENANCE"), "w") as f:
        f.write(
            f"""gaitmap {gaitmap.__version__} (PyPI), numpy {np.__version__}, pandas {pd.__version__}.
Produced by scripts/gaitmap_rts_fixture.py --n {a.n} --every {a.every} from
/work/shared/data/gaitmap/imu_sample.csv (github.com/mad-lab-fau/gaitmap commit
05ad9716161cdfeb4ba9fcb28eb796df0420e48d, example_data/, MIT licence; see that folder's NOTES.md):
left_sensor, first {a.n} samples at 204.8 Hz, rounded to 6 decimals.
RtsKalman() with every default: initial_orientation [0, 0, 0, 1] (x, y, z, w), zupt_variance 10e-8,
velocity_error_variance 10e5, orientation_error_variance 10e-2, level_walking True,
level_walking_variance 10e-8, NormZuptDetector(sensor="gyr", window_length_s=0.05,
window_overlap=0.5, metric="maximum", inactive_signal_threshold=34.0).
gaitmap_imu.csv: the input and the detector's per-sample ZUPTs ({int(zupt.sum())} of {len(zupt)}).
gaitmap_rts.csv: every {a.every}th of the {len(pos)} output states (state i + 1 follows sample i), and the last.
"""
        )


if __name__ == "__main__":
    main()
