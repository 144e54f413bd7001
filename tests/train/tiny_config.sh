# Sourced by the shell tests that train a network (test_resume.sh, test_train_mpi.sh,
# test_adapt.sh): the one small network they all use, so a change to it is made once.
#
# tiny_config FILE DATA_DIR INPUT [MODEL_LINE ...]
#   Writes the data, model and fmap sections of FILE: DATA_DIR's shapes, a DiffusionNet of
#   width 16 with 2 blocks and 16 output features on 24 eigenpairs, INPUT (xyz, hks or wks)
#   features, a 10 × 10 functional map. Each MODEL_LINE ("key: value") is added to the model
#   section (e.g. "n_descr: 16"). The caller appends its loss, optim and train sections.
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
