"""Writes slides_small.ndjson: three synthetic cart slides at 100 Hz for slide-segment's goldens.

Each slide: rest, 0.38 s of constant acceleration 2.1 m/s² along x, then the collision as a
damped oscillator released at rest with the impact speed (15 Hz, sigma = 12/s), the
acceleration of x(s) = v/wd e^(-sigma s) sin(wd s). Collisions at samples 300, 800, 1300.
Made by us (no third-party data).
"""
import json
import math

dt, n, impacts = 0.01, 1500, [300, 800, 1300]
with open("slides_small.ndjson", "w") as f:
    for i in range(n):
        a = 0.0
        for k in impacts:
            s = (i - k) * dt
            if -0.38 <= s < 0:
                a = 2.1
            elif 0 <= s < 1.5:
                wd, sig, v = 2 * math.pi * 15, 12.0, 2.1 * 0.38
                a = v * math.exp(-sig * s) * (-2 * sig * math.cos(wd * s) + (sig * sig / wd - wd) * math.sin(wd * s))
        rec = {"t": round(i * dt, 6), "acc_free": [round(a, 6), 0.0, 0.0], "run": "demo"}
        f.write(json.dumps(rec, separators=(",", ":")) + "\n")
