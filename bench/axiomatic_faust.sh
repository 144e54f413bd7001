#!/usr/bin/env bash
# bench/run axiomatic_faust [VARIANTS]  (or: bash bench/axiomatic_faust.sh BUILD_DIR [VARIANTS])
#
# The axiomatic baseline over all 190 FAUST_r test pairs (i < j among tr_reg_080–099), run as
# 4 single-threaded shards in parallel (split by target shape, 45–54 pairs each), then merged:
# per variant the mean and median pair error before and after ZoomOut, the number of pairs
# above 10 (left-right flips), and the median CPU and wall time per pair. Each shard is
# bench_axiomatic_faust (bench/axiomatic_faust.c) with --targets; the per-pair CSVs are kept
# in $OUT (default build/axiomatic_faust_all).
# VARIANTS: "W_ORIENT:ZOOMOUT_SAMPLES,..." (default "0:0,1:0,1:1000"); BENCH_ARGS: more options
# for every shard (e.g. "--zoomout 35:80").
set -euo pipefail
dir=${1:?usage: axiomatic_faust.sh BUILD_DIR [VARIANTS]}
variants=${2:-0:0,1:0,1:1000}
bin=$dir/bench_axiomatic_faust
[ -x "$bin" ] || cmake --build "$dir" --target bench_axiomatic_faust >/dev/null
out=${OUT:-build/axiomatic_faust_all}
mkdir -p "$out"
export DFM_DATA=${DFM_DATA:-$PWD/../shared/data} OMP_NUM_THREADS=1
shards=("1:9" "10:13" "14:16" "17:19")
pids=()
for s in "${shards[@]}"; do
  tag=${s/:/-}
  # shellcheck disable=SC2086
  "$bin" --targets "$s" --variants "$variants" ${BENCH_ARGS:-} --csv "$out/shard$tag" > "$out/shard$tag.log" 2>&1 &
  pids+=($!)
done
rc=0
for p in "${pids[@]}"; do wait "$p" || rc=1; done
if [ $rc -ne 0 ]; then echo "a shard failed:"; tail -5 "$out"/shard*.log; exit 1; fi
grep -h "per-mesh precompute" "$out"/shard1-9.log
grep -h "ground-truth vertex map" "$out"/shard*.log | awk '{s += $7 * $9; n += $9} END {printf "ground-truth vertex map (the floor): mean %.3f over %d pairs\n", s / n, n}'
# Merge: per variant, the pair lines "  tr_reg_I -> tr_reg_J | V: fm X zo Y (T ms cpu) | ..." of all shards.
line="bench axiomatic_faust:"
IFS=, read -ra vs <<< "$variants"
for v in "${vs[@]}"; do
  name="o${v%%:*}_s${v##*:}"
  stats=$(grep -h "^  tr_reg_" "$out"/shard*.log | awk -v name="$name" '
    { for (f = 1; f <= NF; f++) if ($f == name ":") { fm[n] = $(f + 2); zo[n] = $(f + 4); c = $(f + 5); if (c == "(") c = $(f + 6); gsub(/\(/, "", c); cpu[n] = c; n++ } }
    function med(a, n,   i, j, t, b) { for (i = 0; i < n; i++) b[i] = a[i];
      for (i = 1; i < n; i++) { t = b[i]; for (j = i - 1; j >= 0 && b[j] > t; j--) b[j + 1] = b[j]; b[j + 1] = t }
      return n % 2 ? b[(n - 1) / 2] : (b[n / 2 - 1] + b[n / 2]) / 2 }
    END { for (i = 0; i < n; i++) { sf += fm[i]; sz += zo[i]; fl += zo[i] > 10 }
      printf "%d %.3f %.3f %.3f %.3f %d %.1f\n", n, sf / n, med(fm, n), sz / n, med(zo, n), fl, med(cpu, n) }')
  read -r n mfm dfm mzo dzo flips cpu <<< "$stats"
  printf "%-10s pairs %d | before ZoomOut: mean %s median %s | after: mean %s median %s | pairs > 10: %s | CPU per pair (median) %s ms\n" \
    "$name" "$n" "$mfm" "$dfm" "$mzo" "$dzo" "$flips" "$cpu"
  # pyFM's protocol: per pair + the per-mesh cost amortised (20 meshes over the pairs), CPU.
  mesh_cpu=$(grep -h "per-mesh precompute" "$out"/shard1-9.log | sed -E 's/.* ([0-9.]+) ms CPU.*/\1/')
  ratio=$(awk -v c="$cpu" -v m="$mesh_cpu" -v n="$n" 'BEGIN { printf "%.1f", (4000 + 350 * 20 / n) / (c + m * 20 / n) }')
  echo "$name: vs pyFM ${ratio}x (CPU per pair ${cpu} ms + ${mesh_cpu} ms per mesh x 20 / $n, one thread each)"
  line="$line ${name}_mean_fm=$mfm ${name}_mean_zo=$mzo ${name}_median_zo=$dzo ${name}_flips=$flips ${name}_pair_cpu_ms=$cpu ${name}_pyfm_ratio_cpu=$ratio"
done
echo "comparator: pyFM (WKS + FM + ZoomOut) on these 190 pairs, measured on this machine (issue 5): mean 12.6, median 5.0, ~4000 ms per pair + 350 ms per mesh"
echo "$line"
