#!/usr/bin/env bash
# dfm match on a FAUST_r pair: the map has one line per SRC vertex, values in [0, V_tgt), and a
# sensible geodesic error (--gt); with the shipped model (--model) it is byte for byte the map
# dfm eval writes for the pair (also from an OBJ copy of the source); bad arguments and files
# end with a clear message and a non-zero exit code, and leave no output behind.
set -uo pipefail
DFM=${DFM_BIN:?DFM_BIN must point to the dfm program}
DATA=${DFM_DATA:-${DFM_DATA_DEFAULT:-../shared/data}}
F=$DATA/FAUST_r
if [ ! -f "$F/off/tr_reg_080.off" ]; then
  if [ "${CI:-}" = true ]; then echo "FAUST_r missing under $DATA (CI=true: failure)"; exit 1; fi
  echo "SKIPPED: FAUST_r missing under $DATA"; exit 77
fi
T=$(mktemp -d /tmp/dfm_test_match.XXXXXX)
trap 'rm -rf "$T"' EXIT
export DFM_CACHE=$T/cache  # the operator cache of these runs (never the user's)
fail=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }
nverts() { awk 'NR==1 && $1 ~ /^[0-9]/ {print $1; exit} NR==2 && /^[0-9]/ {print $1; exit}' "$1"; }

SRC=$F/off/tr_reg_081.off; TGT=$F/off/tr_reg_082.off
NS=$(nverts "$SRC"); NT=$(nverts "$TGT")
# 1. With ZoomOut, evaluated against the ground truth (smaller under the sanitizers).
ZO=35:80; [ -n "${DFM_SANITIZER:-}" ] && ZO=25:40
"$DFM" match "$SRC" "$TGT" --zoomout $ZO --gt "$F/corres/tr_reg_081.vts" "$F/corres/tr_reg_082.vts" \
  --out "$T/map.txt" > "$T/out.txt" 2> "$T/err.txt"
rc=$?
cat "$T/out.txt"
check "exit code 0" "[ $rc -eq 0 ]"
check "one line per source vertex ($NS)" "[ \$(wc -l < '$T/map.txt') -eq $NS ]"
check "values are integers in [0, $NT)" "awk -v n=$NT '!/^[0-9]+\$/ || \$1 >= n {bad=1} END {exit bad}' '$T/map.txt'"
check "no temporary file left" "[ -z \"\$(ls '$T' | grep '^map\.txt\.tmp')\" ]"
err=$(sed -n 's/^mean geodesic error x100: \([0-9.]*\).*/\1/p' "$T/out.txt")
check "sensible error (< 8 x100, got '$err')" "[ -n '$err' ] && awk -v e='$err' 'BEGIN {exit !(e > 0.3 && e < 8)}'"
# 2. Without ZoomOut: also a valid map.
"$DFM" match "$SRC" "$TGT" --k 30 --orient 0 --out "$T/map2.txt" 2> "$T/err2.txt"
check "classic FM map (--orient 0) written" "[ \$? -eq 0 ] && [ \$(wc -l < '$T/map2.txt') -eq $NS ]"

# 2b. --method mwp: the FM map refined by wavelet preservation, better than the FM map alone.
MK=100; [ -n "${DFM_SANITIZER:-}" ] && MK=40
"$DFM" match "$SRC" "$TGT" --method mwp --mwp-k $MK --gt "$F/corres/tr_reg_081.vts" "$F/corres/tr_reg_082.vts" \
  --out "$T/map_mwp.txt" > "$T/out_mwp.txt" 2> "$T/err_mwp.txt"
