#!/usr/bin/env bash
# The dataset-directory rule (train/data_dir.h) in dfm train, eval and perturb: a checkpoint
# whose recorded data directory is gone evaluates from $DFM_DATA/<name> (the same bytes as
# from the original place) or from ../shared/data/<name>; configs saying ../shared/data/<name>
# or <name> train from anywhere with DFM_DATA; --data overrides; a dataset found nowhere is an
# error that says how to point dfm at it.
set -uo pipefail
DFM=${DFM_BIN:?DFM_BIN must point at the dfm program}
T=$(mktemp -d /tmp/dfm_data_dir.XXXXXX)
trap 'rm -rf "$T"' EXIT
export OMP_NUM_THREADS=1 DFM_CACHE="$T/cache"
unset DFM_DATA
fails=0
fail() { echo "FAIL: $*"; fails=$((fails+1)); }
same_eval() {  # DIR_A DIR_B: the same map and errors (errors.csv without its seconds column)
  cmp -s "$1/demo_00__demo_03.map" "$2/demo_00__demo_03.map" && cmp -s <(cut -d, -f1-3 "$1/errors.csv") <(cut -d, -f1-3 "$2/errors.csv")
}
ok() { echo "ok: $*"; }
mkdir -p "$T/data" "$T/work"
"$DFM" demo-data "$T/data/demo_set" --shapes 4 --train 3 > /dev/null || exit 1
cfg() {  # data.dir, out_dir
  printf 'data:\n  dir: %s\nmodel:\n  width: 8\n  n_blocks: 1\n  mlp_hidden: 8\n  out_features: 8\n  k_eig: 16\n' "$1"
  printf 'fmap:\n  k: 8\nloss:\n  type: supervised\ntrain:\n  steps: 2\n  checkpoint_every: 0\n  out_dir: %s\n' "$2"
}
cfg "$T/data/demo_set" "$T/run" > "$T/cfg.yaml"
"$DFM" train "$T/cfg.yaml" > "$T/train.log" 2>&1 || { cat "$T/train.log"; exit 1; }
printf 'demo_00 demo_03\n' > "$T/pairs.txt"
"$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt" --out "$T/ev_here" > /dev/null 2>&1 || fail "eval in place"

# The data moves: the checkpoint's directory is gone.
mv "$T/data" "$T/moved"
"$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt" --out "$T/ev_x" > /dev/null 2> "$T/err"; rc=$?
[ $rc -eq 1 ] && grep -q "pass --data DIR or set DFM_DATA" "$T/err" && grep -qF '$DFM_DATA/X' "$T/err" \
  && ok "gone data: the message names --data and DFM_DATA" || fail "gone data: exit $rc, $(cat "$T/err")"
DFM_DATA="$T/moved" "$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt" --out "$T/ev_env" > "$T/ev_env.log" 2>&1 \
  && same_eval "$T/ev_here" "$T/ev_env" \
  && grep -q "from $T/moved/demo_set" "$T/ev_env.log" \
  && ok "eval CKPT with DFM_DATA: the same map and errors" || { fail "eval with DFM_DATA"; cat "$T/ev_env.log"; }
# --data overrides (the checkpoint's directory and DFM_DATA).
DFM_DATA=/nonexistent "$DFM" eval "$T/run/final.safetensors" --data "$T/moved/demo_set" --pairs "$T/pairs.txt" \
  --out "$T/ev_data" > /dev/null 2>&1 && same_eval "$T/ev_here" "$T/ev_data" \
  && ok "--data overrides" || fail "eval --data"
# Without DFM_DATA: ../shared/data/<name> from the current directory.
mkdir -p "$T/shared/data" "$T/repo"
ln -s "$T/moved/demo_set" "$T/shared/data/demo_set"
(cd "$T/repo" && "$DFM" eval "$T/run/final.safetensors" --pairs "$T/pairs.txt" --out "$T/ev_default" > "$T/ev_default.log" 2>&1) \
  && same_eval "$T/ev_here" "$T/ev_default" \
  && ok "no DFM_DATA: ../shared/data/<name>" || fail "eval from ../shared/data"
rm "$T/shared/data/demo_set"

# Configs as shipped (../shared/data/<name>) and by name only, run from elsewhere.
for dir in ../shared/data/demo_set demo_set; do
  tag=${dir//\//_}
  cfg "$dir" "$T/run_$tag" > "$T/cfg_$tag.yaml"
  (cd "$T/work" && DFM_DATA="$T/moved" "$DFM" train "$T/cfg_$tag.yaml" > "$T/train_$tag.log" 2>&1) \
    && grep -q "^  dir: \"\?$T/moved/demo_set\"\?$" "$T/run_$tag/config.yaml" \
    && ok "train with data.dir: $dir and DFM_DATA (recorded: $T/moved/demo_set)" \
    || { fail "train with data.dir: $dir"; tail -3 "$T/train_$tag.log"; grep "dir:" "$T/run_$tag/config.yaml"; }
done
(cd "$T/work" && "$DFM" train "$T/cfg_demo_set.yaml" --overwrite > /dev/null 2> "$T/err"); rc=$?
[ $rc -eq 1 ] && grep -q "dataset 'demo_set' (data.dir)" "$T/err" && grep -qF '$DFM_DATA/X' "$T/err" \
  && ok "train without DFM_DATA: the message names the rule" || fail "train without DFM_DATA: exit $rc, $(cat "$T/err")"

# perturb SRC_DIR by name.
(cd "$T/work" && DFM_DATA="$T/moved" "$DFM" perturb demo_set --variants shuffle --out "$T/pert" > /dev/null 2>&1) \
  && [ -s "$T/pert/shuffle/test.txt" ] && ok "perturb SRC_DIR by name with DFM_DATA" || fail "perturb with DFM_DATA"
echo "data dir: $fails failure(s)"
[ "$fails" -eq 0 ]
