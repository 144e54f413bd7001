#!/usr/bin/env bash
# Bad input to dfm train / eval / precompute / match ends with a clear message and a non-zero
# exit, and leaves earlier outputs alone: missing or malformed config, unknown keys (file:line),
# bad --set, a missing or empty dataset directory, a malformed mesh, a pair naming an unknown shape, a corrupt checkpoint; and the
# defects of issue 11 (hostile input): FIFOs, partial outputs, lying status lines, cut messages,
# YAML line numbers, short .vts files, self/repeated pairs, runs overwritten, empty configs,
# --samples and --gt misuse. Under the sanitizers any ASan/LSan/UBSan report is a failure.
set -uo pipefail
DFM=${DFM_BIN:?DFM_BIN must point at the dfm program}
T=$(mktemp -d /tmp/dfm_cli.XXXXXX)
trap 'rm -rf "$T"' EXIT
cd "$T"
export OMP_NUM_THREADS=1 DFM_CACHE="$T/cache"
fails=0
# expect CODE PATTERN CMD...: the command exits with CODE and its stderr matches PATTERN.
expect() {
  local code=$1 pat=$2; shift 2
  timeout 120 "$@" > "$T/out" 2> "$T/err"; local got=$?
  if [ "$got" -ne "$code" ] || ! grep -qE -- "$pat" "$T/err" || grep -q "Sanitizer" "$T/err"; then
    echo "FAIL: $* -> exit $got (want $code), stderr:"; cat "$T/err"; fails=$((fails+1))
  else
    echo "ok: $(head -c 200 "$T/err" | head -1)"
  fi
}
"$DFM" demo-data "$T/data" --shapes 4 --train 3 > /dev/null || exit 1
cat > "$T/cfg.yaml" <<CFG
data:
  dir: $T/data
model:
  width: 8
  n_blocks: 1
  mlp_hidden: 8
  out_features: 8
  k_eig: 16
fmap:
  k: 8
loss:
  type: supervised
train:
  steps: 2
  checkpoint_every: 0
  out_dir: $T/run
CFG
"$DFM" train "$T/cfg.yaml" > "$T/train.log" 2>&1 || { cat "$T/train.log"; exit 1; }
[ -f "$T/run/final.safetensors" ] || { echo "no checkpoint"; exit 1; }

expect 1 "cannot open" "$DFM" train "$T/nope.yaml"
printf 'model:\n  width: 8\n  widht: 3\n' > "$T/bad1.yaml"
expect 1 "bad1.yaml:3: unknown key 'widht' in section 'model'" "$DFM" train "$T/bad1.yaml"
printf 'fmap:\n  mask: sideways\n' > "$T/bad2.yaml"
expect 1 "bad2.yaml:2: fmap.mask = 'sideways': expected one of laplacian, resolvent" "$DFM" train "$T/bad2.yaml"
printf 'model: [1, 2\n' > "$T/bad3.yaml"
expect 1 "bad3.yaml" "$DFM" train "$T/bad3.yaml"
expect 1 "unknown key 'lrr'" "$DFM" train "$T/cfg.yaml" --set optim.lrr=1
expect 1 "optim.lr = '-1'" "$DFM" train "$T/cfg.yaml" --set optim.lr=-1
expect 2 "usage" "$DFM" train

# A missing, empty or wrong dataset directory: the message says what dfm expects there, where
# the datasets come from (README "Data") and how to point dfm at one.
help='dfm expects <dir>/off/<name>\.off .*corres/<name>\.vts \(1-based.*README\.md, section "Data".*--set data\.dir=DIR.*--data DIR'
expect 1 "dataset '$T/nowhere' \(data\.dir\): .*\. $help" "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r_nowhere" --set data.dir="$T/nowhere"
mkdir -p "$T/empty"
expect 1 "dataset '$T/empty': no \.off, \.obj or \.ply meshes in $T/empty\. $help" \
  "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r_empty" --set data.dir="$T/empty"
