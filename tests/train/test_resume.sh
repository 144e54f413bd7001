#!/usr/bin/env bash
# dfm train --resume continues exactly: a run killed with SIGKILL and resumed from its
# last checkpoint ends with the same weights, optimiser state and RNG state, bit for bit,
# as an uninterrupted run. Exercises dropout, random rotations and descriptor sampling, and
# (second part) validation with its best checkpoint.
set -euo pipefail
. "$(dirname "$0")/common.sh"
PY=/usr/bin/python3
[ -x "$PY" ] || { echo "SKIPPED: $PY missing (needed to compare checkpoints)"; exit 77; }
threads=${OMP_NUM_THREADS:-1}  # this test follows the caller's thread count
test_workdir resume
export OMP_NUM_THREADS=$threads
STEPS=20
[ -n "${DFM_SANITIZER:-}" ] && STEPS=12
# The loss log without its (timing) seconds column: the columns move as loss terms are added.
no_seconds() { awk -F, -v OFS=, 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == "seconds") c = i } { $c = ""; print }' "$1"; }
tiny_demo xyz
cat >> "$T/cfg.yaml" <<CFG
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
cmp <(no_seconds "$T/a/loss.csv") <(no_seconds "$T/b/loss.csv") || { echo "loss logs differ"; exit 1; }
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

# With validation (the last 3 of 6 training shapes, every 3 steps): the same after a SIGKILL and
# a resume — final weights, best.safetensors, the loss log with its validation column — and the
# same weights as a run without validation on the remaining 3 training shapes (validating draws
# nothing from the training's random streams); dfm eval --val of best.safetensors gives the
# error logged for its step.
"$DFM" demo-data "$T/vdata" --shapes 8 --train 6 >/dev/null
sed -e "s|dir: $T/data|dir: $T/vdata\n  val_last: 3|" "$T/cfg.yaml" > "$T/vcfg.yaml"
printf 'eval:\n  every: 3\n' >> "$T/vcfg.yaml"
"$DFM" train "$T/vcfg.yaml" --set train.out_dir="$T/va" > "$T/va.log" 2>&1 || { cat "$T/va.log"; exit 1; }
[ -f "$T/va/best.safetensors" ] || { echo "no best.safetensors"; cat "$T/va.log"; exit 1; }
head -1 "$T/va/loss.csv" | grep -q ',seconds,val_error_x100$' || { echo "no validation column"; head -2 "$T/va/loss.csv"; exit 1; }
# every 3 steps and the last: 7 for 20 steps, 4 for the sanitizer build's 12
want_val=$(( STEPS / 3 + (STEPS % 3 != 0) ))
vcol=$(head -1 "$T/va/loss.csv" | tr , '\n' | grep -n '^val_error_x100$' | cut -d: -f1)
[ "$(cut -d, -f"$vcol" "$T/va/loss.csv" | sed 1d | grep -c .)" -eq "$want_val" ] || { echo "not $want_val validations (every 3 of $STEPS and the last)"; exit 1; }
"$DFM" train "$T/vcfg.yaml" --set train.out_dir="$T/vb" > "$T/vb1.log" 2>&1 &
pid=$!
for _ in $(seq 1 3000); do
  if [ -f "$T/vb/checkpoint.safetensors" ] && grep -q "^5," "$T/vb/loss.csv" 2>/dev/null; then break; fi
  sleep 0.02
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
[ ! -f "$T/vb/final.safetensors" ] || { echo "the validating run finished before it was killed; test inconclusive"; exit 1; }
"$DFM" train "$T/vcfg.yaml" --set train.out_dir="$T/vb" --resume "$T/vb/checkpoint.safetensors" > "$T/vb2.log" 2>&1 \
  || { cat "$T/vb2.log"; exit 1; }
echo "validating run killed and resumed at step $(sed -n 's/^resumed from .* at step \([0-9]*\)$/\1/p' "$T/vb2.log")"
"$PY" "$SRC/tests/train/st_compare.py" "$T/va/final.safetensors" "$T/vb/final.safetensors"
"$PY" "$SRC/tests/train/st_compare.py" "$T/va/best.safetensors" "$T/vb/best.safetensors"
keep="1-$((vcol - 2)),$vcol"  # all but the seconds column
cmp <(cut -d, -f"$keep" "$T/va/loss.csv") <(cut -d, -f"$keep" "$T/vb/loss.csv") || { echo "validating loss logs differ"; exit 1; }
sed -n '/^[^#]/p' "$T/vdata/train.txt" | head -3 > "$T/vdata/train3.txt"
sed -e '/val_last/d' -e '/^eval:/,$d' "$T/vcfg.yaml" > "$T/ncfg.yaml"
"$DFM" train "$T/ncfg.yaml" --set train.out_dir="$T/vn" --set data.train_list=train3.txt > "$T/vn.log" 2>&1 \
  || { cat "$T/vn.log"; exit 1; }
