#!/usr/bin/env bash
# MPI data parallelism (issue 15): `mpirun -np 2 dfm train` splits each step's train.batch pairs
# over the ranks and gives weights bit-identical to one process with the same batch and threads
# per process (an even and an uneven split); a run resumed under MPI (from a single process's
# checkpoint) continues bit-exactly; rank 0 alone writes; `mpirun -np 2 dfm eval` writes the
# files of one process; a failure stops every rank with its message.
# Skipped when mpirun is missing or dfm was built without MPI, except under CI=true (.ci/run
# installs Open MPI through tools/install-deps.sh), where that is a failure.
set -euo pipefail
DFM=${DFM_BIN:?DFM_BIN must point at the dfm program}
SRC=${DFM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
PY=/usr/bin/python3
skip() {
  if [ "${CI:-}" = true ]; then echo "$1; CI=true: failing"; exit 1; fi
  echo "SKIPPED: $1"; exit 77
}
command -v mpirun >/dev/null || skip "mpirun missing (apt-get install openmpi-bin libopenmpi-dev, then rebuild)"
[ -x "$PY" ] || skip "$PY missing (needed to compare checkpoints)"
T=$(mktemp -d /tmp/dfm_mpi.XXXXXX)
trap 'rm -rf "$T"' EXIT
cd "$T"
export OMP_NUM_THREADS=1 DFM_CACHE="$T/cache"
# Open MPI refuses root unless told.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# Under the sanitizers, no leak check for the MPI runs (Open MPI's own allocations at exit); the
# single-process runs keep it.
MPI_ENV=()
[ -n "${DFM_SANITIZER:-}" ] && MPI_ENV=("ASAN_OPTIONS=${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0")
# Loopback only; idle ranks yield the core instead of spinning (2 ranks on a shared 2-core machine).
MPIRUN=(env "${MPI_ENV[@]}" mpirun --oversubscribe -np 2 --mca btl self,vader --mca mpi_yield_when_idle 1)
STEPS=8
[ -n "${DFM_SANITIZER:-}" ] && STEPS=4
"$DFM" demo-data "$T/data" --shapes 6 --train 4 >/dev/null
cat > "$T/cfg.yaml" <<CFG
data:
  dir: $T/data
model:
  width: 16
  n_blocks: 2
  mlp_hidden: 16
  dropout: 0.5
  out_features: 16
  k_eig: 24
  input: xyz
fmap:
  k: 10
loss:
  type: unsupervised
  w_pre: 1.0e+3
  sub_pre: 0.5
train:
  steps: $STEPS
  checkpoint_every: 2
  seed: 7
  augment: true
  threads: 1
CFG
# The loss log without its (timing) seconds column.
no_seconds() { awk -F, -v OFS=, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "seconds") c = i } { $c = ""; print }' "$1"; }
same() { "$PY" "$SRC/tests/train/st_compare.py" "$1" "$2" || { echo "$3: weights differ"; exit 1; }; }

# A dfm built without MPI refuses to run under mpirun (each rank would train alone). This run
# also has dfm re-execute itself to set GOMP_SPINCOUNT (train/main.c) on every rank.
env -u OMP_WAIT_POLICY -u GOMP_SPINCOUNT "${MPIRUN[@]}" "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/m2" --set train.batch=2 > "$T/m2.log" 2>&1 || {
  grep -q "built without MPI" "$T/m2.log" && skip "dfm was built without MPI (libopenmpi-dev missing at configure time)"
  cat "$T/m2.log"; exit 1
}
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/s2" --set train.batch=2 > "$T/s2.log" 2>&1 || { cat "$T/s2.log"; exit 1; }
grep -q "^batch: 2 pairs per step over 2 ranks of 1 threads" "$T/m2.log" || { echo "no MPI batch line"; cat "$T/m2.log"; exit 1; }
same "$T/s2/final.safetensors" "$T/m2/final.safetensors" "batch 2: 2 ranks against 1 process"
cmp <(no_seconds "$T/s2/loss.csv") <(no_seconds "$T/m2/loss.csv") || { echo "batch 2: loss logs differ"; exit 1; }
# The stdout of rank 1 is not printed: the summary table appears once.
[ "$(grep -c '^steps run' "$T/m2.log")" -eq 1 ] || { echo "more than one rank printed"; cat "$T/m2.log"; exit 1; }
# Nothing but the run's files in its directory (no temporary files of a second writer).
ls "$T/m2" | sort | tr '\n' ' ' | grep -qx "checkpoint.safetensors config.yaml final.safetensors init.safetensors loss.csv loss.png " \
  || { echo "unexpected files in the run directory:"; ls -la "$T/m2"; exit 1; }