expect 1 "dataset '$T/cfg\.yaml': is a file, not a directory\. $help" "$DFM" eval "$T/run/final.safetensors" --data "$T/cfg.yaml"
expect 1 "dataset '$T/nowhere': no such directory\. $help" "$DFM" eval "$T/run/final.safetensors" --data "$T/nowhere"
# A checkpoint whose training data is gone (a shipped checkpoint on another machine).
cp -r "$T/data" "$T/data_gone"
"$DFM" train "$T/cfg.yaml" --set data.dir="$T/data_gone" --set train.out_dir="$T/run_gone" > /dev/null 2>&1 ||
  { echo "FAIL: training on a copy of the data"; fails=$((fails+1)); }
rm -rf "$T/data_gone"
expect 1 "dataset '$T/data_gone': no such directory\. $help.*the dataset this checkpoint was trained on; pass --data DIR" \
  "$DFM" eval "$T/run_gone/final.safetensors" --test

# A malformed mesh in the training list: the error names it, earlier outputs survive.
cp -r "$T/data" "$T/data2"
printf 'OFF\n3 1 0\n0 0 0\n1 0 nan\n0 1 0\n3 0 1 2\n' > "$T/data2/off/demo_01.off"
sum_before=$(md5sum "$T/run/final.safetensors" "$T/run/config.yaml" | md5sum)
expect 1 "demo_01.off" "$DFM" train "$T/cfg.yaml" --set data.dir="$T/data2" --overwrite
sum_after=$(md5sum "$T/run/final.safetensors" "$T/run/config.yaml" | md5sum)
[ "$sum_before" = "$sum_after" ] || { echo "FAIL: a failed run changed earlier outputs"; fails=$((fails+1)); }
# Supervised training without ground truth.
rm "$T/data2/corres/demo_00.vts"
cp "$T/data/off/demo_01.off" "$T/data2/off/demo_01.off"
expect 1 "ground truth" "$DFM" train "$T/cfg.yaml" --set data.dir="$T/data2" --overwrite

# Eval: a pair naming an unknown shape, a corrupt checkpoint, bad arguments.
printf 'demo_00 demo_03\ndemo_00 tr_reg_042\n' > "$T/pairs.txt"
expect 1 "pairs.txt:2: unknown shape 'tr_reg_042'" "$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt"
cp "$T/run/final.safetensors" "$T/bad.safetensors"
printf '\x55' | dd of="$T/bad.safetensors" bs=1 seek=$(( $(stat -c %s "$T/bad.safetensors") - 10 )) conv=notrunc 2>/dev/null
expect 1 "checksum mismatch" "$DFM" eval "$T/bad.safetensors" --test
head -c 100 "$T/run/final.safetensors" > "$T/trunc.safetensors"
expect 1 "trunc.safetensors" "$DFM" eval "$T/trunc.safetensors" --test
expect 1 "cannot open" "$DFM" eval "$T/none.safetensors"
expect 2 "K0:K1" "$DFM" eval "$T/run/final.safetensors" --zoomout 9
expect 2 "usage" "$DFM" eval
# And a good evaluation with outputs.
"$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt" > /dev/null 2>&1 && { echo "FAIL: accepted"; fails=$((fails+1)); }
printf 'demo_00 demo_03\n' > "$T/pairs.txt"
if "$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt" --out "$T/ev" > "$T/ev.log" 2>&1; then
  for f in demo_00__demo_03.map demo_00__demo_03.src.ply demo_00__demo_03.tgt.ply errors.csv pck.csv pck.png; do
    [ -s "$T/ev/$f" ] || { echo "FAIL: eval output $f missing"; fails=$((fails+1)); }
  done
  nv=$(sed -n 2p "$T/data/off/demo_00.off" | cut -d' ' -f1)
  [ "$(wc -l < "$T/ev/demo_00__demo_03.map")" -eq "$nv" ] || { echo "FAIL: map length"; fails=$((fails+1)); }
else
  cat "$T/ev.log"; fails=$((fails+1))
