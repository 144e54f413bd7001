#!/usr/bin/env bash
# How the point map's functional map is solved at inference (eval.fmap_mu, eval.fmap_symmetric;
# dfm eval / dfm match --model --fmap-mu MU, --fmap-symmetric on|off):
#  - --fmap-mu equal to the checkpoint's fmap.mu and --fmap-symmetric off are the plain
#    evaluation, byte for byte; another weight, or on, another map;
#  - dfm match gives dfm eval's map with the same options;
#  - dfm set-eval stores both keys: dfm eval then uses them by default (the map of the flags),
#    and the flags override them; the validation dfm train logs follows them;
#  - a bad value, the flags without --model and a bad eval.fmap_mu are refused with exit 2 (1 for
#    dfm train) and a message naming the option or key.
set -euo pipefail
. "$(dirname "$0")/common.sh"
test_workdir fmap_solve
tiny_demo wks "n_descr: 16"
tiny_trained 6 3 unsupervised
map() { echo "$1/${a}__${b}.map"; }
ev() {  # out-dir args...
  local out=$1; shift
  "$DFM" eval "$@" --pairs one.txt --out "$out" > "$out.log" 2>&1 || { cat "$out.log"; fail "eval $*"; }
}
ev plain "$CK"
ev mu_same "$CK" --fmap-mu 1e-3
ev sym_off "$CK" --fmap-symmetric off
ev mu_big "$CK" --fmap-mu 0.1
ev sym_on "$CK" --fmap-symmetric on
ev both "$CK" --fmap-mu 0.1 --fmap-symmetric on
cmp -s "$(map plain)" "$(map mu_same)" || fail "--fmap-mu = fmap.mu changed the map"
cmp -s "$(map plain)" "$(map sym_off)" || fail "--fmap-symmetric off changed the map"
cmp -s "$(map plain)" "$(map mu_big)" && fail "--fmap-mu 0.1 gave the plain map"
cmp -s "$(map plain)" "$(map sym_on)" && fail "--fmap-symmetric on gave the plain map"
cmp -s "$(map mu_big)" "$(map both)" && fail "--fmap-symmetric on with --fmap-mu 0.1 gave the map without it"
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --model "$CK" --fmap-mu 0.1 --fmap-symmetric on --out m.map \
  > m.log 2>&1 || { cat m.log; fail "match --fmap-mu --fmap-symmetric"; }
cmp -s m.map "$(map both)" || fail "match and eval with --fmap-mu 0.1 --fmap-symmetric on give different maps"

# The keys in the checkpoint (dfm set-eval): the defaults of dfm eval and dfm match; the flags win.
"$DFM" set-eval "$CK" --set eval.fmap_mu=0.1 --set eval.fmap_symmetric=true --out "$T/set.safetensors" > set.log 2>&1 \
  || { cat set.log; fail "set-eval"; }
ev set_default "$T/set.safetensors"
ev set_back "$T/set.safetensors" --fmap-mu 1e-3 --fmap-symmetric off
cmp -s "$(map both)" "$(map set_default)" || fail "eval.fmap_mu / eval.fmap_symmetric are not dfm eval's defaults"
cmp -s "$(map plain)" "$(map set_back)" || fail "--fmap-mu 1e-3 --fmap-symmetric off did not override the keys"
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --model "$T/set.safetensors" --out ms.map > ms.log 2>&1 \
  || { cat ms.log; fail "match (keys set)"; }
cmp -s ms.map "$(map both)" || fail "dfm match does not use the checkpoint's eval.fmap_mu / eval.fmap_symmetric"

# The training's validation follows the keys.
"$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/vrun" --set eval.fmap_symmetric=true --set eval.fmap_mu=0.01 \
  --set data.val_last=2 --set eval.every=3 > vtrain.log 2>&1 || { cat vtrain.log; fail "train with the keys"; }
vcol=$(head -1 "$T/vrun/loss.csv" | tr , '\n' | grep -n '^val_error_x100$' | cut -d: -f1)
logged=$(awk -F, -v c="$vcol" 'NR > 1 && $1 == 6 { printf "%.3f", $c }' "$T/vrun/loss.csv")
"$DFM" eval "$T/vrun/final.safetensors" --val --out vval > vval.log 2>&1 || { cat vval.log; fail "eval --val"; }
evald=$(sed -n 's/^mean geodesic error (x100): \([0-9.]*\) over.*/\1/p' vval.log)
[ -n "$logged" ] && [ "$evald" = "$logged" ] || fail "dfm eval --val gives $evald, training logged '$logged' at step 6"
"$DFM" eval "$T/vrun/final.safetensors" --val --fmap-symmetric off --out vval_off > vval_off.log 2>&1 || fail "eval --val off"
evald_off=$(sed -n 's/^mean geodesic error (x100): \([0-9.]*\) over.*/\1/p' vval_off.log)
[ "$evald_off" != "$evald" ] || fail "validation with and without eval.fmap_symmetric agree exactly ($evald)"

# Refusals.
set +e
"$DFM" eval "$CK" --pairs one.txt --fmap-symmetric maybe > r1.log 2>&1; r1=$?
"$DFM" eval "$CK" --pairs one.txt --fmap-mu -1 > r2.log 2>&1; r2=$?
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --fmap-mu 0.1 --out x.map > r3.log 2>&1; r3=$?
"$DFM" match "$T/data/off/$a.$ext" "$T/data/off/$b.$ext" --fmap-symmetric on --out x.map > r4.log 2>&1; r4=$?
"$DFM" train "$T/cfg.yaml" --set eval.fmap_mu=-0.5 --set train.out_dir="$T/bad" > r5.log 2>&1; r5=$?
"$DFM" set-eval "$CK" --set eval.fmap_symmetric=maybe --out "$T/bad.safetensors" > r6.log 2>&1; r6=$?
set -e
[ $r1 = 2 ] && grep -q -- "--fmap-symmetric 'maybe'" r1.log && grep -q "on or off" r1.log || { cat r1.log; fail "--fmap-symmetric maybe not refused (rc $r1)"; }
[ $r2 = 2 ] && grep -q -- "--fmap-mu" r2.log || { cat r2.log; fail "--fmap-mu -1 not refused (rc $r2)"; }
[ $r3 = 2 ] && grep -q -- "--model" r3.log || { cat r3.log; fail "--fmap-mu without --model not refused (rc $r3)"; }
[ $r4 = 2 ] && grep -q -- "--model" r4.log || { cat r4.log; fail "--fmap-symmetric without --model not refused (rc $r4)"; }
[ $r5 -ne 0 ] && grep -q "eval.fmap_mu" r5.log || { cat r5.log; fail "eval.fmap_mu = -0.5 not refused (rc $r5)"; }
[ $r6 -ne 0 ] && grep -q "eval.fmap_symmetric" r6.log && [ ! -e "$T/bad.safetensors" ] || { cat r6.log; fail "eval.fmap_symmetric=maybe not refused (rc $r6)"; }
echo "test_fmap_solve: all checks passed"
