#!/usr/bin/env bash
# bench/run train_mpi [STEPS] [BATCH]  (or: bash bench/train_mpi.sh BUILD_DIR [STEPS] [BATCH])
#
# Data-parallel training throughput (issue 15): dfm train for STEPS steps (default 6) of BATCH
# pairs (default 4) as
#   1 rank x 1 thread   (the baseline),
#   1 rank x 2 threads  (OpenMP + OpenBLAS inside one process),
#   2 ranks x 1 thread  (mpirun -np 2: the batch split over the ranks, train_batch.h),
# on FAUST_r with configs/faust_r_unsupervised.yaml when the data is there (DFM_DATA), else on
# configs/demo.yaml. Pairs per second = STEPS·BATCH / the sum of the steps' wall times in
# loss.csv (data loading and operators excluded; the operators come from the cache after the
# first run). Parallel efficiency = pairs/s / (2 × the baseline's). Also checks that 2 ranks x 1
# thread give the weights of 1 rank x 1 thread (bit for bit).
# Final line: bench train_mpi: data=... batch=... steps=... pps_1x1=... pps_1x2=... pps_2x1=...
#   eff_1x2=... eff_2x1=... identical_2x1=yes|no
# The machine is shared: other processes on its 2 cores lower every number (report the load).
set -euo pipefail
dir=${1:?usage: train_mpi.sh BUILD_DIR [STEPS] [BATCH]}
steps=${2:-6}
batch=${3:-4}
DFM=$dir/dfm
[ -x "$DFM" ] || cmake --build "$dir" --target dfm >/dev/null
command -v mpirun >/dev/null || { echo "bench train_mpi: mpirun missing (tools/install-deps.sh installs Open MPI)"; exit 1; }
data=${DFM_DATA:-$PWD/../shared/data}
T=$(mktemp -d /tmp/dfm_bench_mpi.XXXXXX)
trap 'rm -rf "$T"' EXIT
if [ -d "$data/FAUST_r" ]; then
  name=FAUST_r
  args=(configs/faust_r_unsupervised.yaml --set "data.dir=$data/FAUST_r" --set eval.every=0)
else
  name=demo
  args=(configs/demo.yaml)
fi
args+=(--set "train.steps=$steps" --set "train.batch=$batch" --set train.checkpoint_every=0)
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# Loopback transport; no core binding (other processes share the cores); a waiting rank yields.
MPIRUN=(mpirun --oversubscribe -np 2 --bind-to none --mca btl self,vader --mca mpi_yield_when_idle 1)

# pairs per second of a run directory: steps·batch / Σ seconds (the loss log's column).
pps() {
  awk -F, -v pairs=$((steps * batch)) 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "seconds") c = i; next }
    { s += $c } END { printf "%.3f", pairs / s }' "$1/loss.csv"
}
run() {  # label, threads, launcher...
  local label=$1 threads=$2; shift 2
  "$@" "$DFM" train "${args[@]}" --set "train.threads=$threads" --set "train.out_dir=$T/$label" > "$T/$label.log" 2>&1 \
    || { echo "bench train_mpi: the $label run failed:"; tail -20 "$T/$label.log"; exit 1; }
  echo "$label: $(pps "$T/$label") pairs/s ($(grep -c . "$T/$label/loss.csv") log lines; load $(cut -d' ' -f1-3 /proc/loadavg))"
}
echo "dfm train on $name, $steps steps of $batch pairs"
# A warm-up fills the operator cache (not timed).
"$DFM" train "${args[@]}" --set train.steps=1 --set train.batch=1 --set train.threads=2 --set "train.out_dir=$T/warm" \
  > "$T/warm.log" 2>&1 || { echo "bench train_mpi: warm-up failed:"; tail -20 "$T/warm.log"; exit 1; }
run 1x1 1 env
run 1x2 2 env
run 2x1 1 "${MPIRUN[@]}"
p11=$(pps "$T/1x1") p12=$(pps "$T/1x2") p21=$(pps "$T/2x1")
same=no
/usr/bin/python3 tests/train/st_compare.py "$T/1x1/final.safetensors" "$T/2x1/final.safetensors" >/dev/null && same=yes
e12=$(awk -v a="$p12" -v b="$p11" 'BEGIN { printf "%.2f", a / (2 * b) }')
e21=$(awk -v a="$p21" -v b="$p11" 'BEGIN { printf "%.2f", a / (2 * b) }')
params=$(sed -n 's/.* \([0-9]*\) parameters;.*/\1/p' "$T/1x1.log")
echo "parameters: $params ($((params * 4)) bytes of gradient per slot message and per broadcast)"
echo "bench train_mpi: data=$name batch=$batch steps=$steps params=$params pps_1x1=$p11 pps_1x2=$p12 pps_2x1=$p21" \
  "eff_1x2=$e12 eff_2x1=$e21 identical_2x1=$same"
