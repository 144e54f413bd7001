#!/usr/bin/env bash
# The functional map's size at inference (eval.fmap_k, dfm eval / dfm match --model --fmap-k K,
# pipeline_inference_config): the FM layer solved at K from the same features.
#  - --fmap-k equal to the checkpoint's fmap.k is the plain evaluation, byte for byte;
#  - another K gives another map, and eval and match give the same map at that K;
#  - eval.fmap_k in the config: the checkpoint keeps it, so dfm eval uses it by default (the same
#    map as --fmap-k K), and the validation that dfm train logs is the one dfm eval --val gives;
#  - K outside [2, model.k_eig], --fmap-k without --model and a bad eval.fmap_k are refused
#    with exit 2 and a message naming the option or key.
set -euo pipefail
. "$(dirname "$0")/common.sh"
test_workdir fmap_k
tiny_demo wks "n_descr: 16"
tiny_trained 6 3 unsupervised

"$DFM" eval "$CK" --pairs one.txt --out plain > plain.log 2>&1 || { cat plain.log; fail "eval"; }
"$DFM" eval "$CK" --pairs one.txt --fmap-k 10 --out k10 > k10.log 2>&1 || { cat k10.log; fail "eval --fmap-k 10"; }
cmp -s "plain/${a}__${b}.map" "k10/${a}__${b}.map" || fail "--fmap-k = fmap.k changed the map"
"$DFM" eval "$CK" --pairs one.txt --fmap-k 20 --out k20 > k20.log 2>&1 || { cat k20.log; fail "eval --fmap-k 20"; }
cmp -s "plain/${a}__${b}.map" "k20/${a}__${b}.map" && fail "--fmap-k 20 gave the map at fmap.k = 10"
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --model "$CK" --fmap-k 20 --fmap-out c20.fmap --out m20.map \
  > m20.log 2>&1 || { cat m20.log; fail "match --fmap-k 20"; }
cmp -s m20.map "k20/${a}__${b}.map" || fail "match --fmap-k 20 and eval --fmap-k 20 give different maps"
grep -q "^size 20 20$" c20.fmap || fail "match --fmap-k 20 did not write a 20 x 20 map ($(grep '^size' c20.fmap))"

# eval.fmap_k in the config: kept in the checkpoint, the default of dfm eval, and what the
# training's validation measures.
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/vrun" --set eval.fmap_k=20 --set data.val_last=2 \
  --set eval.every=3 > vtrain.log 2>&1 || { cat vtrain.log; fail "train with eval.fmap_k"; }
"$DFM" eval "$T/vrun/final.safetensors" --pairs one.txt --out v20 > v20.log 2>&1 || { cat v20.log; fail "eval (fmap_k 20)"; }
"$DFM" eval "$T/vrun/final.safetensors" --pairs one.txt --fmap-k 20 --out v20b > v20b.log 2>&1 || fail "eval --fmap-k"
"$DFM" eval "$T/vrun/final.safetensors" --pairs one.txt --fmap-k 10 --out v10 > v10.log 2>&1 || fail "eval --fmap-k 10"
cmp -s "v20/${a}__${b}.map" "v20b/${a}__${b}.map" || fail "eval.fmap_k = 20 is not the default of dfm eval"
cmp -s "v20/${a}__${b}.map" "v10/${a}__${b}.map" && fail "--fmap-k 10 did not override eval.fmap_k = 20"
vcol=$(head -1 "$T/vrun/loss.csv" | tr , '\n' | grep -n '^val_error_x100$' | cut -d: -f1)
[ -n "$vcol" ] || fail "no val_error_x100 column in loss.csv"
logged=$(awk -F, -v c="$vcol" 'NR > 1 && $1 == 6 { printf "%.3f", $c }' "$T/vrun/loss.csv")
"$DFM" eval "$T/vrun/final.safetensors" --val --out vval > vval.log 2>&1 || { cat vval.log; fail "eval --val"; }
evald=$(sed -n 's/^mean geodesic error (x100): \([0-9.]*\) over.*/\1/p' vval.log)
[ -n "$logged" ] && [ "$evald" = "$logged" ] || fail "dfm eval --val gives $evald, training logged '$logged' at step 6"
"$DFM" eval "$T/vrun/final.safetensors" --val --fmap-k 10 --out vval10 > vval10.log 2>&1 || fail "eval --val --fmap-k 10"
evald10=$(sed -n 's/^mean geodesic error (x100): \([0-9.]*\) over.*/\1/p' vval10.log)
[ "$evald10" != "$evald" ] || fail "validation at k = 10 and 20 agree exactly ($evald): the key did nothing"

# Refusals.
set +e
"$DFM" eval "$CK" --pairs one.txt --fmap-k 25 > r1.log 2>&1; r1=$?
"$DFM" eval "$CK" --pairs one.txt --fmap-k 1 > r2.log 2>&1; r2=$?
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --fmap-k 20 --out x.map > r3.log 2>&1; r3=$?
"$DFM" train "$T/cfg.yaml" --set eval.fmap_k=30 --set train.out_dir="$T/bad" > r4.log 2>&1; r4=$?
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --model "$CK" --fmap-k 25 --out x.map > r5.log 2>&1; r5=$?
set -e
[ $r1 = 2 ] && grep -q -- "--fmap-k 25" r1.log && grep -q "k_eig = 24" r1.log || { cat r1.log; fail "--fmap-k 25 not refused (rc $r1)"; }
[ $r2 = 2 ] && grep -q -- "--fmap-k" r2.log || { cat r2.log; fail "--fmap-k 1 not refused (rc $r2)"; }
[ $r3 = 2 ] && grep -q -- "--model" r3.log || { cat r3.log; fail "--fmap-k without --model not refused (rc $r3)"; }
[ $r4 -ne 0 ] && grep -q "eval.fmap_k = 30" r4.log || { cat r4.log; fail "eval.fmap_k = 30 not refused (rc $r4)"; }
[ $r5 = 2 ] && grep -q -- "--fmap-k 25" r5.log || { cat r5.log; fail "match --fmap-k 25 not refused (rc $r5)"; }
echo "test_fmap_k: all checks passed"
