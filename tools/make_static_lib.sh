#!/usr/bin/env bash
# Builds libdfm.a: OUT "API_OBJECTS" ARCHIVE... (CMakeLists.txt calls it).
# The API objects and the members of the internal archives they need are linked into one
# relocatable object (ld -r), whose hidden symbols (everything not marked DFM_API) are then
# made local (objcopy --localize-hidden): a program linking libdfm.a sees only the public API
# and cannot clash with dfm's internal names.
set -euo pipefail
out=$1; objs=$2; shift 2
tmp=$(mktemp -d "${out}.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
# shellcheck disable=SC2086 # objs is a ;-separated list from CMake
ld -r -o "$tmp/dfm.o" ${objs//;/ } --start-group "$@" --end-group
objcopy --localize-hidden "$tmp/dfm.o"
rm -f "$tmp/libdfm.a"
ar rcs "$tmp/libdfm.a" "$tmp/dfm.o"
mv "$tmp/libdfm.a" "$out"