fi
# ---------------------------------------------------------------- issue 11: hostile input
# check DESCRIPTION CMD...: a shell condition.
check() { local what=$1; shift; if "$@"; then echo "ok: $what"; else echo "FAIL: $what"; fails=$((fails+1)); fi; }
lacks() { ! grep -q -- "$1" "$2"; }  # lacks PATTERN FILE
fast=(--set model.k_eig=16)
# 8. FIFOs where files belong: refused at once (timeout 120 in expect turns a hang into exit 124).
mkfifo "$T/f.off" "$T/f.yaml" "$T/f.txt" "$T/f.safetensors" "$T/f.vts"
expect 1 "f.off: is a FIFO" "$DFM" precompute "$T/f.off" --no-cache
expect 1 "f.yaml: is a FIFO" "$DFM" train "$T/f.yaml"
expect 1 "f.txt: is a FIFO" "$DFM" eval "$T/run/final.safetensors" --pairs "$T/f.txt"
expect 1 "f.safetensors: is a FIFO" "$DFM" eval "$T/f.safetensors"
A="$T/data/off/demo_00.off"; B="$T/data/off/demo_01.off"
expect 1 "f.off: is a FIFO" "$DFM" match "$T/f.off" "$B" --k 8 --out "$T/m.map"
expect 1 "f.vts: is a FIFO" "$DFM" match "$A" "$B" --k 8 --gt "$T/f.vts" "$T/data/corres/demo_01.vts" --out "$T/m.map"
cp -r "$T/data" "$T/data_fifo"; rm "$T/data_fifo/corres/demo_03.vts"; mkfifo "$T/data_fifo/corres/demo_03.vts"
expect 1 "demo_03.vts: is a FIFO" "$DFM" eval "$T/run/final.safetensors" --data "$T/data_fifo" --pairs "$T/pairs.txt"
# 2. A .vts shorter than its partner: one rule everywhere, an error naming both files.
cp -r "$T/data" "$T/data_short"; head -100 "$T/data/corres/demo_03.vts" > "$T/data_short/corres/demo_03.vts"
expect 1 "demo_03.vts has 100 ids but .*demo_00.vts has 1000" \
  "$DFM" eval "$T/run/final.safetensors" --data "$T/data_short" --pairs "$T/pairs.txt"
# 3 + 4. eval: a write that fails late (a directory where the map belongs) leaks nothing and
# writes nothing; the same for errors.csv; a missing parent is created only with the outputs.
mkdir -p "$T/ev_block/demo_00__demo_03.map"
expect 1 "demo_00__demo_03.map': a directory is in the way" \
  "$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt" --out "$T/ev_block"
check "eval: nothing written beside the blocking directory" [ "$(ls "$T/ev_block")" = "demo_00__demo_03.map" ]
mkdir -p "$T/ev_block2/errors.csv"
expect 1 "errors.csv': a directory is in the way" \
  "$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt" --out "$T/ev_block2"
check "eval: no map written when errors.csv cannot be" [ "$(ls "$T/ev_block2")" = "errors.csv" ]
check "eval: no staging directory left" [ -z "$(ls -d "$T"/ev_block*.tmp.* 2>/dev/null)" ]
printf 'demo_00 demo_03\ndemo_00 nope\n' > "$T/pairs_bad.txt"
expect 1 "unknown shape 'nope'" "$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs_bad.txt" --out "$T/new/eval"
check "eval: a failed eval creates no directory" [ ! -e "$T/new" ]
# 4. precompute: both files of a mesh or neither; no directory for meshes that fail.
mkdir -p "$T/po/demo_00.evecs.npy"
expect 1 "demo_00.evecs.npy': a directory is in the way" "$DFM" precompute "$A" --k 8 --no-cache --out "$T/po"
check "precompute: no evals.txt without its evecs.npy" [ ! -e "$T/po/demo_00.evals.txt" ]
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 nan\n3 0 1 2\n' > "$T/nan.off"
expect 1 "nan.off" "$DFM" precompute "$T/nan.off" --k 8 --no-cache --out "$T/po_new/sub"
check "precompute: no directory for a mesh that fails" [ ! -e "$T/po_new" ]
# 4. train: a missing data dir or a bad --resume checkpoint leaves no run directory (the
# checkpoint is checked before any data is built); a run that fails after it started is
# marked INCOMPLETE.
expect 1 "dataset '$T/nodata' \(data\.dir\)" "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r_nodata" --set data.dir="$T/nodata"
check "train: no run directory after a missing data dir" [ ! -e "$T/r_nodata" ]
expect 1 "trunc.safetensors" "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/r_bad" --set data.dir=demo \
  --resume "$T/trunc.safetensors"
