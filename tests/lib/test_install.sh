#!/usr/bin/env bash
# cmake --install into a temporary prefix, then the examples (examples/*.c) and the README's
# "Use from C" example built against the *installed* libdfm, with `pkg-config --cflags --libs
# dfm` (shared), with `pkg-config --static` and libdfm.a, and through find_package(dfm)
# (examples/CMakeLists.txt), and run on a FAUST_r pair with the shipped model:
#  - eigen_hks: the eigenvalues of tr_reg_080 against scipy's (tests/geom/ref), HKS printed,
#    the same output from the shared and the static build;
#  - match_meshes and the README example: byte for byte the map of `dfm match --model`.
set -uo pipefail
B=${DFM_BUILD_DIR:?DFM_BUILD_DIR must name the build tree}
S=${DFM_SOURCE_DIR:-.}
DFM=${DFM_BIN:?DFM_BIN must point to the dfm program}
DATA=${DFM_DATA:-${DFM_DATA_DEFAULT:-../shared/data}}
T=$(mktemp -d /tmp/dfm_test_install.XXXXXX)
trap 'rm -rf "$T"' EXIT
export DFM_CACHE=$T/cache
fail=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }
XFLAGS=""; [ "${DFM_SANITIZE:-0}" = 1 ] && XFLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer"

P=$T/prefix
cmake --install "$B" --prefix "$P" > "$T/install.log" 2>&1
check "cmake --install into a temporary prefix" "[ \$? -eq 0 ]" || cat "$T/install.log"
for f in include/dfm/dfm.h lib/libdfm.so.0 lib/libdfm.a lib/pkgconfig/dfm.pc lib/cmake/dfm/dfmConfig.cmake \
         bin/dfm share/dfm/checkpoints/faust_r_unsupervised.safetensors; do
  check "installed $f" "[ -e '$P/$f' ]"
done
export PKG_CONFIG_PATH=$P/lib/pkgconfig
check "pkg-config knows dfm 0.1.0" "[ \"\$(pkg-config --modversion dfm)\" = 0.1.0 ]"
cc_flags() { echo "-std=c17 -Wall -Wextra -Werror $XFLAGS"; }
build() {  # name, source, output, extra link args...
  local name=$1 src=$2 out=$3; shift 3
  # shellcheck disable=SC2046
  check "$name builds" "cc $(cc_flags) '$src' -o '$out' $* > '$T/cc.log' 2>&1" || cat "$T/cc.log"
}
build "examples/eigen_hks.c (pkg-config, shared)" "$S/examples/eigen_hks.c" "$T/eigen_hks" "\$(pkg-config --cflags --libs dfm)"
build "examples/match_meshes.c (pkg-config, shared)" "$S/examples/match_meshes.c" "$T/match_meshes" \
  "\$(pkg-config --cflags --libs dfm)"
build "examples/eigen_hks.c (pkg-config --static, libdfm.a)" "$S/examples/eigen_hks.c" "$T/eigen_hks_static" \
  "\$(pkg-config --cflags dfm) '$P/lib/libdfm.a' \$(pkg-config --static --libs dfm | sed 's/-ldfm\b//')"
# The README's example: the first ```c block after the marker line.
awk '/<!-- c-example: tested by tests\/lib\/test_install.sh -->/ {on = 1; next}
     on && /^```c/ {inb = 1; next} inb && /^```/ {exit} inb {print}' "$S/README.md" > "$T/readme.c"
check "README has the C example" "[ -s '$T/readme.c' ]"
build "README example (pkg-config, shared)" "$T/readme.c" "$T/readme" "\$(pkg-config --cflags --libs dfm)"
# The headers from C++: extern "C" linkage (without it the link fails on mangled names).
if command -v c++ > /dev/null; then
  cat > "$T/cxx.cpp" <<'CXX'
#include <dfm/dfm.h>
#include <cstdio>
#include <cstring>
int main() {
    DfmError err = {};
    std::printf("%s\n", dfm_version());
    DfmMesh *m = dfm_mesh_read("/nonexistent/x.off", &err);  // fails: the error comes back
    return (m == nullptr && err.failed && std::strstr(err.msg, "x.off")) ? 0 : 1;
}
CXX
  check "the headers build and link from C++ (extern \"C\")" \
    "c++ -std=c++17 -Wall -Wextra -Werror -pedantic $XFLAGS '$T/cxx.cpp' -o '$T/cxx' \$(pkg-config --cflags --libs dfm) > '$T/cxx.log' 2>&1" ||
    cat "$T/cxx.log"
  check "the C++ program runs" "LD_LIBRARY_PATH='$P/lib' '$T/cxx' > '$T/cxx.out' 2>&1 && grep -q '^0\.1\.0' '$T/cxx.out'" ||
    cat "$T/cxx.out"
fi
cmake -S "$S/examples" -B "$T/cmk" -DCMAKE_PREFIX_PATH="$P" -DCMAKE_C_FLAGS="$XFLAGS" > "$T/cmk.log" 2>&1 &&
  cmake --build "$T/cmk" > "$T/cmkb.log" 2>&1