rc=$?
cat "$T/out_mwp.txt"
check "mwp: exit code 0, one line per source vertex" "[ $rc -eq 0 ] && [ \$(wc -l < '$T/map_mwp.txt') -eq $NS ]"
"$DFM" match "$SRC" "$TGT" --gt "$F/corres/tr_reg_081.vts" "$F/corres/tr_reg_082.vts" --out "$T/map_fm.txt" > "$T/out_fm.txt" 2>&1
e_mwp=$(sed -n 's/^mean geodesic error x100: \([0-9.]*\).*/\1/p' "$T/out_mwp.txt")
e_fm=$(sed -n 's/^mean geodesic error x100: \([0-9.]*\).*/\1/p' "$T/out_fm.txt")
check "mwp error (< 8, got '$e_mwp') below the FM map's ('$e_fm')" \
  "[ -n '$e_mwp' ] && [ -n '$e_fm' ] && awk -v a='$e_mwp' -v b='$e_fm' 'BEGIN {exit !(a < 8 && a < b)}'"

# 3. With the shipped model: exactly the map dfm eval writes for the pair, also from an OBJ copy
#    of the source (same vertices, other format), and the identity for a mesh matched to itself.
CKPT=${DFM_SOURCE_DIR:-.}/checkpoints/faust_r_unsupervised.safetensors
printf 'tr_reg_081 tr_reg_082\n' > "$T/pairs.txt"
"$DFM" eval "$CKPT" --data "$F" --pairs "$T/pairs.txt" --out "$T/ev" > "$T/ev.log" 2>&1
check "dfm eval on the pair" "[ \$? -eq 0 ] && [ -s '$T/ev/tr_reg_081__tr_reg_082.map' ]"
"$DFM" match "$SRC" "$TGT" --model "$CKPT" --gt "$F/corres/tr_reg_081.vts" "$F/corres/tr_reg_082.vts" \
  --out "$T/model.map" > "$T/model.out" 2> "$T/model.err"
check "dfm match --model exit code 0" "[ \$? -eq 0 ]"
check "dfm match --model: the bytes of dfm eval's map" "cmp '$T/model.map' '$T/ev/tr_reg_081__tr_reg_082.map'"
merr=$(sed -n 's/^mean geodesic error x100: \([0-9.]*\).*/\1/p' "$T/model.out")
check "learned map error < 4 x100 (got '$merr')" "[ -n '$merr' ] && awk -v e='$merr' 'BEGIN {exit !(e > 0.3 && e < 4)}'"
awk 'NR == 2 {nv = $1} NR > 2 && NR <= 2 + nv {print "v", $1, $2, $3} NR > 2 + nv {print "f", $2 + 1, $3 + 1, $4 + 1}' \
  "$SRC" > "$T/src.obj"
"$DFM" match "$T/src.obj" "$TGT" --model "$CKPT" --out "$T/model_obj.map" 2> "$T/obj.err"
check "an OBJ copy of the source gives the same map" "cmp '$T/model.map' '$T/model_obj.map'"
"$DFM" match "$TGT" "$TGT" --model "$CKPT" --out "$T/self.map" 2> /dev/null
check "a mesh matched to itself (--model): the identity" "awk '\$1 != NR - 1 {bad = 1} END {exit bad}' '$T/self.map'"