check "train: no config.yaml or demo_data after a bad --resume" [ ! -e "$T/r_bad" ]
check "train: the bad checkpoint is found before the data is built" lacks "operators\|dataset" "$T/out"
cp -r "$T/run" "$T/run_inc"; rm "$T/run_inc/loss.png"; mkdir "$T/run_inc/loss.png"
expect 1 "run_inc did not finish" "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/run_inc" \
  --resume "$T/run_inc/checkpoint.safetensors" --set train.steps=3
check "train: a failed run is marked INCOMPLETE" grep -q "resume $T/run_inc/checkpoint.safetensors" "$T/run_inc/INCOMPLETE"
# 9. A fresh train into a directory holding a run is refused; --overwrite replaces it.
sum_before=$(md5sum "$T/run/final.safetensors")
expect 1 "already holds a run .*--resume .*--overwrite" "$DFM" train "$T/cfg.yaml"
check "train: the existing run is untouched" [ "$(md5sum "$T/run/final.safetensors")" = "$sum_before" ]
if "$DFM" train "$T/cfg.yaml" --overwrite > "$T/ow.log" 2>&1; then
  check "train --overwrite: a complete run, no INCOMPLETE" [ -s "$T/run/final.safetensors" -a ! -e "$T/run/INCOMPLETE" ]
else cat "$T/ow.log"; fails=$((fails+1)); fi
# 9. An empty or comment-only config is refused.
: > "$T/empty.yaml"; printf '# nothing\n\n' > "$T/comments.yaml"
expect 1 "empty.yaml: the file is empty" "$DFM" train "$T/empty.yaml"
expect 1 "comments.yaml: the file is empty \(only comments" "$DFM" train "$T/comments.yaml"
# 7. YAML syntax errors: 1-based line and column of the offending character.
printf 'model:\n  width: 8\n\twidth: 3\n' > "$T/tab.yaml"
expect 1 "tab.yaml:3:1: YAML syntax error: found a tab" "$DFM" train "$T/tab.yaml"
# 6. A 1,100-byte value: the echo is cut, the reason is kept.
long=$(head -c 1100 /dev/zero | tr '\0' a)
printf 'data:\n  dir: %s\n' "$long" > "$T/long.yaml"
expect 1 "data.dir = 'a+\.\.\.' \(1100 bytes\): expected a string of at most 511 bytes" "$DFM" train "$T/long.yaml"
expect 1 "\(1100 bytes\): expected a string of at most 511 bytes" "$DFM" train "$T/cfg.yaml" --set data.dir="$long"
# 5. The operator cache: a directory in place of the cache file, and an unusable cache directory,
# are reported as "NOT cached" (was "built, cached"; a directory was "truncated (4096 bytes)").
"$DFM" precompute "$A" --k 8 --cache "$T/c1" > /dev/null 2>&1
key=$(ls "$T/c1"); rm "$T/c1/$key"; mkdir "$T/c1/$key"
"$DFM" precompute "$A" --k 8 --cache "$T/c1" > "$T/pc.out" 2> "$T/pc.err"
check "cache: a directory as cache file is 'NOT cached'" grep -q "built, NOT cached" "$T/pc.out"
check "cache: ... and named as a directory" grep -q "is a directory, not a cache file" "$T/pc.err"
check "cache: ... not 'truncated'" lacks "truncated" "$T/pc.err"
touch "$T/cfile"
"$DFM" precompute "$A" --k 8 --cache "$T/cfile/sub" > "$T/pc.out" 2> /dev/null
check "cache: an unusable cache directory is 'NOT cached'" grep -q "built, NOT cached" "$T/pc.out"
# 9. Meshes dfm cannot use, found before any solver runs (no LAPACK messages).
printf 'OFF\n6 2 0\n0 0 0\n1 0 0\n0 1 0\n5 0 0\n6 0 0\n5 1 0\n3 0 1 2\n3 3 4 5\n' > "$T/soup.off"
expect 1 "a triangle soup: 2 of 2 faces" "$DFM" precompute "$T/soup.off" --k 2 --no-cache
check "soup: no LAPACK messages" lacks "DLASCL\|On entry" "$T/err"
printf 'OFF\n4 2 0\n0 0 0\n1e-100 0 0\n0 1e-100 0\n1e-100 1e-100 0\n3 0 1 2\n3 1 3 2\n' > "$T/tiny.off"
expect 1 "too small for double precision" "$DFM" precompute "$T/tiny.off" --k 2 --no-cache
printf 'OFF\n5 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n9 9 9\n3 0 1 2\n3 1 3 2\n' > "$T/unref.off"
expect 1 "1 vertex\(es\) in no face \(first: vertex 4\)" "$DFM" precompute "$T/unref.off" --k 2 --no-cache
# 9. --samples is honoured or explained; --gt with one path is an error.
expect 2 "applies to the ZoomOut iterations" "$DFM" match "$A" "$B" --samples 500 --out "$T/m.map"
expect 2 "--samples 30 is too few for ZoomOut up to K1 = 30" "$DFM" match "$A" "$B" --zoomout 20:30 --samples 30 --out "$T/m.map"
expect 0 "ZoomOut runs on all vertices" "$DFM" match "$A" "$B" --zoomout 20:30 --samples 999999 --out "$T/m.map"
expect 2 "--gt needs two .vts files, SRC_VTS TGT_VTS \(got only '.*demo_00.vts'\)" \
  "$DFM" match "$A" "$B" --gt "$T/data/corres/demo_00.vts" --out "$T/m2.map"
