#!/usr/bin/env bash
# libdfm exports what its public headers promise and nothing else: the defined dynamic
# symbols of libdfm.so (nm -D) and the global symbols of libdfm.a (nm -g) are exactly the
# functions declared DFM_API in include/dfm/*.h (besides the linker's own _init/_fini and the
# OpenMP named-critical locks .gomp_critical_user_*, which must stay global to be shared).
set -uo pipefail
SO=${DFM_LIBRARY:?DFM_LIBRARY must point to libdfm.so}
A=${DFM_STATIC_LIBRARY:?DFM_STATIC_LIBRARY must point to libdfm.a}
INC=${DFM_SOURCE_DIR:-.}/include/dfm
T=$(mktemp -d /tmp/dfm_test_symbols.XXXXXX)
trap 'rm -rf "$T"' EXIT
fail=0
check() { if eval "$2"; then echo "ok   $1"; else echo "FAIL $1"; fail=1; fi; }
# Declared: each "DFM_API <type> <name>(" of the headers outside preprocessor lines (a
# declaration may span lines: the name is the identifier right before the first parenthesis).
grep -hv '^#' "$INC"/*.h | tr '\n' ' ' | grep -oE 'DFM_API [^;{(]*\(' | sed -E 's/.*[^A-Za-z0-9_]([A-Za-z_][A-Za-z0-9_]*) *\($/\1/' \
  | sort -u > "$T/declared"
filter() { grep -vE '^(_init|_fini|_edata|_end|__bss_start|\.gomp_critical_user_.*)$' | sort -u; }
nm -D --defined-only "$SO" | awk 'NF >= 3 {print $3}' | filter > "$T/so"
nm -g --defined-only "$A" | awk 'NF >= 3 {print $3}' | filter > "$T/a"
n=$(wc -l < "$T/declared")
check "the headers declare functions ($n)" "[ $n -ge 20 ]"
check "every declared function is defined in the headers' own prefix (dfm_)" "! grep -v '^dfm_' '$T/declared'"
check "libdfm.so exports exactly the declared functions" "diff '$T/declared' '$T/so'"
check "libdfm.a defines exactly the declared functions as globals" "diff '$T/declared' '$T/a'"
# The check can fail: an internal function is hidden (not exported) but present.
# (nm's output goes to a file first: grep -q stops reading early, and under pipefail the
# SIGPIPE of nm would fail the check.)
nm "$SO" > "$T/all"
check "internal functions are inside but hidden (mesh_read is not exported)" \
  "grep -q ' t mesh_read$' '$T/all' && ! grep -qx mesh_read '$T/so'"
# Each public header compiles on its own.
for h in "$INC"/*.h; do
  printf '#include "dfm/%s"\n' "$(basename "$h")" > "$T/one.c"
  check "$(basename "$h") compiles alone (-std=c17 -Wall -Wextra -Wpedantic -Werror)" \
    "cc -std=c17 -Wall -Wextra -Wpedantic -Werror -I'$INC/..' -c '$T/one.c' -o '$T/one.o'"
done
exit $fail
