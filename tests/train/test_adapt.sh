#!/usr/bin/env bash
# Test-time adaptation (dfm eval --adapt N, dfm match --model CKPT --adapt N, train/adapt.h):
#  - --adapt 0 is the plain evaluation, byte for byte;
#  - adaptation changes the map (it does something);
#  - eval and match give the same adapted map of a pair;
#  - nothing carries over from one pair to the next: a pair adapted after another one gets the
#    same map as the pair adapted alone (the weights and Adam state are reset per pair);
#  - --pointmap features: the map from the features, the same in eval and match;
#  - --adapt-set loss.KEY=VALUE changes the adaptation's loss: the checkpoint's own value gives
#    the same map byte for byte, another one another map, the same in eval and match; keys
#    outside loss.*, bad values and --adapt-set without --adapt are refused;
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

# --adapt-set: the checkpoint's own value changes nothing; the Sinkhorn term added for the
# adaptation changes the map, and its samples drawn by area change it again; eval = match.
"$DFM" eval "$CK" --pairs one.txt --adapt 8 --adapt-lr 0.01 --adapt-set loss.w_orient=0.1 --out as0 > as0.log 2>&1 \
  || { cat as0.log; fail "eval --adapt-set (the checkpoint's value)"; }
cmp -s "as0/${a}__${b}.map" "ad/${a}__${b}.map" || fail "--adapt-set with the checkpoint's own value changed the map"
"$DFM" eval "$CK" --pairs one.txt --adapt 8 --adapt-lr 0.01 --adapt-set loss.w_sinkhorn=1 --adapt-set loss.sinkhorn_samples=100 \
  --out as1 > as1.log 2>&1 || { cat as1.log; fail "eval --adapt-set loss.w_sinkhorn=1"; }
cmp -s "as1/${a}__${b}.map" "ad/${a}__${b}.map" && fail "--adapt-set loss.w_sinkhorn=1 left the adapted map unchanged"
"$DFM" eval "$CK" --pairs one.txt --adapt 8 --adapt-lr 0.01 --adapt-set loss.w_sinkhorn=1 --adapt-set loss.sinkhorn_samples=100 \
  --adapt-set loss.sinkhorn_sampling=area --out as2 > as2.log 2>&1 || { cat as2.log; fail "eval --adapt-set sampling"; }
cmp -s "as2/${a}__${b}.map" "as1/${a}__${b}.map" && fail "loss.sinkhorn_sampling=area left the adapted map unchanged"
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --model "$CK" --adapt 8 --adapt-lr 0.01 --adapt-set loss.w_sinkhorn=1 \
  --adapt-set loss.sinkhorn_samples=100 --adapt-set loss.sinkhorn_sampling=area --out as2.map > as2m.log 2>&1 \
  || { cat as2m.log; fail "match --adapt-set"; }
cmp -s as2.map "as2/${a}__${b}.map" || fail "match --adapt-set and eval --adapt-set give different maps"

# Refusals.
"$DFM" train "$T/cfg.yaml" --set loss.type=supervised --set train.out_dir="$T/sup" > sup.log 2>&1 \
  || { cat sup.log; fail "supervised training"; }
set +e
"$DFM" eval "$T/sup/final.safetensors" --pairs one.txt --adapt 3 > r1.log 2>&1; r1=$?
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --adapt 3 --out x.map > r2.log 2>&1; r2=$?
"$DFM" eval "$CK" --pairs one.txt --adapt -1 > r3.log 2>&1; r3=$?
"$DFM" eval "$CK" --pairs one.txt --adapt 2 --adapt-lr 5 > r4.log 2>&1; r4=$?
"$DFM" eval "$CK" --pairs one.txt --pointmap nearest > r5.log 2>&1; r5=$?
"$DFM" eval "$CK" --pairs one.txt --adapt 2 --adapt-set train.steps=3 > r6.log 2>&1; r6=$?
"$DFM" eval "$CK" --pairs one.txt --adapt-set loss.w_couple=2 > r7.log 2>&1; r7=$?
"$DFM" eval "$CK" --pairs one.txt --adapt 2 --adapt-set loss.sinkhorn_sampling=areas > r8.log 2>&1; r8=$?
"$DFM" eval "$CK" --pairs one.txt --adapt 2 --adapt-set loss.w_couple > r9.log 2>&1; r9=$?
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --adapt-set loss.w_couple=2 --out x.map > r10.log 2>&1; r10=$?
set -e
[ $r6 = 2 ] && grep -q "only loss" r6.log || { cat r6.log; fail "--adapt-set train.steps=3 not refused (rc $r6)"; }
[ $r7 = 2 ] && grep -q -- "--adapt N" r7.log || { cat r7.log; fail "--adapt-set without --adapt not refused (rc $r7)"; }
[ $r8 = 2 ] && grep -q "vertex, area" r8.log || { cat r8.log; fail "--adapt-set with a bad value not refused (rc $r8)"; }
[ $r9 = 2 ] && grep -q "KEY=VALUE" r9.log || { cat r9.log; fail "--adapt-set without = not refused (rc $r9)"; }
[ $r10 = 2 ] && grep -q -- "--model" r10.log || { cat r10.log; fail "--adapt-set without --model not refused (rc $r10)"; }
[ $r1 = 2 ] && grep -q "supervised" r1.log || { cat r1.log; fail "supervised checkpoint not refused (rc $r1)"; }
[ $r2 = 2 ] && grep -q -- "--model" r2.log || { cat r2.log; fail "--adapt without --model not refused (rc $r2)"; }
[ $r3 = 2 ] && grep -q -- "--adapt" r3.log || { cat r3.log; fail "--adapt -1 not refused (rc $r3)"; }
[ $r4 = 2 ] && grep -q -- "--adapt-lr" r4.log || { cat r4.log; fail "--adapt-lr 5 not refused (rc $r4)"; }
[ $r5 = 2 ] && grep -q -- "--pointmap" r5.log || { cat r5.log; fail "--pointmap nearest not refused (rc $r5)"; }
echo "test_adapt: all checks passed"
