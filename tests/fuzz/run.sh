#!/usr/bin/env bash
# Bounded fuzzing of every reader of untrusted bytes (called by tools/test.sh): the mesh readers
# (OFF, OBJ, PLY), .vts ground truth, .npy arrays, pairs files, configs (through libyaml and
# libcyaml), safetensors checkpoints (and the checkpoint layer) and the operator cache.
# Builds tests/fuzz/fuzz_<target>.c with clang -fsanitize=fuzzer,address,undefined, compiling
# the needed sources directly (not through CMake), into build/fuzz/. Each target first runs
# its committed regression inputs (tests/fuzz/regressions/<target>/*, inputs the fuzzers once
# broke), then fuzzes from its seeds for FUZZ_TIME seconds (default 12), or FUZZ_RUNS inputs
# when set. Exits non-zero on any crash, hang (> 5 s per input), leak, out-of-memory (> 2 GB),
# sanitizer report or broken contract (see each target's header); the offending input is kept
# under build/fuzz/artifacts/.
#   FUZZ_TARGETS="vts npy"   run only these targets (default: all)
#   FUZZ_RUNS=10000000       a fixed number of inputs per target instead of a time
#   FUZZ_OUT=build/fuzz_long another build/corpus/artifact directory (default build/fuzz), so a
#                            long run and tools/test.sh do not share one
set -euo pipefail
cd "$(dirname "$0")/../.."
FUZZ_TIME=${FUZZ_TIME:-12}
CC=${FUZZ_CC:-clang}
OUT=${FUZZ_OUT:-build/fuzz}
mkdir -p "$OUT/artifacts" "$OUT/obj"

if ! command -v "$CC" >/dev/null 2>&1; then
  echo "fuzz: $CC not found (tools/install-deps.sh installs clang and libclang-rt-14-dev)" >&2
  exit 1
fi

MESH_SRC="src/core/error.c src/core/input_file.c src/geom/mesh.c src/geom/mesh_io.c src/geom/mesh_text.c
  src/geom/mesh_builder.c src/geom/mesh_read_off.c src/geom/mesh_read_obj.c src/geom/mesh_read_ply.c
  src/geom/mesh_validate.c src/geom/mesh_normalize.c"
