#!/usr/bin/env bash
# dfm inspect: the shipped checkpoints print their metadata, one line per tensor and the config
# in the fixed format; two training runs of the demo config with the same seed (and thread
# count) give identical output, another seed a different one (so the comparison can fail);
# a missing, truncated, altered or foreign file is a clear error with exit code 1.
set -uo pipefail
DFM=${DFM_BIN:?DFM_BIN must point at the dfm program}
SRC=${DFM_SOURCE_DIR:-$(cd "$(dirname "$0")/../.." && pwd)}
T=$(mktemp -d /tmp/dfm_inspect.XXXXXX)
trap 'rm -rf "$T"' EXIT
export OMP_NUM_THREADS=1 DFM_CACHE="$T/cache"
fail=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }

# 1. The shipped checkpoints.
for ck in "$SRC"/checkpoints/*.safetensors; do
  name=$(basename "$ck")
  "$DFM" inspect "$ck" > "$T/$name.txt" 2> "$T/err.txt"
  check "$name: exit 0" "[ $? -eq 0 ]"
  check "$name: format, step and threads lines" \
    "grep -qx 'format dfm.checkpoint.1' '$T/$name.txt' && grep -qx 'step [0-9][0-9]*' '$T/$name.txt' && grep -qx 'threads [0-9][0-9]*' '$T/$name.txt'"
  n=$(grep -c '^tensor ' "$T/$name.txt")
  check "$name: $n tensor lines in the fixed format" \
    "[ $n -gt 10 ] && ! grep '^tensor ' '$T/$name.txt' | grep -vqE '^tensor [^ ]+ (F32|F64|U64) \\([0-9]+(, [0-9]+)*\\) [0-9a-f]{16}\$'"
  check "$name: the count line agrees" "grep -qE '^tensors $n [0-9]+ [0-9a-f]{16}\$' '$T/$name.txt'"
  check "$name: the config follows, indented" "grep -qx 'config' '$T/$name.txt' && grep -q '^  model:' '$T/$name.txt'"
  "$DFM" inspect "$ck" > "$T/again.txt"
  check "$name: the same output twice" "cmp -s '$T/$name.txt' '$T/again.txt'"
  "$DFM" inspect "$ck" --no-config > "$T/nocfg.txt"
  check "$name: --no-config leaves the config out" "! grep -q '^config' '$T/nocfg.txt' && [ \$(grep -c '^tensor ' '$T/nocfg.txt') -eq $n ]"
done

# 2. Two runs of the demo config, same seed: identical (the same out_dir, so the stored configs
# are equal too); another seed: different weights.
STEPS=6
train() {  # out_dir seed
  "$DFM" train "$SRC/configs/demo.yaml" --set train.steps=$STEPS --set train.checkpoint_every=$STEPS \
    --set train.log_every=$STEPS --set train.seed="$2" --set train.out_dir="$1" --overwrite > "$T/train.log" 2>&1 \
    || { echo "training failed:"; tail -20 "$T/train.log"; exit 1; }
}
train "$T/run" 1 && cp "$T/run/final.safetensors" "$T/a.safetensors"
train "$T/run" 1 && cp "$T/run/final.safetensors" "$T/b.safetensors"
train "$T/run" 2 && cp "$T/run/final.safetensors" "$T/c.safetensors"
for x in a b c; do "$DFM" inspect "$T/$x.safetensors" > "$T/$x.txt"; done
check "demo, seed 1 twice: identical inspect output" "diff '$T/a.txt' '$T/b.txt'"
check "demo, seed 1 twice: the files themselves identical" "cmp -s '$T/a.safetensors' '$T/b.safetensors'"
check "demo: step $STEPS recorded" "grep -qx 'step $STEPS' '$T/a.txt'"
check "demo, seed 2: the weights differ" "! diff -q <(grep '^tensor ' '$T/a.txt') <(grep '^tensor ' '$T/c.txt') > /dev/null"
check "demo, seed 2: the config differs in the seed" \
  "grep -q '^ *seed: 1\$' '$T/a.txt' && grep -q '^ *seed: 2\$' '$T/c.txt' && [ \$(diff '$T/a.txt' '$T/c.txt' | grep -c 'seed:') -eq 2 ]"

# 3. Bad files: a clear message naming the file, exit code 1, nothing on stdout.
bad() {  # name, expected message fragment, file
  "$DFM" inspect "$3" > "$T/bad.out" 2> "$T/bad.err"
  local rc=$?
  if [ $rc -eq 1 ] && grep -q -- "$2" "$T/bad.err" && grep -qF -- "$3" "$T/bad.err" && [ ! -s "$T/bad.out" ]; then
    echo "ok   bad file: $1"
  else echo "FAIL bad file: $1 (rc=$rc)"; cat "$T/bad.err"; fail=1; fi
}
bad "missing" "No such file" "$T/none.safetensors"
head -c 1000 "$T/a.safetensors" > "$T/trunc.safetensors"
bad "truncated" "truncated" "$T/trunc.safetensors"
cp "$T/a.safetensors" "$T/flip.safetensors"
size=$(stat -c %s "$T/flip.safetensors")
printf '\x55' | dd of="$T/flip.safetensors" bs=1 seek=$((size - 100)) conv=notrunc status=none
bad "one byte altered" "checksum" "$T/flip.safetensors"
printf 'not a checkpoint at all' > "$T/junk.safetensors"
bad "not a safetensors file" "not a safetensors file" "$T/junk.safetensors"
bad "a directory" "directory" "$T"
"$DFM" inspect > /dev/null 2>&1; check "no argument: usage error 2" "[ $? -eq 2 ]"
"$DFM" inspect "$T/a.safetensors" "$T/b.safetensors" > /dev/null 2>&1; check "two files: usage error 2" "[ $? -eq 2 ]"
"$DFM" inspect --frob "$T/a.safetensors" > /dev/null 2>&1; check "unknown option: usage error 2" "[ $? -eq 2 ]"
exit $fail