"$PY" "$SRC/tests/train/st_compare.py" "$T/va/final.safetensors" "$T/vn/final.safetensors" \
  || { echo "validation changed the training"; exit 1; }
best_step=$("$PY" -c "import json,struct,sys; r=open(sys.argv[1],'rb').read(); n=struct.unpack('<Q',r[:8])[0]; print(json.loads(r[8:8+n])['__metadata__']['step'])" "$T/va/best.safetensors")
logged=$(awk -F, -v s="$best_step" -v c="$vcol" '$1 == s { printf "%.3f", $c }' "$T/va/loss.csv")
min=$(cut -d, -f"$vcol" "$T/va/loss.csv" | sed 1d | grep . | sort -g | head -1 | awk '{ printf "%.3f", $1 }')
[ "$logged" = "$min" ] || { echo "best.safetensors (step $best_step, $logged) is not the lowest validation error ($min)"; exit 1; }
"$DFM" eval "$T/va/best.safetensors" --val --out "$T/veval" > "$T/veval.log" 2>&1 || { cat "$T/veval.log"; exit 1; }
evald=$(sed -n 's/^mean geodesic error (x100): \([0-9.]*\) over.*/\1/p' "$T/veval.log")
[ "$evald" = "$logged" ] || { echo "dfm eval --val gives $evald, training logged $logged at step $best_step"; exit 1; }
"$DFM" eval "$T/va/init.safetensors" --val --out "$T/veval0" > "$T/veval0.log" 2>&1 || { cat "$T/veval0.log"; exit 1; }
echo "validation: best at step $best_step ($logged), dfm eval --val agrees; before training $(sed -n 's/^mean geodesic error (x100): \([0-9.]*\) over.*/\1/p' "$T/veval0.log")"

# Mini-batches (train.batch = 3: each slot its own random streams, the slot gradients summed in
# slot order): killed after a checkpoint and resumed, the same as uninterrupted; and the batch
# changes the training (a batch of 3 is not 3 steps of 1).
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/ba" --set train.batch=3 > "$T/ba.log" 2>&1 || { cat "$T/ba.log"; exit 1; }
grep -q "^batch: 3 pairs per step" "$T/ba.log" || { echo "no batch line"; cat "$T/ba.log"; exit 1; }
"$DFM" inspect "$T/ba/final.safetensors" | grep -q "^    batch: 3$" || { echo "train.batch not in the stored config"; exit 1; }
! "$DFM" inspect "$T/a/final.safetensors" | grep -q "batch:" || { echo "train.batch = 1 printed in the stored config"; exit 1; }
! "$PY" "$SRC/tests/train/st_compare.py" "$T/a/final.safetensors" "$T/ba/final.safetensors" >/dev/null \
  || { echo "train.batch=3 gave the weights of train.batch=1"; exit 1; }
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/bb" --set train.batch=3 > "$T/bb1.log" 2>&1 &
pid=$!
for _ in $(seq 1 3000); do
  if [ -f "$T/bb/checkpoint.safetensors" ] && grep -q "^4," "$T/bb/loss.csv" 2>/dev/null; then break; fi
  sleep 0.02
done
kill -9 "$pid" 2>/dev/null || true
wait "$pid" 2>/dev/null || true
[ ! -f "$T/bb/final.safetensors" ] || { echo "the batch run finished before it was killed; test inconclusive"; exit 1; }
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/bb" --set train.batch=3 --resume "$T/bb/checkpoint.safetensors" \
  > "$T/bb2.log" 2>&1 || { cat "$T/bb2.log"; exit 1; }
echo "batch run killed and resumed at step $(sed -n 's/^resumed from .* at step \([0-9]*\)$/\1/p' "$T/bb2.log")"
"$PY" "$SRC/tests/train/st_compare.py" "$T/ba/final.safetensors" "$T/bb/final.safetensors"
cmp <(no_seconds "$T/ba/loss.csv") <(no_seconds "$T/bb/loss.csv") || { echo "batch loss logs differ"; exit 1; }
# Epochs count pairs: 2 epochs of the 12 ordered pairs of 4 shapes in batches of 5 take 5 steps.
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/be" --set train.batch=5 --set train.steps=0 --set train.epochs=2 \
  > "$T/be.log" 2>&1 || { cat "$T/be.log"; exit 1; }
grep -q "; 5 steps (12 ordered pairs per epoch)" "$T/be.log" || { echo "not 5 steps"; grep model: "$T/be.log"; exit 1; }
echo "resume: identical final state"
