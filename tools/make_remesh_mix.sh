#!/usr/bin/env bash
# tools/make_remesh_mix.sh [SRC] [OUT]: a training dataset with other triangulations of the
# training shapes, for remeshing augmentation (README "Robustness to the mesh").
#
# The WTFM and SURFMNet models trained on FAUST_r alone see one triangulation (FAUST_r's
# remeshing) and lose 0.5 (SURFMNet) to 5.6 (WTFM) on the anisotropic test set. This script writes
# `dfm perturb` copies of every shape of SRC/train.txt (aniso and decimate variants, seed 11:
# other draws than the seed-1 test sets) and a dataset OUT that holds, as symlinks,
#   off/NAME.off          the original shapes          corres/NAME.vts
#   off/aniso_NAME.off    anisotropically remeshed      corres/aniso_NAME.vts
#   off/dec_NAME.off      decimated to 2-3k vertices    corres/dec_NAME.vts
# with the lists
#   train.txt   the first N_TRAIN shapes of SRC/train.txt in all three versions (default 70),
#               then the validation shapes
#   val.txt     the remaining shapes of SRC/train.txt, original and anisotropic: dfm train
#               takes them out of train.txt (data.val_list), and no other version of them
#               is in train.txt
#   test.txt    SRC/test.txt (the originals), so `dfm eval --test` on OUT is the clean test set.
#   train_orig.txt  the training shapes without their copies, then the validation shapes as in
#               val.txt: a model trained without augmentation is chosen on the same validation
#               pairs (data.train_list: train_orig.txt, data.val_list: val.txt).
# VAL="NAME ...": the validation shapes by name instead of the last ones (e.g. one per species of
# SMAL_r); every other shape of SRC/train.txt is a training shape. Not together with N_TRAIN.
# The ground truth is carried through by dfm perturb, so validation pairs mixing an original
# and a remeshed shape are scored exactly. The generated data stays out of the repository
# (derived from the licensed data): only this script and its seed are committed.
# EXTRA="VARIANT:SEED:PREFIX ...": more copies of every training shape (never of a validation
# shape), e.g. EXTRA="aniso:12:aniso2_ noise:11:noise_" adds a second anisotropic remeshing (other
# draws: dense side, vertex count) and a noisy copy as off/aniso2_NAME.off, off/noise_NAME.off.
# DFM_BIN: the dfm program to use (default: build it in BUILD, default build/release).
set -euo pipefail
src=${1:-${DFM_DATA:-../shared/data}/FAUST_r}
out=${2:-runs/augdata/faust_r_remesh_mix}
build=${BUILD:-build/release}
seed=${SEED:-11}
val_names=${VAL:-}
if [ -n "$val_names" ] && [ -n "${N_TRAIN:-}" ]; then
  echo "make_remesh_mix: VAL and N_TRAIN both choose the validation shapes; give one" >&2; exit 1
fi
n_train=${N_TRAIN:-70}
[ -f "$src/train.txt" ] || { echo "make_remesh_mix: $src/train.txt not found (SRC: a dataset directory)" >&2; exit 1; }
for v in $val_names; do
  grep -qx "$v" "$src/train.txt" || { echo "make_remesh_mix: VAL shape '$v' is not in $src/train.txt" >&2; exit 1; }
done
if [ -n "${DFM_BIN:-}" ]; then dfm=$DFM_BIN; else cmake --build "$build" --target dfm -j2 >/dev/null; dfm=$build/dfm; fi
src=$(cd "$src" && pwd)
mkdir -p "$out"
out=$(cd "$out" && pwd)
gen=$out/generated
if [ ! -f "$gen/aniso/test.txt" ] || [ ! -f "$gen/decimate/test.txt" ]; then
  "$dfm" perturb "$src" --out "$gen" --list train.txt --variants aniso,decimate --seed "$seed"
fi
# EXTRA, parsed once: copy k comes from $out/generated_s<seed>/<variant> under prefix k.
extra_dirs=(); extra_prefixes=()
used_prefixes=" aniso_ dec_ "
for e in ${EXTRA:-}; do
  IFS=: read -r ev es ep <<< "$e"
  case "$ev" in aniso|decimate|noise|shuffle) ;; *) echo "make_remesh_mix: EXTRA entry '$e': the variant must be aniso, decimate, noise or shuffle (VARIANT:SEED:PREFIX)" >&2; exit 1;; esac
  [[ "$es" =~ ^[0-9]+$ ]] && [ -n "$ep" ] || { echo "make_remesh_mix: EXTRA entry '$e' is not VARIANT:SEED:PREFIX (e.g. aniso:12:aniso2_)" >&2; exit 1; }
  [[ "$used_prefixes" != *" $ep "* ]] || { echo "make_remesh_mix: EXTRA entry '$e': prefix '$ep' is already used (aniso_ and dec_ are the base copies'); give each copy its own" >&2; exit 1; }
  used_prefixes+="$ep "
  if [ ! -f "$out/generated_s$es/$ev/test.txt" ]; then
    "$dfm" perturb "$src" --out "$out/generated_s$es" --list train.txt --variants "$ev" --seed "$es"
  fi
  extra_dirs+=("$out/generated_s$es/$ev"); extra_prefixes+=("$ep")
done
mkdir -p "$out/off" "$out/corres"
link() {  # from-dir name prefix
  ln -sfn "$1/off/$2.off" "$out/off/$3$2.off"
  ln -sfn "$1/corres/$2.vts" "$out/corres/$3$2.vts"
}
mapfile -t names < <(grep -v '^[[:space:]]*$' "$src/train.txt")
is_val() {  # index name: the shape is a validation shape
  if [ -n "$val_names" ]; then [[ " $val_names " == *" $2 "* ]]; else [ "$1" -ge "$n_train" ]; fi
}
: > "$out/train.txt.tmp"
: > "$out/val.txt.tmp"
: > "$out/train_orig.txt.tmp"
for i in "${!names[@]}"; do
  n=${names[$i]}
  link "$src" "$n" ""
  link "$gen/aniso" "$n" aniso_
  link "$gen/decimate" "$n" dec_
  if is_val "$i" "$n"; then
    printf '%s\n' "$n" >> "$out/val.txt.tmp"
  else
    printf '%s\naniso_%s\ndec_%s\n' "$n" "$n" "$n" >> "$out/train.txt.tmp"
    for k in "${!extra_dirs[@]}"; do
      link "${extra_dirs[$k]}" "$n" "${extra_prefixes[$k]}"
      printf '%s%s\n' "${extra_prefixes[$k]}" "$n" >> "$out/train.txt.tmp"
    done
    printf '%s\n' "$n" >> "$out/train_orig.txt.tmp"
  fi
done
# The validation list: originals first, then their anisotropic versions.
sed 's/^/aniso_/' "$out/val.txt.tmp" > "$out/val_aniso.tmp"
cat "$out/val_aniso.tmp" >> "$out/val.txt.tmp"
cat "$out/val.txt.tmp" >> "$out/train.txt.tmp"
cat "$out/val.txt.tmp" >> "$out/train_orig.txt.tmp"
rm -f "$out/val_aniso.tmp"
while read -r n; do [ -n "$n" ] && link "$src" "$n" ""; done < "$src/test.txt"
cp "$src/test.txt" "$out/test.txt.tmp"
for f in train val test train_orig; do mv "$out/$f.txt.tmp" "$out/$f.txt"; done
n_val=$(wc -l < "$out/val.txt")
echo "make_remesh_mix: $out: $(( $(wc -l < "$out/train.txt") - n_val )) training shapes, $n_val validation shapes"