check "--gt with one path writes nothing" [ ! -e "$T/m2.map" -a ! -e "$T/--out" ]
# 9. Self-pairs and repeated pairs: warned about and counted once.
printf 'demo_00 demo_03\ndemo_03 demo_03\ndemo_00 demo_03\n' > "$T/pairs_dup.txt"
expect 0 "pairs_dup.txt:2: 1 self-pair" "$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs_dup.txt"
check "repeated pair warned about" grep -q "pairs_dup.txt:3: 1 repeated pair" "$T/err"
check "evaluated once" grep -q "over 1 pairs" "$T/out"


# dfm match --model: the learned pipeline of dfm eval on any two mesh files gives the bytes eval
# wrote for the pair (here with a cold operator cache: match builds, eval had read nothing).
export DFM_CACHE="$T/cache2"
if "$DFM" match "$T/data/off/demo_00.off" "$T/data/off/demo_03.off" --model "$T/run/final.safetensors" \
    --out "$T/m.map" > "$T/m.log" 2>&1; then
  cmp -s "$T/m.map" "$T/ev/demo_00__demo_03.map" || { echo "FAIL: dfm match --model differs from dfm eval"; fails=$((fails+1)); }
else
  cat "$T/m.log"; fails=$((fails+1))
fi
# The same file twice: one shape (one basis built into an empty cache), the identity map.
"$DFM" match "$T/data/off/demo_01.off" "$T/data/off/demo_01.off" --model "$T/run/final.safetensors" --out "$T/self.map" \
  --cache "$T/cache_self" > /dev/null 2>&1 && awk '$1 != NR - 1 {bad = 1} END {exit bad}' "$T/self.map" \
  || { echo "FAIL: a mesh matched to itself with --model is not the identity"; fails=$((fails+1)); }
[ "$(ls "$T/cache_self" | grep -c '\.ops\.safetensors$')" -eq 1 ] \
  || { echo "FAIL: the same file twice built $(ls "$T/cache_self" | wc -l) bases, not 1"; fails=$((fails+1)); }
