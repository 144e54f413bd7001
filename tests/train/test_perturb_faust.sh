#!/usr/bin/env bash
# dfm perturb on the real FAUST_r test shapes (the 20 of test.txt, all four variants, seed 1):
# exits 0 and prints its table; the written set passes the independent NumPy/SciPy check
# (tests/train/ref_perturb_check.py: topology, counts, angles, ground truth carried as
# documented, aniso vertices on the source surface); dfm eval reads every variant and scores
# a pair with the shipped unsupervised checkpoint; --floor's two floors; the command's usage errors.
# Skipped without the data, a failure under CI=true. About 30 s of CPU.
set -uo pipefail
DFM_BIN=${DFM_BIN:?DFM_BIN must point to the dfm program}
PY=/usr/bin/python3
SRC_DIR=${DFM_SOURCE_DIR:-.}
data=${DFM_DATA:-${DFM_DATA_DEFAULT:-../shared/data}}
if [ ! -f "$data/FAUST_r/test.txt" ]; then
  if [ "${CI:-}" = "true" ]; then echo "FAUST_r data missing under '$data' (set DFM_DATA); CI=true: failing"; exit 1; fi
  echo "SKIPPED: FAUST_r data missing under '$data' (set DFM_DATA)"; exit 77
fi
if ! $PY -c 'import numpy, scipy' 2>/dev/null; then
  if [ "${CI:-}" = "true" ]; then echo "numpy/scipy missing for $PY; CI=true: failing"; exit 1; fi
  echo "SKIPPED: $PY lacks numpy/scipy"; exit 77
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dfm_test_perturb.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
export DFM_CACHE="$tmp/cache"
fails=0
check() {  # description, command...
  local what=$1; shift
  if "$@"; then echo "ok: $what"; else echo "FAIL: $what"; fails=$((fails+1)); fi
}

start=$(date +%s)
"$DFM_BIN" perturb "$data/FAUST_r" --out "$tmp/set" --seed 1 > "$tmp/out" 2> "$tmp/err"; rc=$?
cat "$tmp/out" "$tmp/err"
echo "dfm perturb: $(( $(date +%s) - start )) s wall"
check "dfm perturb exits 0" [ $rc -eq 0 ]
check "no warnings" [ ! -s "$tmp/err" ]
for v in aniso decimate noise shuffle; do
  check "$v: 20 meshes, 20 .vts, 20 .sym.vts, test.txt" \
    [ "$(ls "$tmp/set/$v/off" | wc -l)" -eq 20 -a "$(ls "$tmp/set/$v/corres"/*.sym.vts | wc -l)" -eq 20 \
      -a "$(ls "$tmp/set/$v/corres" | wc -l)" -eq 40 -a "$(wc -l < "$tmp/set/$v/test.txt")" -eq 20 ]
done
check "independent check of the written set" $PY "$SRC_DIR/tests/train/ref_perturb_check.py" "$data/FAUST_r" "$tmp/set"

# dfm eval reads each variant: one pair per variant with the shipped checkpoint.
ckpt=$SRC_DIR/checkpoints/faust_r_unsupervised.safetensors
if [ -f "$ckpt" ]; then
  echo "tr_reg_080 tr_reg_081" > "$tmp/pair.txt"
  for v in aniso decimate noise shuffle; do
    OMP_NUM_THREADS=2 "$DFM_BIN" eval "$ckpt" --data "$tmp/set/$v" --pairs "$tmp/pair.txt" --out "$tmp/eval_$v" \
      > "$tmp/eval_$v.log" 2>&1; rc=$?
    err=$(awk '/mean geodesic error x100/ {print $NF; exit}' "$tmp/eval_$v.log")
    echo "$v: tr_reg_080 -> tr_reg_081 error x100 = ${err:-?}"
    check "dfm eval on $v exits 0 with an error below 10" \
      awk -v rc=$rc -v e="${err:-1e9}" 'BEGIN { exit !(rc == 0 && e + 0 < 10) }'
  done
else
  echo "FAIL: $ckpt missing"; fails=$((fails+1))
fi

# --floor on 5 decimated shapes (10 pairs): the ground-truth vertex map's score and the best vertex
# map's (fmap_best_vertex_map), which no vertex map can beat: 0 < best <= GT floor, and above the
# clean floor (decimation makes template points share vertices).
head -n 5 "$tmp/set/decimate/test.txt" > "$tmp/set/decimate/five.txt"
"$DFM_BIN" perturb "$tmp/set/decimate" --out "$tmp/floor" --list five.txt --variants shuffle --floor \
  > "$tmp/floor.log" 2>&1; rc=$?
cat "$tmp/floor.log"
check "dfm perturb --floor exits 0" [ $rc -eq 0 ]
check "floor columns: 0.5 < best map <= GT floor < 1.5 on decimated shapes" \
  awk '$1 == "source" { n++; gt = $(NF - 1); best = $NF } END { exit !(n == 1 && best > 0.5 && best <= gt && gt < 1.5) }' \
  "$tmp/floor.log"

# Usage errors.
expect_fail() {  # code pattern args...
  local code=$1 pat=$2; shift 2
  "$DFM_BIN" perturb "$@" > /dev/null 2> "$tmp/e"; local got=$?
  if [ $got -eq "$code" ] && grep -qE -- "$pat" "$tmp/e"; then echo "ok: $(head -1 "$tmp/e")"
  else echo "FAIL: dfm perturb $* -> $got"; cat "$tmp/e"; fails=$((fails+1)); fi
}
expect_fail 2 "missing --out" "$data/FAUST_r"
expect_fail 2 "--variants needs" "$data/FAUST_r" --out "$tmp/x" --variants aniso,remesh
expect_fail 2 "--decimate needs" "$data/FAUST_r" --out "$tmp/x" --decimate 3000:2000
expect_fail 2 "--noise-sigma needs" "$data/FAUST_r" --out "$tmp/x" --noise-sigma -1
expect_fail 1 "no list" "$data/FAUST_r" --out "$tmp/x" --list nope.txt
expect_fail 1 "not a directory|no such directory" "$tmp/none" --out "$tmp/x"
echo "total: $(( $(date +%s) - start )) s wall"
[ $fails -eq 0 ] || { echo "$fails check(s) failed"; exit 1; }
echo "all checks passed"
