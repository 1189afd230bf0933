#!/usr/bin/env python3
"""The recordings of testdata/cli/vicon-align/pairing.in (synthetic, exact; project issue 19
item 1): a rigid body turning with w(t) = [1.5 sin 1.3t, cos 2.1t, 0.8 sin 0.7t + 0.5] rad/s,
mocap rigid-body pose at 20 Hz for 30 s, IMU gyro at 40 Hz on a clock 0.3 s behind.
- right.imu.ndjson: the body's own rate seen through a fixed 10° IMU-to-cluster rotation
  (a taped-on cluster): the pairing is right, residual ratio ~0.
- wrong.imu.ndjson: the same rate norms |w(t)| but about an axis that turns slowly
  (0.4 rad/s about z): norms correlate perfectly, so the clock search succeeds, yet no
  fixed rotation maps the cluster's rates onto these - another trial's IMU would look so."""
import json
import numpy as np
from scipy.spatial.transform import Rotation as R

def w(t):
    return np.array([1.5 * np.sin(1.3 * t), np.cos(2.1 * t), 0.8 * np.sin(0.7 * t) + 0.5])

dt = 1e-3
ts = np.arange(0, 31.0 + dt / 2, dt)
rots = [R.identity()]
for t in ts[:-1]:
    rots.append(rots[-1] * R.from_rotvec(w(t + dt / 2) * dt))
out = "../cli/vicon-align/pairing.in/"
with open(out + "mocap.ndjson", "w") as f:
    for k in range(600):
        t = k / 20
        x, y, z, s = rots[int(round(t / dt))].as_quat()
        q = [s, x, y, z] if s >= 0 else [-s, -x, -y, -z]
        f.write(json.dumps({"t": round(t, 2), "ref_q": [round(v, 6) for v in q]}, separators=(",", ":")) + "\n")
mount = R.from_rotvec(np.radians(10.0) * np.array([0.6, 0.0, 0.8]))
for name, rate in [("right", lambda t: mount.apply(w(t))),
                   ("wrong", lambda t: R.from_rotvec([0.0, 0.0, 0.4 * t]).apply(w(t)))]:
    with open(out + name + ".imu.ndjson", "w") as f:
        for k in range(1230):
            ti = k / 40
            g = rate(ti + 0.3)
            f.write(json.dumps({"t": round(ti, 3), "gyr": [round(v, 5) for v in g]}, separators=(",", ":")) + "\n")