M=$T/run/final.safetensors
A=$T/data/off/demo_00.off
B=$T/data/off/demo_03.off
printf 'OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n3 0 1 2\n3 1 3 2\n' > "$T/tiny.off"
expect 1 "tiny' has 4 vertices, too few for model.k_eig = 16" "$DFM" match "$T/tiny.off" "$B" --model "$M" --out "$T/x.map"
expect 1 "nope.off: cannot open" "$DFM" match "$A" "$T/nope.off" --model "$M" --out "$T/x.map"
expect 1 "f.off: is a FIFO" "$DFM" match "$T/f.off" "$B" --model "$M" --out "$T/x.map"
expect 1 "not a mesh file name" "$DFM" match "$A" "$T/cfg.yaml" --model "$M" --out "$T/x.map"
expect 1 "none.safetensors" "$DFM" match "$A" "$B" --model "$T/none.safetensors" --out "$T/x.map"
expect 1 "trunc.safetensors" "$DFM" match "$A" "$B" --model "$T/trunc.safetensors" --out "$T/x.map"
expect 2 "model.k_eig = 16" "$DFM" match "$A" "$B" --model "$M" --zoomout 4:40 --out "$T/x.map"
expect 2 "fmap.k = 8" "$DFM" match "$A" "$B" --model "$M" --zoomout 10:16 --out "$T/x.map"
expect 2 "options of the axiomatic method" "$DFM" match "$A" "$B" --model "$M" --k 8 --out "$T/x.map"
expect 2 "needs a checkpoint" "$DFM" match "$A" "$B" --out "$T/x.map" --model
[ ! -e "$T/x.map" ] || { echo "FAIL: a failed dfm match left $T/x.map"; fails=$((fails+1)); }

# Pictures: dfm match --render and dfm eval --render N write PNGs at least 800 px wide.
png_width() { od -An -tu1 -j16 -N4 "$1" | awk '{print $1 * 16777216 + $2 * 65536 + $3 * 256 + $4}'; }
is_png() { [ "$(od -An -c -j1 -N3 "$1" | tr -d ' ')" = PNG ] && [ "$(png_width "$1")" -ge 800 ]; }
"$DFM" match "$A" "$B" --model "$M" --out "$T/r.map" --render "$T/r.png" > /dev/null 2>&1 && is_png "$T/r.png" \
  || { echo "FAIL: dfm match --render"; fails=$((fails+1)); }
printf 'demo_00 demo_03\ndemo_01 demo_02\ndemo_00 demo_02\n' > "$T/pairs3.txt"
"$DFM" eval "$M" --pairs "$T/pairs3.txt" --out "$T/ev3" --render 2 --render-up -y > /dev/null 2>&1 \
  && is_png "$T/ev3/demo_00__demo_03.png" && is_png "$T/ev3/demo_01__demo_02.png" && [ ! -e "$T/ev3/demo_00__demo_02.png" ] \
  || { echo "FAIL: dfm eval --render 2 (the first two pairs)"; ls "$T/ev3"; fails=$((fails+1)); }
expect 2 "--render-up needs" "$DFM" match "$A" "$B" --out "$T/x.map" --render "$T/x.png" --render-up w
expect 2 "--render-front needs .* or auto" "$DFM" eval "$M" --render 1 --render-front up
expect 2 "--render needs a number" "$DFM" eval "$M" --render -3
expect 1 "cannot write the output" "$DFM" match "$A" "$B" --out "$T/x.map" --render /nonexistent_dir_dfm/x.png
[ ! -e "$T/x.map" ] || { echo "FAIL: a failed dfm match left $T/x.map"; fails=$((fails+1)); }

# dfm transfer: bad input is refused with a message naming the file and line; good input works.
NA=$(sed -n 2p "$A" | cut -d' ' -f1); NB=$(sed -n 2p "$B" | cut -d' ' -f1)
awk -v n="$NA" 'BEGIN {for (v = 0; v < n; v++) print v % 3}' > "$T/a.labels"
awk -v n="$NB" 'BEGIN {for (v = 0; v < n; v++) print v % 3}' > "$T/b.labels"
"$DFM" match "$B" "$A" --model "$M" --out "$T/ba.map" --fmap-out "$T/ba.fmap" > /dev/null 2>&1 || { echo "FAIL: match for transfer"; fails=$((fails+1)); }
"$DFM" transfer "$A" "$B" --map "$T/ba.map" --values "$T/a.labels" --labels --out "$T/t.labels" > /dev/null 2>&1 \
  && [ "$(wc -l < "$T/t.labels")" -eq "$NB" ] || { echo "FAIL: dfm transfer --map"; fails=$((fails+1)); }
