# orient and zupt on a 1M-sample stream with task/phase labels (tasks of 8 s at 115 Hz
# separated by 2 s of rest), each against the identity filter on the same input.
N=1000000
ORIENT_IN="$TMP/orient_in_1M.ndjson"
if [ ! -s "$ORIENT_IN" ]; then
  awk -v n="$N" 'BEGIN { for (i = 0; i < n; i++) { t = i / 115; c = t % 10; k = int(t / 10) + 1;
      if (c < 2) { task = "null"; ph = "null"; w = 0.01 } else { task = k; ph = (c < 5) ? 1 : ((c < 6) ? 0 : 2); w = (ph == 0) ? 0.01 : 0.8 }
      printf "{\"t\":%.6f,\"acc\":[%.6f,%.6f,%.6f],\"gyr\":[%.6f,%.6f,-0.02],\"subject\":1,\"trial\":1,\"task\":%s,\"phase\":%s}\n", t, 0.3*sin(t), 0.2*cos(t*2), 9.81+0.1*sin(t*3), w*sin(t*4), w*cos(t*5), task, ph } }' > "$ORIENT_IN"
fi
base=$(best_of 3 sh -c "$BIN/imutraj-stream cat $ORIENT_IN > /dev/null")
s=$(best_of 3 sh -c "$BIN/orient $ORIENT_IN > /dev/null")
report "orient" "$N" "$s" "$base"
s=$(best_of 3 sh -c "$BIN/orient --gravity model $ORIENT_IN > /dev/null")
report "orient --gravity model" "$N" "$s" "$base"
"$BIN/orient" "$ORIENT_IN" > "$TMP/zupt_in_1M.ndjson"
base=$(best_of 3 sh -c "$BIN/imutraj-stream cat $TMP/zupt_in_1M.ndjson > /dev/null")
s=$(best_of 3 sh -c "$BIN/zupt $TMP/zupt_in_1M.ndjson > /dev/null")
report "zupt" "$N" "$s" "$base"
s=$(best_of 3 sh -c "$BIN/zupt --zero-velocity detector $TMP/zupt_in_1M.ndjson > /dev/null")
report "zupt --zero-velocity detector" "$N" "$s" "$base"
# The RTS smoother (issue 18: >= 200k samples/s) beside zupt in the same run.
s=$(best_of 3 sh -c "$BIN/zupt --method rts $TMP/zupt_in_1M.ndjson > /dev/null")
report "zupt --method rts" "$N" "$s" "$base"
# CPU time (user + system) of one run each, less sensitive to other jobs on a shared machine.
if [ -x /usr/bin/time ]; then
  cpu() { /usr/bin/time -f "%U %S" "$@" 2>&1 >/dev/null | tail -1 | awk '{ printf "%.3f\n", $1 + $2 }'; }
  c_cat=$(cpu "$BIN/imutraj-stream" cat "$ORIENT_IN")
  c_or=$(cpu "$BIN/orient" "$ORIENT_IN")
  report "orient (CPU time)" "$N" "$c_or" "$c_cat"
  c_zcat=$(cpu "$BIN/imutraj-stream" cat "$TMP/zupt_in_1M.ndjson")
  c_z=$(cpu "$BIN/zupt" "$TMP/zupt_in_1M.ndjson")
  report "zupt (CPU time)" "$N" "$c_z" "$c_zcat"
  c_r=$(cpu "$BIN/zupt" --method rts "$TMP/zupt_in_1M.ndjson")
  report "zupt --method rts (CPU time)" "$N" "$c_r" "$c_zcat"
  report "imutraj-stream cat (CPU)" "$N" "$c_cat" "$c_cat"
fi
