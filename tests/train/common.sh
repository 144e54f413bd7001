# Sourced by the shell tests that train a network (test_resume.sh, test_train_mpi.sh,
# test_adapt.sh, test_fmap_k.sh, test_set_eval.sh, test_fmap_solve.sh): their set-up and the one small network
# they all use, so a change to either is made once.
#
#   . "$(dirname "$0")/common.sh"
#
# sets DFM (the dfm program, from DFM_BIN: the test fails without it) and SRC (the source
# tree), and defines:
#
# test_workdir NAME
#   T: a new directory /tmp/dfm_NAME.XXXXXX, removed when the test exits, made the working
#   directory, with the operator cache (DFM_CACHE) inside it; OMP_NUM_THREADS=1.
# fail MESSAGE
#   Prints "FAIL: MESSAGE" and exits 1.
# tiny_demo INPUT [MODEL_LINE ...]
#   The demo dataset in T/data (6 shapes, 4 of them training shapes) and T/cfg.yaml's data,
#   model and fmap sections (tiny_config below) on it.
# tiny_config FILE DATA_DIR INPUT [MODEL_LINE ...]
#   Writes the data, model and fmap sections of FILE: DATA_DIR's shapes, a DiffusionNet of
#   width 16 with 2 blocks and 16 output features on 24 eigenpairs, INPUT (xyz, hks or wks)
#   features, a 10 × 10 functional map. Each MODEL_LINE ("key: value") is added to the model
#   section (e.g. "n_descr: 16"). The caller appends its loss, optim and train sections.
# tiny_trained STEPS SEED [LOSS_TYPE]
#   Appends a loss section (type LOSS_TYPE, when given) and a train section (STEPS steps, SEED,
#   one thread) to T/cfg.yaml, trains it into T/run, and sets CK (T/run/final.safetensors),
#   a and b (the 5th and 6th shape names; the pair "a b" is written to one.txt) and ext (the
#   meshes' file extension, for T/data/off/$a.$ext).
DFM=${DFM_BIN:?DFM_BIN must point at the dfm program}
SRC=${DFM_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}

test_workdir() {
  T=$(mktemp -d "/tmp/dfm_$1.XXXXXX")
  trap 'rm -rf "$T"' EXIT
  cd "$T"
  export OMP_NUM_THREADS=1 DFM_CACHE="$T/cache"
}

fail() { echo "FAIL: $*"; exit 1; }

tiny_demo() {
  "$DFM" demo-data "$T/data" --shapes 6 --train 4 >/dev/null
  tiny_config "$T/cfg.yaml" "$T/data" "$@"
}

tiny_config() {
  local file=$1 data=$2 input=$3
  shift 3
  {
    printf 'data:\n  dir: %s\n' "$data"
    printf 'model:\n  width: 16\n  n_blocks: 2\n  mlp_hidden: 16\n  out_features: 16\n  k_eig: 24\n'
    printf '  input: %s\n' "$input"
    local line
    for line in "$@"; do printf '  %s\n' "$line"; done
    printf 'fmap:\n  k: 10\n'
  } > "$file"
}

tiny_trained() {
  local steps=$1 seed=$2 loss=${3:-}
  {
    if [ -n "$loss" ]; then printf 'loss:\n  type: %s\n' "$loss"; fi
    printf 'train:\n  steps: %s\n  seed: %s\n  threads: 1\n' "$steps" "$seed"
  } >> "$T/cfg.yaml"
  "$DFM" train "$T/cfg.yaml" --set train.out_dir="$T/run" > "$T/train.log" 2>&1 || { cat "$T/train.log"; fail "train"; }
  CK="$T/run/final.safetensors"
  local names
  names=($(cat "$T/data/train.txt" "$T/data/test.txt"))
  a=${names[4]} b=${names[5]}
  ext=$(ls "$T/data/off/" | sed -n "s/^$a\.\(.*\)$/\1/p")
  printf '%s %s\n' "$a" "$b" > "$T/one.txt"
}
