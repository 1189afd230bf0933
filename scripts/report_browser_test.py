#!/usr/bin/env python3
"""The HTML report in a real browser (issue 21 item 1): headless Chromium, standard library only.

  scripts/report_browser_test.py --bin DIR [--work DIR] [--chromium PATH] [--keep]

1. Makes a small fixture recording: one calibration session and a 2-task thesis-protocol session
   synthesised from the real trial testdata/ue_adl/ADL001DL1 (imu-sim, bluebuddy noise, seed 1),
   through scripts/reconstruct.sh --report (subject measured from its own mocap: a fixture, not
   a result).
2. Loads report.html in headless Chromium with logging on stderr and fails on any console message
   (Chromium logs every level as INFO:CONSOLE; the report runs no script, so any
   console message is a defect) and on an uncaught exception. A negative control, a page that
   calls console.error, must be caught, so the check can fail.
3. Dumps the DOM Chromium built (it must hold the sections, 1 + 2 figures, no parser-recovered
   stray text), compares the error table with score's table.md, and takes a screenshot in a tall window, then checks its layout from the pixels:
   the content's height and width in a range, the page not blank, and ink (non-white pixels)
   in the bands where the figures are.

Prints `report-browser-test: N passed, M failed` and exits 1 on any failure.
"""

import argparse
import gzip
import os
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--enable-logging=stderr", "--v=0"]
WIDTH = 1200
HEIGHT = 9000


def run(cmd, **kw):
    r = subprocess.run(cmd, capture_output=True, text=True, **kw)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd[:3])}...: exit {r.returncode}: {r.stderr[-2000:]}")
    return r


def fixture(bin_dir, work):
    sim, rec = os.path.join(work, "sim"), os.path.join(work, "ADL001DL1")
    run([f"{bin_dir}/imu-sim", "calib", "--out", f"{work}/calib", "--seed", "1", "--noise", "bluebuddy"])
    run([f"{bin_dir}/imu-calibrate", "fit", "--out", f"{work}/cal.json", f"{work}/calib/imu.ndjson"])
    with gzip.open(os.path.join(ROOT, "testdata/ue_adl/ADL001DL1.ndjson.gz"), "rb") as f, \
            open(f"{work}/source.ndjson", "wb") as o:
        shutil.copyfileobj(f, o)
    run([f"{bin_dir}/imu-sim", "session", "--out", sim, "--mocap", f"{work}/source.ndjson",
         "--markers", "O=O,X=X,Y=Y", "--x-toward", "H1,H2,H3,H4", "--tasks", "2", "--seed", "1",
         "--noise", "bluebuddy", "--subject", "1", "--trial", "L1"])
    env = dict(os.environ, REPORT_SUBTITLE="simulated")
    run([os.path.join(ROOT, "scripts/reconstruct.sh"), "--bin", bin_dir, "--imu", f"{sim}/imu.ndjson",
         "--mocap", f"{sim}/mocap.ndjson", "--cal", f"{work}/cal.json", "--subject", "measure",
         "--tasks", "2", "--out", rec, "--label", "fixture", "--report"], env=env)
    return os.path.join(rec, "report.html")


def chromium(exe, work, url, *extra):
    """Run headless Chromium once on `url` with a fresh profile; (stdout, stderr)."""
    prof = tempfile.mkdtemp(dir=work, prefix="profile-")
    cmd = [exe, *FLAGS, f"--user-data-dir={prof}", f"--window-size={WIDTH},{HEIGHT}", *extra, url]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    return r.stdout, r.stderr


def console_problems(stderr):
    """Every console message and uncaught exception in Chromium's log. Chromium 148 logs all
    console levels as `INFO:CONSOLE`; the report runs no script, so any console message (a
    blocked resource, a parse error, an exception) is a defect."""
    return [l for l in stderr.splitlines() if ":CONSOLE" in l or "Uncaught" in l]


