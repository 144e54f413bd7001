#!/usr/bin/env bash
# tools/robustness.sh [OUT]: the README's "Robustness to the mesh" table.
#
# 1. dfm perturb writes the perturbed FAUST_r test sets (seed 1) under OUT/sets/ (default
#    runs/robustness), with the ground-truth floor of every variant (--floor);
# 2. dfm eval scores both shipped checkpoints on the clean test pairs and on every variant
#    (no refinement; with ZOOMOUT=1 also with ZoomOut 30:100);
# 3. the axiomatic baseline (bench_axiomatic_faust, the pipeline of `dfm match` with its
#    defaults: K = 35, orientation term, ZoomOut 35 -> 110) on the same pairs.
# Every run's log and per-pair CSV are kept under OUT; the summary is OUT/summary.txt. A step
# whose log already holds its result is not run again (delete the log to rerun it).
#   MODELS="wtfm wtfm_remesh"   the checkpoints scored (checkpoints/faust_r_<model>.safetensors;
#                               default: unsupervised supervised wtfm supervised_wtfm wtfm_remesh)
#   AXIOMATIC=0                 skip the axiomatic baseline
# Takes about an hour on 2 shared cores (ZoomOut doubles it). The generated data stays out of the repository
# (derived from the licensed FAUST data): only this script and the seed are committed.
set -euo pipefail
out=${1:-runs/robustness}
build=${BUILD:-build/release}
data=${DFM_DATA:-../shared/data}
seed=${SEED:-1}
cmake --build "$build" --target dfm bench_axiomatic_faust -j2 >/dev/null
dfm=$build/dfm
mkdir -p "$out"
sets=(aniso decimate noise shuffle)
if ! grep -q "^written under" "$out/perturb.log" 2>/dev/null; then
  "$dfm" perturb "$data/FAUST_r" --out "$out/sets" --seed "$seed" --floor > "$out/perturb.log"
fi
cat "$out/perturb.log"
dir_of() { if [ "$1" = clean ]; then echo "$data/FAUST_r"; else echo "$out/sets/$1"; fi; }
summary=$out/summary.txt
: > "$summary"
run_eval() {  # model set zoomout(0|1)
  local model=$1 s=$2 zo=$3 tag=${1}_${2} args=()
  local ckpt=checkpoints/faust_r_$model.safetensors
  if [ "$zo" = 1 ]; then tag=${tag}_zo; args=(--zoomout 30:100); fi
  if ! grep -q "mean geodesic error x100" "$out/$tag.log" 2>/dev/null; then
    "$dfm" eval "$ckpt" --data "$(dir_of "$s")" --test "${args[@]}" > "$out/$tag.log" 2>&1
    cp "runs/eval/faust_r_$model/errors.csv" "$out/$tag.errors.csv"
  fi
  local mean median
  mean=$(awk '/mean geodesic error x100/ {print $NF; exit}' "$out/$tag.log")
  median=$(awk '/median pair x100/ {print $NF; exit}' "$out/$tag.log")
  echo "$tag mean $mean median $median" | tee -a "$summary"
}
read -r -a models <<< "${MODELS:-unsupervised supervised wtfm supervised_wtfm wtfm_remesh wtfm_k80 wtfm_remesh_k80 wtfm_remesh_k80_twosubj supervised_wtfm_remesh_k80 wtfm_remesh_k80_twosubj_scratch_area supervised_wtfm_remesh_k80_twosubj}"
for model in "${models[@]}"; do
  for s in clean "${sets[@]}"; do run_eval "$model" "$s" 0; done
done
for s in clean "${sets[@]}"; do
  [ "${AXIOMATIC:-1}" = 0 ] && break
  if ! grep -q '^bench axiomatic_faust:' "$out/axiomatic_$s.log" 2>/dev/null; then
    OUT=$out/axiomatic_$s BENCH_ARGS="--faust $(dir_of "$s")" bash bench/axiomatic_faust.sh "$build" 1:0 \
      > "$out/axiomatic_$s.log" 2>&1
  fi
  echo "axiomatic_$s $(grep '^bench axiomatic_faust:' "$out/axiomatic_$s.log")" | tee -a "$summary"
done
if [ -n "${ZOOMOUT:-}" ]; then
  for model in "${models[@]}"; do
    for s in clean "${sets[@]}"; do run_eval "$model" "$s" 1; done
  done
fi
