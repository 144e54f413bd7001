#!/usr/bin/env bash
# dfm train --resume continues exactly: a run killed with SIGKILL and resumed from its
# last checkpoint ends with the same weights, optimiser state and RNG state, bit for bit,
# as an uninterrupted run. Exercises dropout, random rotations and descriptor sampling.
set -euo pipefail
DFM=${DFM_BIN:?DFM_BIN must point at the dfm program}
SRC=${DFM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
PY=/usr/bin/python3
[ -x "$PY" ] || { echo "SKIPPED: $PY missing (needed to compare checkpoints)"; exit 77; }
T=$(mktemp -d /tmp/dfm_resume.XXXXXX)
trap 'rm -rf "$T"' EXIT
cd "$T"
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} DFM_CACHE="$T/cache"
STEPS=20
[ -n "${DFM_SANITIZER:-}" ] && STEPS=12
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
optim:
  schedule: cosine
train:
  steps: $STEPS
  checkpoint_every: 2
  seed: 7
  augment: true
CFG
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/a" > "$T/a.log" 2>&1 || { cat "$T/a.log"; exit 1; }

# The same run, killed as soon as its second checkpoint exists.
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/b" > "$T/b1.log" 2>&1 &
pid=$!
for _ in $(seq 1 3000); do
  if [ -f "$T/b/checkpoint.safetensors" ] && grep -q "^4," "$T/b/loss.csv" 2>/dev/null; then break; fi
  sleep 0.02
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
[ -f "$T/b/checkpoint.safetensors" ] || { echo "no checkpoint before the kill"; cat "$T/b1.log"; exit 1; }
[ ! -f "$T/b/final.safetensors" ] || { echo "the run finished before it was killed; test inconclusive"; exit 1; }
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/b" --resume "$T/b/checkpoint.safetensors" > "$T/b2.log" 2>&1 \
  || { cat "$T/b2.log"; exit 1; }
resumed_at=$(sed -n 's/^resumed from .* at step \([0-9]*\)$/\1/p' "$T/b2.log")
echo "killed and resumed at step $resumed_at of $STEPS"
[ -n "$resumed_at" ] && [ "$resumed_at" -gt 0 ] && [ "$resumed_at" -lt "$STEPS" ] || { echo "bad resume step"; exit 1; }
"$PY" "$SRC/tests/train/st_compare.py" "$T/a/final.safetensors" "$T/b/final.safetensors"
# The loss log of the resumed run is the uninterrupted one.
cmp <(cut -d, -f1-9 "$T/a/loss.csv") <(cut -d, -f1-9 "$T/b/loss.csv") || { echo "loss logs differ"; exit 1; }
# A resume with the same thread count is silent; with another it warns (bits differ).
! grep -q "warning: .* threads" "$T/b2.log" || { echo "unexpected thread warning"; cat "$T/b2.log"; exit 1; }
other=$(( ${OMP_NUM_THREADS%%,*} == 1 ? 2 : 1 ))
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/d" --set train.steps=$((STEPS + 2)) --set train.threads=$other \
  --resume "$T/b/final.safetensors" > "$T/d.log" 2>&1 || { cat "$T/d.log"; exit 1; }
grep -q "warning: .* threads, this one has $other" "$T/d.log" || { echo "no thread-count warning"; cat "$T/d.log"; exit 1; }
# A corrupt checkpoint is refused with a clear message and a non-zero exit.
cp "$T/b/final.safetensors" "$T/bad.safetensors"
printf '\x01' | dd of="$T/bad.safetensors" bs=1 seek=200 conv=notrunc 2>/dev/null
if "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/c" --resume "$T/bad.safetensors" > "$T/c.log" 2>&1; then
  echo "a corrupt checkpoint was accepted"; exit 1
fi
grep -q "checkpoint $T/bad.safetensors" "$T/c.log" || { cat "$T/c.log"; exit 1; }
echo "resume: identical final state"