# An uneven split (batch 3: rank 0 two slots, rank 1 one) and batch 1 (rank 1 idle).
for b in 3 1; do
  "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/s$b" --set train.batch=$b > "$T/s$b.log" 2>&1 || { cat "$T/s$b.log"; exit 1; }
  "${MPIRUN[@]}" "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/m$b" --set train.batch=$b > "$T/m$b.log" 2>&1 \
    || { cat "$T/m$b.log"; exit 1; }
  same "$T/s$b/final.safetensors" "$T/m$b/final.safetensors" "batch $b: 2 ranks against 1 process"
done
echo "2 ranks = 1 process for batch 2, 3 and 1"

# Resume under MPI: a single-process run of half the steps, continued by 2 ranks, ends as the
# uninterrupted single-process run (the checkpoint holds no rank count; threads per rank match).
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r" --set train.batch=2 --set train.steps=$((STEPS / 2)) \
  > "$T/r1.log" 2>&1 || { cat "$T/r1.log"; exit 1; }
"${MPIRUN[@]}" "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r" --set train.batch=2 \
  --resume "$T/r/final.safetensors" > "$T/r2.log" 2>&1 || { cat "$T/r2.log"; exit 1; }
grep -q "^resumed from .* at step $((STEPS / 2))$" "$T/r2.log" || { echo "not resumed"; cat "$T/r2.log"; exit 1; }
same "$T/s2/final.safetensors" "$T/r/final.safetensors" "resumed under MPI"
cmp <(no_seconds "$T/s2/loss.csv") <(no_seconds "$T/r/loss.csv") || { echo "resumed loss log differs"; exit 1; }
echo "resume under MPI: identical"

# dfm eval under MPI: the pairs shared between the ranks, the same files as one process.
# 7 pairs over 4 targets: rank 0 computes 4 of them, rank 1 3 (a target's pairs on both ranks).
printf 'demo_00 demo_01\ndemo_02 demo_01\ndemo_03 demo_04\ndemo_05 demo_04\ndemo_01 demo_02\ndemo_00 demo_04\ndemo_04 demo_03\n' \
  > "$T/pairs.txt"
"$DFM" eval "$T/s2/final.safetensors" --pairs "$T/pairs.txt" --render 2 --out "$T/e1" > "$T/e1.log" 2>&1 \
  || { cat "$T/e1.log"; exit 1; }
"${MPIRUN[@]}" "$DFM" eval "$T/s2/final.safetensors" --pairs "$T/pairs.txt" --render 2 --out "$T/e2" > "$T/e2.log" 2>&1 \
  || { cat "$T/e2.log"; exit 1; }
[ "$(ls "$T/e1"/*.map | wc -l)" -eq 7 ] || { echo "eval wrote not 7 maps"; ls "$T/e1"; exit 1; }
for f in "$T/e1"/*; do
  n=$(basename "$f")
  case "$n" in
    errors.csv) cmp <(cut -d, -f1-3,5- "$f") <(cut -d, -f1-3,5- "$T/e2/$n") || { echo "eval: $n differs"; exit 1; } ;;
    *) cmp "$f" "$T/e2/$n" || { echo "eval: $n differs"; exit 1; } ;;
  esac
done
[ "$(ls "$T/e1" | wc -l)" -eq "$(ls "$T/e2" | wc -l)" ] || { echo "eval: different file sets"; exit 1; }
grep "^mean geodesic error" "$T/e1.log" > "$T/e1.mean"
grep "^mean geodesic error" "$T/e2.log" | cmp - "$T/e1.mean" || { echo "eval: different means"; exit 1; }
echo "eval under MPI: the same $(ls "$T/e1" | wc -l) files"

# A failure stops every rank with its message and a non-zero exit (no hang).
if timeout 120 "${MPIRUN[@]}" "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/bad" --set data.dir="$T/none" \
  > "$T/bad.log" 2>&1; then
  echo "a run on a missing dataset succeeded under MPI"; exit 1
fi
grep -q "rank [01] of 2.*$T/none" "$T/bad.log" || { echo "no message naming the rank and the dataset"; cat "$T/bad.log"; exit 1; }
[ ! -e "$T/bad" ] || { echo "a failed run left its directory"; exit 1; }
echo "mpi: all checks passed"
