#!/usr/bin/env bash
# The Python package as a user installs it: a fresh venv over Debian's python3 (with the
# system's numpy, scipy and pytest), `pip install --no-build-isolation ./python` offline, then
# its pytest tests (python/tests) against this build's libdfm.so (DFM_LIBRARY) and dfm program.
# Skipped in the sanitizer build: an ASan-instrumented libdfm cannot be loaded into python
# without preloading the ASan runtime, and the C side is covered there by the C tests.
set -uo pipefail
S=${DFM_SOURCE_DIR:-.}
: "${DFM_LIBRARY:?DFM_LIBRARY must point to libdfm.so}" "${DFM_BIN:?DFM_BIN must point to the dfm program}"
if [ "${DFM_SANITIZE:-0}" = 1 ]; then echo "SKIPPED: sanitizer build (see the header of this script)"; exit 77; fi
PY=/usr/bin/python3
T=$(mktemp -d /tmp/dfm_test_python.XXXXXX)
trap 'rm -rf "$T"' EXIT
"$PY" -m venv --system-site-packages "$T/venv" > "$T/venv.log" 2>&1 || { cat "$T/venv.log"; echo "FAIL python3 -m venv"; exit 1; }
# A copy of the sources: pip's build writes build/ and *.egg-info beside them.
cp -r "$S/python" "$T/src"
"$T/venv/bin/pip" install --no-build-isolation --no-index --no-deps "$T/src" > "$T/pip.log" 2>&1 \
  || { cat "$T/pip.log"; echo "FAIL pip install --no-build-isolation ./python"; exit 1; }
echo "ok   pip install --no-build-isolation ./python (offline, into a venv with --system-site-packages)"
# The tests import the installed package (not the source tree): run them from the temporary directory.
cd "$T" || exit 1
"$T/venv/bin/python" -c "import dfm, sys; assert dfm.__file__.startswith('$T/venv'), dfm.__file__; print('ok   import dfm', dfm.library_version(), 'from', dfm.__file__)" || exit 1
"$T/venv/bin/python" -m pytest -q -p no:cacheprovider "$S/python/tests"
