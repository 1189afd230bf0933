#!/usr/bin/env python3
"""Writes the VQF fixture of lib/orient (testdata/orient/vqf_broad14_*.csv) from BROAD trial
14 with the reference implementation (PyPI `vqf` 2.1.2). Run once; tests do not need Python.

Excerpt: samples 68 s to 90 s of 14_undisturbed_slow_translation_with_breaks_B (motion,
a 9-s rest, motion), every 5th sample (285.714 Hz / 5 = 57.14 Hz, Ts = 0.0175 s), values
rounded to 6 decimals (the reference is fed the rounded values, so both sides see the same
input). Output: the reference's online `VQF(Ts).updateBatch` quat6D, bias and rest, and
`offlineVQF` quat6D and bias, at every 5th row of the excerpt.
"""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
import numpy as np
import broad
import vqf

d = broad.load("14_undisturbed_slow_translation_with_breaks_B")
fs = d["fs"]
k0, k1, step = int(68 * fs), int(90 * fs), 5
gyr = np.round(d["gyr"][k0:k1:step], 6)
acc = np.round(d["acc"][k0:k1:step], 6)
ts = step / fs
here = os.path.dirname(os.path.abspath(__file__))
np.savetxt(os.path.join(here, "vqf_broad14_input.csv"), np.hstack([gyr, acc]), delimiter=",",
           fmt="%.6f", header=f"ts={ts!r}\ngyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z", comments="# ")
on = vqf.VQF(ts).updateBatch(np.ascontiguousarray(gyr), np.ascontiguousarray(acc))
off = vqf.offlineVQF(np.ascontiguousarray(gyr), np.ascontiguousarray(acc), None, ts)
rows = np.arange(0, len(gyr), 5)
out = np.hstack([rows[:, None], on["quat6D"][rows], on["bias"][rows], on["restDetected"][rows, None],
                 off["quat6D"][rows], off["bias"][rows]])
np.savetxt(os.path.join(here, "vqf_broad14_ref.csv"), out, delimiter=",", fmt="%.15g",
           header=f"vqf {vqf.__version__ if hasattr(vqf, '__version__') else '2.1.2'}\n"
           "row,on_w,on_x,on_y,on_z,on_bx,on_by,on_bz,on_rest,off_w,off_x,off_y,off_z,off_bx,off_by,off_bz",
           comments="# ")
print(len(gyr), "samples,", len(rows), "reference rows; rest samples online:", int(on["restDetected"].sum()))
