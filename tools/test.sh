#!/usr/bin/env bash
# The test command (README): installs what is missing, builds dfm twice (release, and
# ASan + UBSan) and runs the whole suite in both, then the bounded fuzz runs.
# Ends with one line "tests: N passed, N failed, N skipped" and exits non-zero on any failure.
set -uo pipefail
# The whole script is one compound command, so bash parses all of it before running any:
# editing this file during a run (a commit landing) cannot change or break that run.
{
cd "$(dirname "$0")/.."
bash tools/install-deps.sh || { echo "install-deps failed"; echo "tests: 0 passed, 1 failed, 0 skipped"; exit 1; }
JOBS=${JOBS:-$(nproc)}
# Idle OpenMP workers sleep instead of spinning: spinning workers fight OpenBLAS and the
# other test processes for the 2 cores (measured: eigensolver 0.47 s -> 8 s when spinning).
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-PASSIVE}
passed=0; failed=0; skipped=0
run_suite() {  # name, build dir, extra cmake args...
  local name=$1 dir=$2; shift 2
  echo "== $name: configure + build ($dir)"
  if ! cmake -S . -B "$dir" "$@" >"$dir.configure.log" 2>&1; then
    cat "$dir.configure.log"; failed=$((failed+1)); return
  fi
  if ! cmake --build "$dir" -j"$JOBS" >"$dir.build.log" 2>&1; then
    tail -50 "$dir.build.log"; echo "$name: BUILD FAILED"; failed=$((failed+1)); return
  fi
  echo "== $name: ctest"
  (cd "$dir" && ctest --output-on-failure --timeout 1200 -j"$JOBS") | tee "$dir.ctest.log"
  local p f s
  p=$(grep -cE '^ *[0-9]+/[0-9]+ Test +#[0-9]+: .* Passed' "$dir.ctest.log")
  f=$(grep -cE '^ *[0-9]+/[0-9]+ Test +#[0-9]+: .*(\*\*\*Failed|\*\*\*Exception|\*\*\*Timeout|Not Run)' "$dir.ctest.log")
  s=$(grep -cE '^ *[0-9]+/[0-9]+ Test +#[0-9]+: .*\*\*\*Skipped' "$dir.ctest.log")
  passed=$((passed+p)); failed=$((failed+f)); skipped=$((skipped+s))
}
mkdir -p build
run_suite release build/release -DCMAKE_BUILD_TYPE=Release
# The exactness tests (point maps, ZoomOut, axiomatic, eigen, the fixed-block products) again
# under every other OpenBLAS kernel this CPU can run: a result that holds only for one kernel
# (one summation order, FMA or not) must not land. The default run above used the kernel
# OpenBLAS picked (or OPENBLAS_CORETYPE, where the machine sets it).
EXACT_TESTS='blas_fixed|pointmap|zoomout|axiomatic|eigen|match|fmap_gt|mwp'
cpu_flags=$(grep -m1 '^flags' /proc/cpuinfo 2>/dev/null || true)
kernels=(Prescott)
[[ " $cpu_flags " == *" avx "* ]] && kernels+=(Sandybridge)
[[ " $cpu_flags " == *" avx2 "* && " $cpu_flags " == *" fma "* ]] && kernels+=(Haswell)
[[ " $cpu_flags " == *" avx512f "* && " $cpu_flags " == *" avx512bw "* ]] && kernels+=(SkylakeX)
for kernel in "${kernels[@]}"; do
  [ "${OPENBLAS_CORETYPE:-}" = "$kernel" ] && continue
  echo "== release, exactness tests with OPENBLAS_CORETYPE=$kernel"
  (cd build/release && OPENBLAS_CORETYPE=$kernel ctest --output-on-failure --timeout 1200 -j"$JOBS" -R "$EXACT_TESTS") \
    | tee "build/release.ctest.$kernel.log"
  p=$(grep -cE '^ *[0-9]+/[0-9]+ Test +#[0-9]+: .* Passed' "build/release.ctest.$kernel.log")
  f=$(grep -cE '^ *[0-9]+/[0-9]+ Test +#[0-9]+: .*(\*\*\*Failed|\*\*\*Exception|\*\*\*Timeout|Not Run)' "build/release.ctest.$kernel.log")
  [ "$p" -eq 0 ] && [ "$f" -eq 0 ] && f=1  # nothing ran: the build is missing
  passed=$((passed+p)); failed=$((failed+f))
done
# halt_on_error: any ASan/UBSan report fails the test.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tools/lsan.supp:print_suppressions=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export DFM_SANITIZER=1
run_suite sanitize build/asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDFM_SANITIZE=ON
unset DFM_SANITIZER
if [ -x tests/fuzz/run.sh ] || [ -f tests/fuzz/run.sh ]; then
  echo "== fuzz"
  if bash tests/fuzz/run.sh; then passed=$((passed+1)); else failed=$((failed+1)); fi
fi
echo "tests: $passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ]; exit $?
}