def read_png(path):
    """(width, height, rows of (r, g, b) tuples' flat bytes, channels) of an 8-bit PNG."""
    data = open(path, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    pos, idat, w = 8, b"", 0
    while pos < len(data):
        n, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            w, h, depth, ctype, _, _, interlace = struct.unpack(">IIBBBBB", body)
            assert depth == 8 and interlace == 0 and ctype in (2, 6), (depth, ctype, interlace)
            ch = 3 if ctype == 2 else 4
        elif kind == b"IDAT":
            idat += body
        pos += 12 + n
    raw = zlib.decompress(idat)
    stride = w * ch
    rows, prev = [], bytearray(stride)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for i in range(stride):
            a = line[i - ch] if i >= ch else 0
            b = prev[i]
            c = prev[i - ch] if i >= ch else 0
            if f == 1:
                line[i] = (line[i] + a) & 255
            elif f == 2:
                line[i] = (line[i] + b) & 255
            elif f == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[i] = (line[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(bytes(line))
        prev = line
    return w, h, rows, ch


def ink_profile(w, rows, ch):
    """Per row: count of non-white pixels; and the rightmost non-white column overall."""
    counts, right = [], 0
    for r in rows:
        n = 0
        for x in range(0, w, 2):  # every other column is enough for a profile
            i = x * ch
            if r[i] < 235 or r[i + 1] < 235 or r[i + 2] < 235:
                n += 1
                right = max(right, x)
        counts.append(n)
    return counts, right


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default=os.path.join(ROOT, "target/debug"))
    ap.add_argument("--work", default=os.path.join(ROOT, "target/report-browser"))
    ap.add_argument("--chromium", default=shutil.which("chromium") or "/usr/bin/chromium")
    ap.add_argument("--keep", action="store_true")
    a = ap.parse_args()
    if not os.path.exists(a.chromium):
        print("report-browser-test: 0 passed, 0 failed (skipped: chromium not found)")
        return 0
    shutil.rmtree(a.work, ignore_errors=True)
    os.makedirs(a.work)
    passed, failed = [], []

    def check(name, ok, why=""):
        (passed if ok else failed).append(name)
        if not ok:
            print(f"report-browser-test: FAILED {name}: {why}", file=sys.stderr)

    report = fixture(os.path.abspath(a.bin), a.work)
    size = os.path.getsize(report)
    check("report size < 2 MB", size < 2_000_000, f"{size} bytes")
    url = "file://" + os.path.abspath(report)
    # The error table against score's own Markdown table (a peer output): every "mean ± std"
    # cell and (one subject) every % ROM cell of table.md must be in the report.
    html = open(report).read()
    table = open(os.path.join(os.path.dirname(report), "table.md")).read()
    rows = [l for l in table.splitlines() if l.startswith("| ") and "±" in l]
    missing = [c.strip() for l in rows for c in l.split("|")[3:-1] if c.strip() and f">{c.strip()}<" not in html]
    check("error table equals score's table.md", rows and not missing, f"{len(rows)} rows, missing {missing[:5]}")

    # Negative control: the console check must catch a console.error.
    bad = os.path.join(a.work, "bad.html")
    with open(bad, "w") as f:
        f.write("<!DOCTYPE html><html><body><p>x</p><script>console.error('deliberate')</script></body></html>")
    _, err = chromium(a.chromium, a.work, "file://" + bad, "--dump-dom")
    check("console check catches console.error", any("deliberate" in l for l in console_problems(err)),
          "the control's console.error was not seen in Chromium's log")

    dom, err = chromium(a.chromium, a.work, url, "--dump-dom")
    probs = console_problems(err)
    check("no console messages", not probs, "\n".join(probs[:5]))
    for sec in ["recording", "alignment", "segmentation", "errors", "flags", "outcomes", "tasks", "task1", "task2"]:
        check(f"section {sec} in the DOM", f'id="{sec}"' in dom)
    nsvg = len(re.findall(r"<svg\b", dom))
    check("3 figures in the DOM", nsvg == 3, f"{nsvg} <svg> elements")
    check("no script in the page", "<script" not in dom)
    check("subtitle shown", "simulated" in dom)

    png = os.path.join(a.work, "report.png")
    _, err = chromium(a.chromium, a.work, url, f"--screenshot={png}")
    check("screenshot written", os.path.exists(png), err[-500:])
    if os.path.exists(png):
        w, h, rows, ch = read_png(png)
        counts, right = ink_profile(w, rows, ch)
        inked = [y for y, n in enumerate(counts) if n > 0]
        bottom = inked[-1] if inked else 0
        check("screenshot size", (w, h) == (WIDTH, HEIGHT), f"{w}x{h}")
        # Measured on the fixture: content ~4300 px tall (two task figures of ~870 px, the
        # Ω figure, the tables); a missing figure or a broken layout leaves it far outside.
        check("content height in 3000..7000 px", 3000 <= bottom <= 7000, f"{bottom} px")
        check("content width in 900..1180 px", 900 <= right <= 1180, f"rightmost ink at {right} px")
        total = sum(counts) / (len(counts) * (w // 2))
        check("page not blank (ink 2..40 %)", 0.02 <= total <= 0.40, f"{100 * total:.1f} %")
        # Figures are dense: some 200-row band with > 10 % ink exists at least three times.
        dense = sum(1 for y0 in range(0, bottom, 200)
                    if sum(counts[y0:y0 + 200]) / (200 * (w // 2)) > 0.10)
        check("figure bands present", dense >= 3, f"{dense} dense bands")
        print(f"report-browser-test: report {size} bytes, content {right}x{bottom} px, "
              f"ink {100 * total:.1f} %, {dense} dense bands")
    print(f"report-browser-test: {len(passed)} passed, {len(failed)} failed")
    if not a.keep and not failed:
        shutil.rmtree(a.work, ignore_errors=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