# 4. Bad input: each must fail (non-zero) with a message naming the problem.
bad() {  # name, expected message fragment, args...
  local name=$1 frag=$2; shift 2
  "$DFM" match "$@" > "$T/b.out" 2> "$T/b.err"
  local rc=$?
  if [ $rc -ne 0 ] && grep -q -- "$frag" "$T/b.err"; then echo "ok   bad input: $name"
  else echo "FAIL bad input: $name (rc=$rc)"; cat "$T/b.err"; fail=1; fi
}
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n' > "$T/tiny.off"
printf 'not a mesh\n' > "$T/junk.off"
bad "missing source file" "nonexistent" "$T/nonexistent.off" "$TGT" --out "$T/x.txt"
bad "not a mesh" "junk.off" "$T/junk.off" "$TGT" --out "$T/x.txt"
bad "mesh too small for k" "vertices" "$T/tiny.off" "$TGT" --out "$T/x.txt"
bad "no --out" "--out MAP is required" "$SRC" "$TGT"
bad "one mesh only" "need SRC and TGT" "$SRC" --out "$T/x.txt"
bad "bad --zoomout" "--zoomout" "$SRC" "$TGT" --zoomout 80:35 --out "$T/x.txt"
bad "bad --zoomout format" "K0:K1" "$SRC" "$TGT" --zoomout 35 --out "$T/x.txt"
bad "bad --k" "--k needs an integer" "$SRC" "$TGT" --k abc --out "$T/x.txt"
bad "k disagrees with zoomout" "disagree" "$SRC" "$TGT" --k 30 --zoomout 35:60 --out "$T/x.txt"
bad "unknown option" "unknown option" "$SRC" "$TGT" --frobnicate --out "$T/x.txt"
bad "unknown method" "--method needs fm or mwp" "$SRC" "$TGT" --method icp --out "$T/x.txt"
bad "mwp with zoomout" "not combined with --zoomout" "$SRC" "$TGT" --method mwp --zoomout 35:60 --out "$T/x.txt"
bad "bad --mwp-scales" "--mwp-scales needs" "$SRC" "$TGT" --method mwp --mwp-scales 0 --out "$T/x.txt"
bad "unwritable output" "cannot write the output" "$SRC" "$TGT" --out /nonexistent_dir_dfm/map.txt
printf '1\n99999\n' > "$T/wrong.vts"
bad "ground truth naming missing vertices" "99999" "$SRC" "$TGT" --k 20 --gt "$F/corres/tr_reg_081.vts" "$T/wrong.vts" --out "$T/x.txt"
bad "ground truth not a .vts" "not an integer" "$SRC" "$TGT" --k 20 --gt "$T/junk.off" "$F/corres/tr_reg_082.vts" --out "$T/x.txt"
check "no output from failed runs" "[ ! -e '$T/x.txt' ]"

# 4. The operator cache: the classic run above (--k 30) stored both eigenbases; the same match
# again loads them and writes the same map, and so does --no-cache (nothing read or written).
"$DFM" match "$SRC" "$TGT" --k 30 --orient 0 -v --out "$T/map3.txt" 2> "$T/err3.txt"
check "second run: both eigenbases loaded from the cache" \
  "grep -q 'operators loaded from cache; loaded from cache' '$T/err3.txt'"
check "cached run: the same map" "cmp -s '$T/map2.txt' '$T/map3.txt'"
n_before=$(ls "$T/cache" | wc -l)
"$DFM" match "$SRC" "$TGT" --k 30 --orient 0 --no-cache -v --out "$T/map4.txt" 2> "$T/err4.txt"
check "--no-cache: built, the same map, nothing stored" \
  "grep -q 'operators built; built' '$T/err4.txt' && cmp -s '$T/map2.txt' '$T/map4.txt' && [ \$(ls '$T/cache' | wc -l) -eq $n_before ]"
# dfm precompute fills the cache that dfm match reads (same normalisation, same K).
"$DFM" precompute "$SRC" --k 24 --cache "$T/cache2" > /dev/null
"$DFM" match "$SRC" "$TGT" --k 24 --cache "$T/cache2" -v --out "$T/map5.txt" 2> "$T/err5.txt"
check "after dfm precompute --k 24: the source loaded from the cache" \
  "grep -q 'operators loaded from cache; built, cached' '$T/err5.txt'"
# The same mesh on both sides (same file, or a copy): prepared once, the map of a full build.
cp "$SRC" "$T/copy.off"
"$DFM" match "$SRC" "$T/copy.off" --k 24 --no-cache -v --out "$T/map6.txt" 2> "$T/err6.txt"
"$DFM" match "$SRC" "$SRC" --k 24 --no-cache -v --out "$T/map7.txt" 2> "$T/err7.txt"
check "SRC = TGT: prepared once" "grep -q 'target = source, prepared once' '$T/err6.txt' && grep -q 'target = source, prepared once' '$T/err7.txt'"
check "SRC = TGT: the same map either way" "cmp -s '$T/map6.txt' '$T/map7.txt'"
check "SRC = TGT: (nearly) the identity map" "[ \$(awk '\$1 == NR - 1' '$T/map6.txt' | wc -l) -gt $((NS * 9 / 10)) ]"
bad "empty --cache" "--cache needs a directory" "$SRC" "$TGT" --cache "" --out "$T/x.txt"
exit $fail
