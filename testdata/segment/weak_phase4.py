#!/usr/bin/env python3
"""weak_phase4.py [none] > weak_phase4[_none].ndjson: inputs of the CLI goldens phase4-search*.toml.

One drinking task at 20 Hz on a residual gyroscope bias of (0.014, -0.001, 0) rad/s plus a
deterministic uniform noise of +-5e-4 rad/s per axis (a fixed LCG, no library): three
minimum-jerk rotations about z (2 s, 1.5 rad: peak 1.41 rad/s), true phases [4, 6], [10, 12],
[16, 18] s, 4 s holds; then a weak fourth phase [22, 24] s (0.06 rad: peak 0.056 rad/s, below
0.06 x max Omega) and 6 s of rest. With `none`: no fourth movement, and instead a 2 s
tilt-settling turn about y (0.07 rad, peak 0.066 rad/s) at [25, 27] s, outside the search window.
"""
import sys

none = len(sys.argv) > 1 and sys.argv[1] == "none"
seed = 4242


def noise():
    global seed
    seed = (seed * 6364136223846793005 + 1442695040888963407) % 2**64
    return ((seed >> 11) / 2**53 - 0.5) * 1e-3


def mj(t, t0, dur, theta):
    u = (t - t0) / dur
    return theta / dur * 30 * u * u * (1 - u) ** 2 if 0 <= u <= 1 else 0.0


for i in range(30 * 20 + 1):
    t = i / 20
    w = sum(mj(t, s, 2.0, 1.5) for s in (4.0, 10.0, 16.0))
    y = 0.0
    if none:
        y = mj(t, 25.0, 2.0, 0.07)
    else:
        w += mj(t, 22.0, 2.0, 0.06)
    print('{"t":%.2f,"gyr":[%.5f,%.5f,%.5f]}' % (t, 0.014 + noise(), -0.001 + y + noise(), w + noise()))
