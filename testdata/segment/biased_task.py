#!/usr/bin/env python3
"""biased_task.py > biased_task.ndjson: the input of the CLI golden rest-bias.toml.

One drinking task at 20 Hz: four minimum-jerk rotations (3 s each, 0.5 rad about z, true
onsets 3.0, 8.5, 14.0, 19.5 s, offsets 3 s later) separated by 2.5 s holds, 3 s of rest before and after, on a
residual gyroscope bias of (0.014, -0.001, 0) rad/s (perpendicular to the rotations) plus a
deterministic uniform noise of +-5e-4 rad/s per axis (a fixed LCG, no library).
"""
seed = 12345


def noise():
    global seed
    seed = (seed * 6364136223846793005 + 1442695040888963407) % 2**64
    return ((seed >> 11) / 2**53 - 0.5) * 1e-3


onsets = [3.0, 8.5, 14.0, 19.5]
for i in range(int(25.5 * 20) + 1):
    t = i / 20
    w = 0.0
    for s in onsets:
        u = (t - s) / 3
        if 0 <= u <= 1:
            w += 0.5 / 3 * 30 * u * u * (1 - u) ** 2
    print('{"t":%.2f,"gyr":[%.5f,%.5f,%.5f]}' % (t, 0.014 + noise(), -0.001 + noise(), w + noise()))
