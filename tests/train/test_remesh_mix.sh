#!/usr/bin/env bash
# tools/make_remesh_mix.sh on 4 real FAUST_r training shapes (N_TRAIN=3): the lists hold what its
# header says (3 shapes x 3 versions + the validation shape in 2 versions in train.txt, those 2 in
# val.txt, no decimated copy of the validation shape anywhere), every link resolves, every copy
# has its ground truth with the template's line count, dfm train accepts the set (validation
# shapes taken out of training), a second run writes the same lists and files, and EXTRA adds
# copies of the training shapes only.
# Skipped without the data, a failure under CI=true. About 5 s of CPU.
set -uo pipefail
DFM_BIN=${DFM_BIN:?DFM_BIN must point to the dfm program}
SRC_DIR=${DFM_SOURCE_DIR:-.}
data=${DFM_DATA:-${DFM_DATA_DEFAULT:-../shared/data}}
if [ ! -f "$data/FAUST_r/train.txt" ]; then
  if [ "${CI:-}" = "true" ]; then echo "FAUST_r data missing under '$data' (set DFM_DATA); CI=true: failing"; exit 1; fi
  echo "SKIPPED: FAUST_r data missing under '$data' (set DFM_DATA)"; exit 77
fi
tmp=$(mktemp -d "${TMPDIR:-/tmp}/dfm_test_remesh_mix.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
export DFM_CACHE="$tmp/cache" DFM_BIN
fails=0
check() {  # description, command...
  local what=$1; shift
  if "$@"; then echo "ok: $what"; else echo "FAIL: $what"; fails=$((fails+1)); fi
}
# A 4-shape source dataset: tr_reg_000-003 of FAUST_r.
src=$tmp/src; mkdir -p "$src/off" "$src/corres"
for i in 000 001 002 003; do
  ln -s "$(cd "$data/FAUST_r" && pwd)/off/tr_reg_$i.off" "$src/off/"
  ln -s "$(cd "$data/FAUST_r" && pwd)/corres/tr_reg_$i.vts" "$src/corres/"
  echo "tr_reg_$i" >> "$src/train.txt"
done
echo tr_reg_003 > "$src/test.txt"
out=$tmp/mix
N_TRAIN=3 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$out" > "$tmp/log" 2>&1
check "make_remesh_mix exits 0" [ $? -eq 0 ] || cat "$tmp/log"
check "it reports 9 training and 2 validation shapes" grep -q "9 training shapes, 2 validation shapes" "$tmp/log"
printf '%s\n' tr_reg_000 aniso_tr_reg_000 dec_tr_reg_000 tr_reg_001 aniso_tr_reg_001 dec_tr_reg_001 \
  tr_reg_002 aniso_tr_reg_002 dec_tr_reg_002 tr_reg_003 aniso_tr_reg_003 > "$tmp/want_train"
printf '%s\n' tr_reg_003 aniso_tr_reg_003 > "$tmp/want_val"
check "train.txt: 3 shapes x 3 versions, then the validation shapes" cmp -s "$tmp/want_train" "$out/train.txt"
check "val.txt: the held-out shape, original and anisotropic" cmp -s "$tmp/want_val" "$out/val.txt"
check "no decimated copy of the validation shape is listed" bash -c "! grep -q dec_tr_reg_003 '$out/train.txt' '$out/val.txt'"
bad=0
while read -r n; do
  [ -r "$out/off/$n.off" ] && [ -r "$out/corres/$n.vts" ] || { echo "missing: $n"; bad=1; continue; }
  base=tr_reg_${n##*tr_reg_}  # the source shape of a copy
  [ "$(wc -l < "$out/corres/$n.vts")" -eq "$(wc -l < "$src/corres/$base.vts")" ] ||
    { echo "ground truth length differs: $n"; bad=1; }
done < <(cat "$out/train.txt" "$out/test.txt")
check "every listed shape has a mesh and a ground truth of the template's length" [ $bad -eq 0 ]
nv_a=$(sed -n 2p "$out/off/aniso_tr_reg_000.off" | awk '{print $1}')
nv_d=$(sed -n 2p "$out/off/dec_tr_reg_000.off" | awk '{print $1}')
check "the copies are other triangulations (aniso $nv_a, decimate $nv_d vertices)" \
  [ "$nv_a" -ge 4600 ] && [ "$nv_a" -le 6400 ] && [ "$nv_d" -ge 2000 ] && [ "$nv_d" -le 3000 ]
cat > "$tmp/cfg.yaml" <<CFG
data:
  dir: $out
  val_list: val.txt
model:
  width: 8
  n_blocks: 1
  mlp_hidden: 8
  out_features: 8
  k_eig: 16
  input: wks
  n_descr: 8
fmap:
  k: 8
train:
  steps: 2
  log_every: 1
  checkpoint_every: 0
  threads: 1
  out_dir: $tmp/run
eval:
  every: 2
CFG
"$DFM_BIN" train "$tmp/cfg.yaml" > "$tmp/train.log" 2>&1
check "dfm train runs on it with its validation list" [ $? -eq 0 ] || tail -20 "$tmp/train.log"
check "9 training shapes, 2 validation shapes (taken out of train.txt)" \
  grep -q "9 training shapes, 2 validation shapes" "$tmp/train.log"
cp "$out/train.txt" "$tmp/train1"; md5sum "$out"/generated/*/off/*.off | awk '{print $1}' > "$tmp/md5_1"
rm -rf "$out"
N_TRAIN=3 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$out" > "$tmp/log2" 2>&1
md5sum "$out"/generated/*/off/*.off | awk '{print $1}' > "$tmp/md5_2"
check "a second run writes the same lists and meshes" cmp -s "$tmp/md5_1" "$tmp/md5_2"
check "... and the same train.txt" cmp -s "$tmp/train1" "$out/train.txt"
printf '%s\n' tr_reg_000 tr_reg_001 tr_reg_002 tr_reg_003 aniso_tr_reg_003 > "$tmp/want_train_orig"
check "train_orig.txt: the training originals, then the validation shapes" cmp -s "$tmp/want_train_orig" "$out/train_orig.txt"
# VAL names the validation shapes (e.g. one per species): here tr_reg_001, from the middle.
rm -rf "$tmp/mixv"
VAL="tr_reg_001" bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$tmp/mixv" > "$tmp/logv" 2>&1
check "VAL: exits 0 with 9 training and 2 validation shapes" grep -q "9 training shapes, 2 validation shapes" "$tmp/logv"
printf '%s\n' tr_reg_000 aniso_tr_reg_000 dec_tr_reg_000 tr_reg_002 aniso_tr_reg_002 dec_tr_reg_002 \
  tr_reg_003 aniso_tr_reg_003 dec_tr_reg_003 tr_reg_001 aniso_tr_reg_001 > "$tmp/want_trainv"
check "VAL: train.txt holds the other shapes in 3 versions, then the named one" cmp -s "$tmp/want_trainv" "$tmp/mixv/train.txt"
printf '%s\n' tr_reg_001 aniso_tr_reg_001 > "$tmp/want_valv"
check "VAL: val.txt is the named shape, original and anisotropic" cmp -s "$tmp/want_valv" "$tmp/mixv/val.txt"
VAL="tr_reg_042" bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$tmp/mixw" > "$tmp/logw" 2>&1
check "VAL: a name not in train.txt is a clear error" [ $? -ne 0 ] && grep -q "VAL shape 'tr_reg_042' is not in" "$tmp/logw"
VAL="tr_reg_001" N_TRAIN=2 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$tmp/mixw" > "$tmp/logw2" 2>&1
check "VAL with N_TRAIN is refused" [ $? -ne 0 ] && grep -q "give one" "$tmp/logw2"
# EXTRA: more copies of the training shapes only (a second aniso draw, a noisy copy).
EXTRA="aniso:12:aniso2_ noise:11:noise_" N_TRAIN=3 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$tmp/mixe" > "$tmp/loge" 2>&1
check "EXTRA: exits 0 with 15 training and 2 validation shapes" grep -q "15 training shapes, 2 validation shapes" "$tmp/loge" || cat "$tmp/loge"
for i in 000 001 002; do printf '%s\n' tr_reg_$i aniso_tr_reg_$i dec_tr_reg_$i aniso2_tr_reg_$i noise_tr_reg_$i; done > "$tmp/want_traine"
printf '%s\n' tr_reg_003 aniso_tr_reg_003 >> "$tmp/want_traine"
check "EXTRA: train.txt holds 5 versions of each training shape, then the validation shapes" cmp -s "$tmp/want_traine" "$tmp/mixe/train.txt"
check "EXTRA: val.txt is unchanged" cmp -s "$tmp/want_val" "$tmp/mixe/val.txt"
check "EXTRA: the validation shape gets no extra copy" bash -c "! grep -q -e aniso2_tr_reg_003 -e noise_tr_reg_003 '$tmp/mixe/train.txt'"
check "EXTRA: the seed-12 remeshing is another triangulation than the seed-11 one" \
  bash -c "! cmp -s '$tmp/mixe/off/aniso_tr_reg_000.off' '$tmp/mixe/off/aniso2_tr_reg_000.off'"
check "EXTRA: the base copies are those without EXTRA" cmp -s "$out/off/aniso_tr_reg_000.off" "$tmp/mixe/off/aniso_tr_reg_000.off"
nv_n=$(sed -n 2p "$tmp/mixe/off/noise_tr_reg_000.off" | awk '{print $1}')
nv_o=$(sed -n 2p "$src/off/tr_reg_000.off" | awk '{print $1}')
check "EXTRA: the noisy copy keeps the vertex count ($nv_n)" [ "$nv_n" = "$nv_o" ]
bad=0
while read -r n; do [ -r "$tmp/mixe/off/$n.off" ] && [ -r "$tmp/mixe/corres/$n.vts" ] || { echo "missing: $n"; bad=1; }; done < "$tmp/mixe/train.txt"
check "EXTRA: every listed shape resolves" [ $bad -eq 0 ]
EXTRA="blur:12:b_" N_TRAIN=3 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$tmp/mixf" > "$tmp/logf" 2>&1
check "EXTRA: an unknown variant is a clear error" [ $? -ne 0 ] && grep -q "EXTRA entry 'blur:12:b_'" "$tmp/logf"
EXTRA="aniso:x:a_" N_TRAIN=3 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$tmp/mixf" > "$tmp/logf2" 2>&1
check "EXTRA: a bad seed is a clear error" [ $? -ne 0 ] && grep -q "is not VARIANT:SEED:PREFIX" "$tmp/logf2"
EXTRA="aniso:12:dec_" N_TRAIN=3 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$tmp/mixf" > "$tmp/logf3" 2>&1
check "EXTRA: a prefix that would overwrite the base copies is refused" [ $? -ne 0 ] && grep -q "prefix 'dec_' is already used" "$tmp/logf3"
EXTRA="aniso:12:a2_ noise:12:a2_" N_TRAIN=3 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$src" "$tmp/mixf" > "$tmp/logf4" 2>&1
check "EXTRA: two copies under one prefix are refused" [ $? -ne 0 ] && grep -q "prefix 'a2_' is already used" "$tmp/logf4"
N_TRAIN=3 bash "$SRC_DIR/tools/make_remesh_mix.sh" "$tmp/nonexistent" "$tmp/x" > "$tmp/log3" 2>&1
check "a missing source is a clear error" [ $? -ne 0 ] && grep -q "nonexistent/train.txt not found" "$tmp/log3"
[ $fails -eq 0 ] && echo "all checks passed" || echo "$fails check(s) failed"
exit $((fails > 0))
