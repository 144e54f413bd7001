#!/usr/bin/env bash
# train.init (fine-tuning; pipeline_net_init_from): a run starts from a trained checkpoint's
# network instead of random weights.
#  - the run's init.safetensors holds exactly the weights of the checkpoint it started from (the
#    same maps under dfm eval), also when the new run has another fmap.k;
#  - the run then trains from there: its final weights differ from the start and from a run of
#    the same config from random weights;
#  - the key is kept in the run's checkpoints (provenance) and absent from configs without it;
#  - a checkpoint of another model (width, input) or a missing file is refused before anything
#    is written, with a message naming the file and the key.
set -euo pipefail
. "$(dirname "$0")/common.sh"
test_workdir init
tiny_demo wks "n_descr: 16"
cat >> "$T/cfg.yaml" <<CFG
loss:
  type: unsupervised
train:
  steps: 4
  seed: 3
  threads: 1
CFG

"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/a" > a.log 2>&1 || { cat a.log; fail "train a"; }
names=($(cat "$T/data/train.txt" "$T/data/test.txt"))
printf '%s %s\n' "${names[4]}" "${names[5]}" > one.txt
map="${names[4]}__${names[5]}.map"
"$DFM" inspect "$T/a/final.safetensors" | grep -q "init:" && fail "a config without train.init prints the key"

# A larger functional map trained from a's network.
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/b" --set train.init="$T/a/final.safetensors" --set fmap.k=12 \
  > b.log 2>&1 || { cat b.log; fail "train b from a"; }
grep -q "weights: from $T/a/final.safetensors (train.init)" b.log || fail "train b does not say where its weights come from"
"$DFM" eval "$T/a/final.safetensors" --pairs one.txt --fmap-k 12 --out ea > ea.log 2>&1 || { cat ea.log; fail "eval a"; }
"$DFM" eval "$T/b/init.safetensors" --pairs one.txt --out eb0 > eb0.log 2>&1 || { cat eb0.log; fail "eval b init"; }
cmp -s "ea/$map" "eb0/$map" || fail "b's initial weights are not a's (the maps at k = 12 differ)"
"$DFM" eval "$T/b/final.safetensors" --pairs one.txt --out eb > eb.log 2>&1 || { cat eb.log; fail "eval b"; }
cmp -s "eb0/$map" "eb/$map" && fail "b did not train from its initial weights (same map before and after)"
"$DFM" inspect "$T/b/final.safetensors" | grep -q "init: \"$T/a/final.safetensors\"" \
  || fail "b's checkpoint does not record train.init"

# The same config from random weights ends elsewhere.
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/c" --set fmap.k=12 > c.log 2>&1 || { cat c.log; fail "train c"; }
"$DFM" eval "$T/c/final.safetensors" --pairs one.txt --out ec > ec.log 2>&1 || { cat ec.log; fail "eval c"; }
cmp -s "ec/$map" "eb/$map" && fail "a run from train.init ends where the run from random weights does"

# Refusals: another model, another input, a missing file; nothing written.
set +e
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r1" --set train.init="$T/a/final.safetensors" --set model.width=8 \
  > r1.log 2>&1; r1=$?
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r2" --set train.init="$T/a/final.safetensors" --set model.input=hks \
  > r2.log 2>&1; r2=$?
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r3" --set train.init="$T/missing.safetensors" > r3.log 2>&1; r3=$?
set -e
[ $r1 -ne 0 ] && grep -q "model.width is 16, this config's 8" r1.log || { cat r1.log; fail "another width was not refused"; }
[ $r2 -ne 0 ] && grep -q "model.input is wks, this config's hks" r2.log || { cat r2.log; fail "another input was not refused"; }
[ $r3 -ne 0 ] && grep -q "missing.safetensors" r3.log || { cat r3.log; fail "a missing train.init was not refused"; }
for d in r1 r2 r3; do [ ! -e "$T/$d" ] || fail "a refused run wrote $T/$d"; done
echo "PASS"
