#!/usr/bin/env bash
# Test-time adaptation (dfm eval --adapt N, dfm match --model CKPT --adapt N, train/adapt.h):
#  - --adapt 0 is the plain evaluation, byte for byte;
#  - adaptation changes the map (it does something);
#  - eval and match give the same adapted map of a pair;
#  - nothing carries over from one pair to the next: a pair adapted after another one gets the
#    same map as the pair adapted alone (the weights and Adam state are reset per pair);
#  - --pointmap features: the map from the features, the same in eval and match;
#  - a supervised checkpoint, --adapt without --model and bad values are refused with exit 2.
set -euo pipefail
. "$(dirname "$0")/common.sh"
test_workdir adapt
tiny_demo wks "n_descr: 16"
cat >> "$T/cfg.yaml" <<CFG
loss:
  type: unsupervised
  w_couple: 1.0
  couple_samples: 200
  w_orient: 0.1
train:
  steps: 6
  seed: 3
  threads: 1
CFG
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/run" > "$T/train.log" 2>&1 || { cat "$T/train.log"; exit 1; }
CK="$T/run/final.safetensors"
names=($(cat "$T/data/train.txt" "$T/data/test.txt"))
a=${names[4]} b=${names[5]} c=${names[0]}
printf '%s %s\n' "$a" "$b" > one.txt
printf '%s %s\n%s %s\n' "$c" "$a" "$a" "$b" > two.txt

"$DFM" eval "$CK" --pairs one.txt --out plain > plain.log 2>&1 || { cat plain.log; fail "eval"; }
"$DFM" eval "$CK" --pairs one.txt --adapt 0 --out zero > zero.log 2>&1 || { cat zero.log; fail "eval --adapt 0"; }
cmp -s "plain/${a}__${b}.map" "zero/${a}__${b}.map" || fail "--adapt 0 changed the map"

"$DFM" eval "$CK" --pairs one.txt --adapt 8 --adapt-lr 0.01 --out ad > ad.log 2>&1 || { cat ad.log; fail "eval --adapt"; }
grep -q "adapted for 8 steps" ad.log || fail "eval does not say it adapts"
cmp -s "plain/${a}__${b}.map" "ad/${a}__${b}.map" && fail "adaptation left the map unchanged"

off=$(ls "$T/data/off" | head -1); ext=${off##*.}
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --model "$CK" --adapt 8 --adapt-lr 0.01 --out m.map \
  > m.log 2>&1 || { cat m.log; fail "match --adapt"; }
cmp -s m.map "ad/${a}__${b}.map" || fail "match --adapt and eval --adapt give different maps"

"$DFM" eval "$CK" --pairs two.txt --adapt 8 --adapt-lr 0.01 --out ad2 > ad2.log 2>&1 || { cat ad2.log; fail "two pairs"; }
cmp -s "ad2/${a}__${b}.map" "ad/${a}__${b}.map" || fail "the previous pair's adaptation carried over"

# eval.pointmap: features (--pointmap): another map than from C; eval = match.
"$DFM" eval "$CK" --pairs one.txt --pointmap features --out pf > pf.log 2>&1 || { cat pf.log; fail "eval --pointmap"; }
grep -q "map from features" pf.log || fail "eval does not say the map is from the features"
cmp -s "plain/${a}__${b}.map" "pf/${a}__${b}.map" && fail "--pointmap features gave the map from C"
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --model "$CK" --pointmap features --out pf.map \
  > pfm.log 2>&1 || { cat pfm.log; fail "match --pointmap"; }
cmp -s pf.map "pf/${a}__${b}.map" || fail "match --pointmap features and eval --pointmap features differ"
"$DFM" eval "$CK" --pairs one.txt --pointmap features --adapt 4 --adapt-lr 0.01 --out pfa > pfa.log 2>&1 \
  || { cat pfa.log; fail "eval --pointmap features --adapt"; }

# Refusals.
"$DFM" train "$T/cfg.yaml" --set loss.type=supervised --set train.out_dir="$T/sup" > sup.log 2>&1 \
  || { cat sup.log; fail "supervised training"; }
set +e
"$DFM" eval "$T/sup/final.safetensors" --pairs one.txt --adapt 3 > r1.log 2>&1; r1=$?
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --adapt 3 --out x.map > r2.log 2>&1; r2=$?
"$DFM" eval "$CK" --pairs one.txt --adapt -1 > r3.log 2>&1; r3=$?
"$DFM" eval "$CK" --pairs one.txt --adapt 2 --adapt-lr 5 > r4.log 2>&1; r4=$?
"$DFM" eval "$CK" --pairs one.txt --pointmap nearest > r5.log 2>&1; r5=$?
set -e
[ $r1 = 2 ] && grep -q "supervised" r1.log || { cat r1.log; fail "supervised checkpoint not refused (rc $r1)"; }
[ $r2 = 2 ] && grep -q -- "--model" r2.log || { cat r2.log; fail "--adapt without --model not refused (rc $r2)"; }
[ $r3 = 2 ] && grep -q -- "--adapt" r3.log || { cat r3.log; fail "--adapt -1 not refused (rc $r3)"; }
[ $r4 = 2 ] && grep -q -- "--adapt-lr" r4.log || { cat r4.log; fail "--adapt-lr 5 not refused (rc $r4)"; }
[ $r5 = 2 ] && grep -q -- "--pointmap" r5.log || { cat r5.log; fail "--pointmap nearest not refused (rc $r5)"; }
echo "test_adapt: all checks passed"
