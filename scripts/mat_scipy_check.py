#!/usr/bin/env python3
"""Read a MAT-file written by `imutraj-stream to-mat` with SciPy and print every variable as
JSON (NaN as null, cells as lists of strings), one line a variable, sorted by name.

An independent reader of the writer's output: testdata/export/scipy_loadmat.json is this
script's output on testdata/export/small.mat (see testdata/export/PROVENANCE.md); the cargo
test tools/imutraj-stream/tests/mat.rs compares it with the expected values, so the cargo
tests never run Python.

usage: scripts/mat_scipy_check.py FILE.mat > out.json
"""
import json
import math
import sys

import numpy as np
import scipy
import scipy.io


def cell(x):
    # A char row loads as an array of one str; the 0x0 char of an empty string as an empty array.
    a = np.asarray(x)
    return "".join(str(s) for s in a.ravel()) if a.size else ""


def main(path):
    m = scipy.io.loadmat(path)  # level 5, MATLAB's default format
    out = {"_scipy": scipy.__version__, "_header": m["__header__"].decode("ascii").rstrip()}
    for name in sorted(k for k in m if not k.startswith("__")):
        v = m[name]
        if v.dtype == object:  # a cell array
            out[name] = {"shape": list(v.shape), "cell": [cell(x) for x in v.ravel(order="F")]}
        else:
            vals = [None if math.isnan(x) else x for x in v.astype(float).ravel(order="F")]
            out[name] = {"shape": list(v.shape), "class": str(v.dtype), "double": vals}
    for k, v in out.items():
        print(json.dumps({k: v}, ensure_ascii=False))


if __name__ == "__main__":
    main(sys.argv[1])
