#!/usr/bin/env bash
# vicon-align on the full real recordings in /work/shared/data (or $DATA): every BROAD trial
# at its native 285.7 Hz shifted by 0, 0.5, 1.234 and −2 s, and both gaitmap foot sensors
# (204.8 Hz IMU, 100 Hz markers). Needs Python 3 with numpy, scipy and pandas; skips without.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-../../shared/data}
[ -d "$DATA" ] || DATA=/work/shared/data
BIN=target/release/vicon-align
OUT=results/align/tmp
mkdir -p "$OUT"
if ! python3 -c 'import numpy, scipy, pandas' 2>/dev/null; then
  echo "align-validate: skipped (python3 with numpy, scipy, pandas not found)"; exit 0
fi
[ -d "$DATA/broad" ] || { echo "align-validate: skipped ($DATA/broad not found)"; exit 0; }
python3 - "$DATA" "$OUT" <<'PY'
import json, sys, glob, os
import numpy as np, scipy.io as sio, pandas as pd
data, out = sys.argv[1], sys.argv[2]
def dump(path, rows):
    with open(path, "w") as f:
        for r in rows:
            f.write(json.dumps(r, separators=(",", ":")) + "\n")
for p in sorted(glob.glob(f"{data}/broad/*.mat")):
    name = os.path.basename(p)[:-4]
    m = sio.loadmat(p)
    fs = float(m["sampling_rate"][0, 0]); g = m["imu_gyr"]; q = m["opt_quat"]
    t = np.arange(len(g)) / fs
    for shift in (0.0, 0.5, 1.234, -2.0):
        dump(f"{out}/{name}_imu_{shift}.ndjson", ({"t": round(t[k] - shift, 7), "gyr": g[k].tolist()} for k in range(len(g))))
    dump(f"{out}/{name}_mocap.ndjson", ({"t": round(t[k], 7), "ref_q": None if np.isnan(q[k, 0]) else q[k].tolist()} for k in range(len(q))))
imu = pd.read_csv(f"{data}/gaitmap/imu_sample.csv", header=[0, 1], index_col=0)
mc = pd.read_csv(f"{data}/gaitmap/mocap_sample.csv", header=[0, 1], index_col=0)
for side, pre in (("left_sensor", "L"), ("right_sensor", "R")):
    g = np.deg2rad(imu[side][["gyr_x", "gyr_y", "gyr_z"]].values)
    dump(f"{out}/gaitmap_{pre}_imu.ndjson", ({"t": k / 204.8, "gyr": g[k].tolist()} for k in range(len(g))))
    dump(f"{out}/gaitmap_{pre}_mocap.ndjson", ({"t": round(k / 100, 2), "markers": {n: (mc[f"{pre}_{n}"].values[k] / 1000).tolist() for n in ("FCC", "TOE", "FM5")}} for k in range(len(mc))))
PY
printf '%-44s %8s %12s %10s %9s %8s %7s %7s\n' recording shift_s delay_s error_ms drift_ppm r resid rot_deg
for mocap in "$OUT"/*_mocap.ndjson; do
  name=$(basename "$mocap" _mocap.ndjson)
  case $name in
    gaitmap_*) shifts="0"; extra=(--cluster FCC,TOE,FM5) ;;
    *) shifts="0.0 0.5 1.234 -2.0"; extra=() ;;
  esac
  for s in $shifts; do
    imu="$OUT/${name}_imu_${s}.ndjson"; [ -f "$imu" ] || imu="$OUT/${name}_imu.ndjson"
    if "$BIN" --mocap "$mocap" "${extra[@]}" --report "$OUT/rep.json" "$imu" > /dev/null 2> "$OUT/err.txt"; then
      python3 -c 'import json,sys; r=json.load(open(sys.argv[1])); s=float(sys.argv[3]); p=r["pairing"]; print("%-44s %8.3f %12.5f %10.2f %9.2f %8.3f %7.3f %7.1f" % (sys.argv[2], s, r["delay_s"], 1e3*(r["delay_s"]-s), r["drift_ppm"], r["peak_correlation"], p["residual_ratio"], p["rotation_deg"]))' "$OUT/rep.json" "$name" "$s"
    else
      printf '%-44s %8s  error: %s\n' "$name" "$s" "$(cut -c1-150 "$OUT/err.txt")"
    fi
  done
done

# Wrong pairings of real recordings (project issue 19 item 1): each IMU against another
# recording's mocap (the other foot; the next BROAD trial). Every one must be refused; the
# residual ratio is printed with --max-residual inf where the clock search finds a delay.
echo
printf '%-44s %-36s %s\n' imu mocap verdict
mocaps=("$OUT"/*_mocap.ndjson)
for i in "${!mocaps[@]}"; do
  a=$(basename "${mocaps[$i]}" _mocap.ndjson); b=$(basename "${mocaps[$(( (i + 1) % ${#mocaps[@]} ))]}" _mocap.ndjson)
  imu="$OUT/${a}_imu_0.0.ndjson"; [ -f "$imu" ] || imu="$OUT/${a}_imu.ndjson"
  extra=(); case $b in gaitmap_*) extra=(--cluster FCC,TOE,FM5) ;; esac
  if "$BIN" --mocap "$OUT/${b}_mocap.ndjson" "${extra[@]}" "$imu" > /dev/null 2> "$OUT/err.txt"; then
    verdict="ACCEPTED (wrong)"
  else
    verdict="refused: $(sed 's/^[^:]*: [^:]*: //' "$OUT/err.txt" | cut -c1-60)"
    if "$BIN" --mocap "$OUT/${b}_mocap.ndjson" "${extra[@]}" --max-residual inf --report "$OUT/rep.json" "$imu" > /dev/null 2>&1; then
      verdict="$verdict (residual $(python3 -c 'import json,sys; print("%.2f" % json.load(open(sys.argv[1]))["pairing"]["residual_ratio"])' "$OUT/rep.json"))"
    fi
  fi
  printf '%-44s %-36s %s\n' "$a" "$b" "$verdict"
done
