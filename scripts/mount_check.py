#!/usr/bin/env python3
"""mount_check.py CH3DIR — vicon-align --mount against the simulator's truth.

For every recording REC of a chapter-3 run kept with KEEP=1 (`make chapter3-tune KEEP=1`),
the angle between the rotation vicon-align fitted and applied (CH3DIR/recordings/REC/
align.json `mount_q`) and the true IMU-to-cluster rotation of the simulated mounting
(CH3DIR/sim/REC/meta.json `mocap.imu_to_cluster_q`). Prints the range over the recordings."""
import glob
import json
import math
import os
import sys

import numpy as np


def mat(q):
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


root = sys.argv[1]
err, true_deg, skipped = [], [], []
for d in sorted(glob.glob(f"{root}/recordings/*/")):
    rec = os.path.basename(d.rstrip("/"))
    est = json.load(open(f"{d}/align.json")).get("mount_q")
    meta = f"{root}/sim/{rec}/meta.json"
    if est is None or not os.path.exists(meta):
        skipped.append(rec)
        continue
    m = json.load(open(meta))["mocap"]
    r = mat(est) @ mat(m["imu_to_cluster_q"]).T
    err.append(math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2)))))
    true_deg.append(m["imu_to_cluster_deg"])
if not err:
    sys.exit(f"mount_check.py: no recording of {root} has both align.json mount_q and sim/REC/meta.json (KEEP=1?)")
print(f"{len(err)} recordings: true mounting {min(true_deg):.2f}–{max(true_deg):.2f}°, "
      f"fitted within {min(err):.2f}–{max(err):.2f}° of it" + (f"; skipped {len(skipped)}" if skipped else ""))