# target | sources | extra link flags | seed files (globs)
TARGETS=(
  "off|$MESH_SRC||tests/data/meshes/*.off tests/data/malformed/*.off"
  "obj|$MESH_SRC||tests/data/meshes/*.obj tests/data/malformed/*.obj"
  "ply|$MESH_SRC||tests/data/meshes/*.ply tests/data/malformed/*.ply"
  "vts|src/core/error.c src/core/input_file.c src/geom/vts_io.c src/geom/mesh_text.c||tests/fuzz/seeds/vts/*"
  "npy|src/core/error.c src/core/input_file.c src/core/atomic_file.c src/core/npy.c||tests/fuzz/seeds/npy/*"
  "pairs|src/core/error.c train/pairs_file.c||tests/fuzz/seeds/pairs/*"
  # train/loss_terms.c holds the loss terms' names and default weights the config needs, and
  # their graph builders, which reference the autograd library; the config code never calls a
  # builder, so they are left unresolved (a non-PIE link resolves them to 0: a call would crash).
  "config|src/core/error.c src/core/input_file.c src/fmap/zoomout_range.c train/loss_terms.c train/config.c|-lcyaml -lyaml -no-pie -Wl,--unresolved-symbols=ignore-in-object-files|configs/*.yaml tests/fuzz/seeds/config/*"
  "safetensors|src/core/error.c src/core/input_file.c src/core/atomic_file.c src/core/hash.c src/core/safetensors.c
     train/checkpoint.c||tests/fuzz/seeds/safetensors/*"
  "op_cache|src/core/error.c src/core/input_file.c src/core/atomic_file.c src/core/hash.c src/core/safetensors.c
     src/core/csr.c src/geom/sparse.c src/geom/op_cache_file.c||tests/fuzz/seeds/op_cache/*"
)
CFLAGS=(-std=c17 -O1 -g -fno-omit-frame-pointer -Wall -Wextra -Werror
        -D_POSIX_C_SOURCE=200809L -D_DEFAULT_SOURCE -Isrc -Iinclude -I. -Itests/fuzz
        -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined)

export ASAN_OPTIONS=${FUZZ_ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:halt_on_error=1}
export UBSAN_OPTIONS=${FUZZ_UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}

# Each source is compiled once (with coverage instrumentation), then linked into the targets
# that need it.
obj_of() { local s=${1//\//_}; echo "$OUT/obj/${s%.c}.o"; }
compile() {
  local src=$1 obj
  obj=$(obj_of "$src")
  if [ ! -f "$obj" ] || [ "$src" -nt "$obj" ] || [ -n "$(find src train tests/fuzz -name '*.h' -newer "$obj" -print -quit)" ]; then
    if ! "$CC" "${CFLAGS[@]}" -fsanitize=fuzzer-no-link -c "$src" -o "$obj" 2>"$OUT/build.log"; then
      cat "$OUT/build.log" >&2
      echo "fuzz: compiling $src FAILED" >&2
      return 1
    fi
  fi
}

want=" ${FUZZ_TARGETS:-off obj ply vts npy pairs config safetensors op_cache} "
# Build every selected target first (so a long run fuzzes the code as it was when it started).
selected=()
for entry in "${TARGETS[@]}"; do
  IFS='|' read -r -d '' name srcs libs seeds <<<"$entry" || true
  [[ "$want" == *" $name "* ]] || continue
  objs=()
  for s in $srcs; do
    compile "$s" || exit 1
    objs+=("$(obj_of "$s")")
  done
  # shellcheck disable=SC2086
  if ! "$CC" "${CFLAGS[@]}" "tests/fuzz/fuzz_$name.c" "${objs[@]}" $libs -lm -o "$OUT/fuzz_$name" 2>"$OUT/build_$name.log"; then
    cat "$OUT/build_$name.log" >&2
    echo "fuzz: build of fuzz_$name FAILED" >&2
    exit 1
  fi
  selected+=("$entry")
done

status=0
for entry in "${selected[@]}"; do
  IFS='|' read -r -d '' name srcs libs seeds <<<"$entry" || true
  bin="$OUT/fuzz_$name"
  dict=()
  [ -f "tests/fuzz/$name.dict" ] && dict=(-dict="tests/fuzz/$name.dict")
  # Committed regression inputs: each must pass (one run per file).
  reg=(tests/fuzz/regressions/"$name"/*)
  if [ -e "${reg[0]}" ]; then
    if ! "$bin" -timeout=5 -rss_limit_mb=2048 "${reg[@]}" >"$OUT/regress_$name.log" 2>&1; then
      tail -60 "$OUT/regress_$name.log" >&2
      echo "fuzz: fuzz_$name FAILED on a committed regression input (log $OUT/regress_$name.log)" >&2
      status=1
      continue
    fi
  fi
  # A fresh working corpus each run (libFuzzer adds what it finds), from the committed seeds.
  corpus="$OUT/corpus_$name"
  rm -rf "$corpus"
  mkdir -p "$corpus"
  for g in $seeds; do [ -f "$g" ] && cp "$g" "$corpus"/; done
  [ -e "${reg[0]}" ] && cp "${reg[@]}" "$corpus"/
  limit=(-max_total_time="$FUZZ_TIME")
  [ -n "${FUZZ_RUNS:-}" ] && limit=(-runs="$FUZZ_RUNS")
  echo "fuzz: running fuzz_$name (${limit[*]#-}) on $(ls "$corpus" | wc -l) seeds"
  if "$bin" "${limit[@]}" -timeout=5 -rss_limit_mb=2048 -max_len=16384 "${dict[@]}" \
       -artifact_prefix="$OUT/artifacts/${name}_" -print_final_stats=1 "$corpus" >"$OUT/run_$name.log" 2>&1; then
    execs=$(grep -E 'stat::number_of_executed_units' "$OUT/run_$name.log" | awk '{print $2}')
    secs=$(grep -E 'stat::average_exec_per_sec' "$OUT/run_$name.log" | awk '{print $2}')
    echo "fuzz: fuzz_$name ok ($execs inputs, $secs/s)"
  else
    tail -60 "$OUT/run_$name.log" >&2
    echo "fuzz: fuzz_$name FAILED (log $OUT/run_$name.log, input under $OUT/artifacts/)" >&2
    status=1
  fi
done
exit $status