"$DFM" transfer "$A" "$B" --fmap "$T/ba.fmap" --values "$T/a.labels" --out "$T/t.real" > /dev/null 2>&1 \
  && [ "$(wc -l < "$T/t.real")" -eq "$NB" ] || { echo "FAIL: dfm transfer --fmap"; fails=$((fails+1)); }
awk -v n="$NA" 'BEGIN {for (v = 0; v < n; v++) print v}' > "$T/id.map"
"$DFM" transfer "$A" "$A" --map "$T/id.map" --values "$T/a.labels" --labels --out "$T/same.labels" > /dev/null 2>&1 \
  && cmp -s "$T/same.labels" "$T/a.labels" || { echo "FAIL: the identity map changes labels"; fails=$((fails+1)); }
sed '3s/.*/1.5/' "$T/a.labels" > "$T/frac.labels"
sed '2s/.*/99999/' "$T/ba.map" > "$T/range.map"
head -n 5 "$T/a.labels" > "$T/short.labels"
printf 'dfm-fmap 1\nfrom 1 1 0\n' > "$T/trunc.fmap"
expect 2 "give one of --map MAP and --fmap C" "$DFM" transfer "$A" "$B" --values "$T/a.labels" --out "$T/x"
expect 2 "give one of --map MAP and --fmap C" "$DFM" transfer "$A" "$B" --map "$T/ba.map" --fmap "$T/ba.fmap" --values "$T/a.labels" --out "$T/x"
expect 2 "--values FILE is required" "$DFM" transfer "$A" "$B" --map "$T/ba.map" --out "$T/x"
expect 2 "--cache and --no-cache go with --fmap" "$DFM" transfer "$A" "$B" --map "$T/ba.map" --values "$T/a.labels" --no-cache --out "$T/x"
expect 1 "frac.labels:3: '1.5' is not an integer label" "$DFM" transfer "$A" "$B" --map "$T/ba.map" --values "$T/frac.labels" --labels --out "$T/x"
expect 1 "short.labels: 5 lines, but the values on SRC" "$DFM" transfer "$A" "$B" --map "$T/ba.map" --values "$T/short.labels" --out "$T/x"
expect 1 "range.map:2: '99999' is not a vertex of SRC" "$DFM" transfer "$A" "$B" --map "$T/range.map" --values "$T/a.labels" --out "$T/x"
head -n 100 "$T/ba.map" > "$T/short.map"
expect 1 "short.map: 100 lines, but a map TGT -> SRC" "$DFM" transfer "$A" "$B" --map "$T/short.map" --values "$T/a.labels" --out "$T/x"
expect 1 "trunc.fmap:3: expected 'to V K KEY'" "$DFM" transfer "$A" "$B" --fmap "$T/trunc.fmap" --values "$T/a.labels" --out "$T/x"
expect 1 "goes from TGT to SRC" "$DFM" transfer "$B" "$A" --fmap "$T/ba.fmap" --values "$T/b.labels" --out "$T/x"
expect 1 "nope.off" "$DFM" transfer "$A" "$T/nope.off" --map "$T/ba.map" --values "$T/a.labels" --out "$T/x"
expect 1 "f.txt: is a FIFO" "$DFM" transfer "$A" "$B" --map "$T/ba.map" --values "$T/f.txt" --out "$T/x"
expect 1 "f.txt: is a FIFO" "$DFM" transfer "$A" "$B" --fmap "$T/f.txt" --values "$T/a.labels" --out "$T/x"
expect 1 "cannot write the output" "$DFM" transfer "$A" "$B" --map "$T/ba.map" --values "$T/a.labels" --out /nonexistent_dir_dfm/x
[ ! -e "$T/x" ] || { echo "FAIL: a failed dfm transfer left $T/x"; fails=$((fails+1)); }
echo "cli errors: $fails failure(s)"
[ "$fails" -eq 0 ]