check "examples/CMakeLists.txt: find_package(dfm) and dfm::dfm build both examples" \
  "[ \$? -eq 0 ] && [ -x '$T/cmk/match_meshes' ] && [ -x '$T/cmk/eigen_hks' ]" || cat "$T/cmk.log" "$T/cmkb.log"
readelf -d "$T/eigen_hks" > "$T/dyn.txt" 2>&1; readelf -d "$T/eigen_hks_static" > "$T/dyn_static.txt" 2>&1
check "the shared examples need libdfm.so.0" "grep -q 'NEEDED.*libdfm.so.0' '$T/dyn.txt'"
check "the static example does not" "! grep -q 'libdfm' '$T/dyn_static.txt'"

F=$DATA/FAUST_r
if [ ! -f "$F/off/tr_reg_080.off" ]; then
  if [ "${CI:-}" = true ]; then echo "FAUST_r missing under $DATA (CI=true: failure)"; exit 1; fi
  echo "SKIPPED (the runs): FAUST_r missing under $DATA"; [ $fail -eq 0 ] && exit 77; exit 1
fi
export LD_LIBRARY_PATH=$P/lib
MESH=$F/off/tr_reg_080.off
"$T/eigen_hks" "$MESH" 30 > "$T/eh.txt" 2> "$T/eh.err"
check "eigen_hks runs" "[ \$? -eq 0 ]" || cat "$T/eh.err"
cat "$T/eh.txt"
# The 8 printed eigenvalues (%.6g) against scipy's (eigsh on the same unit-area mesh): relative
# 1e-5, the printed precision (the first, ~0, absolutely).
check "eigenvalues = scipy's" "awk 'NR == FNR && !/^#/ {ref[++n] = \$1; next}
  FNR == 1 {for (i = 1; i <= NF; i++) if (\$i == \"eigenvalues:\") s = i; for (j = 1; j <= 8; j++) {
    v = \$(s + j); r = ref[j]; d = v - r; if (d < 0) d = -d; if (j == 1 ? d > 1e-9 : d > 1e-5 * r) bad = 1 }}
  END {exit bad || !s}' '$S/tests/geom/ref/faust_r_080_evals_k128.txt' '$T/eh.txt'"
check "HKS printed (16 positive, non-increasing values)" "awk 'FNR == 2 {for (i = 5; i <= NF; i++) {if (\$i <= 0 || (i > 5 && \$i > p)) bad = 1; p = \$i; n++}}
  END {exit bad || n != 16}' '$T/eh.txt'"
"$T/eigen_hks_static" "$MESH" 30 > "$T/eh_static.txt" 2>&1
check "the static build prints the same" "cmp '$T/eh.txt' '$T/eh_static.txt'"

SRC=$F/off/tr_reg_081.off; TGT=$F/off/tr_reg_082.off
CKPT=$P/share/dfm/checkpoints/faust_r_unsupervised.safetensors
"$DFM" match "$SRC" "$TGT" --model "$CKPT" --out "$T/cli.map" 2> "$T/cli.err"
check "dfm match --model" "[ \$? -eq 0 ]" || cat "$T/cli.err"
"$T/match_meshes" "$SRC" "$TGT" "$CKPT" "$T/ex.map" > "$T/ex.out" 2>&1
check "match_meshes runs" "[ \$? -eq 0 ]" || cat "$T/ex.out"
check "match_meshes: the bytes of dfm match's map" "cmp '$T/cli.map' '$T/ex.map'"
"$T/readme" "$SRC" "$TGT" "$CKPT" > "$T/readme.map" 2> "$T/readme.err"
check "README example runs" "[ \$? -eq 0 ]" || cat "$T/readme.err"
check "README example: the bytes of dfm match's map" "cmp '$T/cli.map' '$T/readme.map'"
"$T/cmk/match_meshes" "$SRC" "$TGT" "$CKPT" "$T/cmk.map" > /dev/null 2>&1
check "match_meshes built by find_package: the same map" "cmp '$T/cli.map' '$T/cmk.map'"
# Errors come back as DfmError messages, not crashes.
printf 'not a mesh\n' > "$T/junk.off"
"$T/match_meshes" "$T/junk.off" "$TGT" "$CKPT" "$T/bad.map" > "$T/bad.out" 2>&1
rc=$?
check "a bad mesh: exit 1 and a message naming the file" "[ $rc -eq 1 ] && grep -q 'junk.off' '$T/bad.out'" || cat "$T/bad.out"
"$T/match_meshes" "$SRC" "$TGT" "$T/junk.off" "$T/bad.map" > "$T/bad2.out" 2>&1
rc=$?
check "a bad checkpoint: exit 1 and a message naming the file" "[ $rc -eq 1 ] && grep -q 'junk.off' '$T/bad2.out'" || cat "$T/bad2.out"
exit $fail
