#!/usr/bin/env bash
# dfm precompute on a FAUST_r mesh: outputs (.evals.txt, .evecs.npy) checked by an independent
# NumPy/SciPy cotan Laplacian (Φᵀ M Φ = I, L Φ = M Φ Λ), cache hit bit-identical to the build,
# --no-cache identical (determinism), a corrupt cache file rebuilt with a warning, and the
# error cases (missing file, bad options, K too large, --out on a file).
set -uo pipefail
DFM_BIN=${DFM_BIN:?DFM_BIN must point to the dfm program}
PY=/usr/bin/python3

data=${DFM_DATA:-${DFM_DATA_DEFAULT:-../shared/data}}
mesh=""
for c in "$data/FAUST_r/off/tr_reg_000.off" "$data/off/tr_reg_000.off"; do
  [ -f "$c" ] && mesh=$c && break
done
if [ -z "$mesh" ]; then
  if [ "${CI:-}" = "true" ]; then echo "FAUST_r data missing under '$data' (set DFM_DATA); CI=true: failing"; exit 1; fi
  echo "SKIPPED: FAUST_r data missing under '$data' (set DFM_DATA)"; exit 77
fi
if ! $PY -c 'import numpy, scipy' 2>/dev/null; then
  if [ "${CI:-}" = "true" ]; then echo "numpy/scipy missing for $PY; CI=true: failing"; exit 1; fi
  echo "SKIPPED: $PY lacks numpy/scipy"; exit 77
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/dfm_test_precompute.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
fails=0
check() {  # description, command...
  local what=$1; shift
  if "$@"; then echo "ok: $what"; else echo "FAIL: $what"; fails=$((fails+1)); fi
}
K=24

# 1. First run: built and cached.
"$DFM_BIN" precompute "$mesh" --k $K --out "$tmp/out1" --cache "$tmp/cache" >"$tmp/o1" 2>"$tmp/e1"; rc=$?
cat "$tmp/o1" "$tmp/e1"
check "first run exits 0" [ $rc -eq 0 ]
check "progress line says built, cached" grep -q '^\[1/1\] tr_reg_000: V=.* K=24 .*built, cached' "$tmp/o1"
check "evals.txt and evecs.npy written" [ -s "$tmp/out1/tr_reg_000.evals.txt" -a -s "$tmp/out1/tr_reg_000.evecs.npy" ]
check "one cache file" [ "$(ls "$tmp/cache" | wc -l)" -eq 1 ]

# 2. Independent check of the eigenpairs against a cotan Laplacian built here in SciPy.
cat >"$tmp/check.py" <<'PYEOF'
import sys
import numpy as np
import scipy.sparse as sp
mesh, evals_txt, evecs_npy, K = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
tok = []
with open(mesh) as f:
    for line in f:
        line = line.split('#')[0].split()
        tok.extend(line)
assert tok[0] == 'OFF', tok[0]
nv, nf = int(tok[1]), int(tok[2])
V = np.array(tok[4:4 + 3 * nv], dtype=float).reshape(nv, 3)
Fa = np.array(tok[4 + 3 * nv:4 + 3 * nv + 4 * nf], dtype=int).reshape(nf, 4)
assert (Fa[:, 0] == 3).all()
F = Fa[:, 1:]
area = 0.5 * np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1).sum()
V = V / np.sqrt(area)                          # unit area (centring does not change L, M)
e = lambda a, b: V[F[:, b]] - V[F[:, a]]
A2 = np.linalg.norm(np.cross(e(0, 1), e(0, 2)), axis=1)   # twice the face areas
I, J, W = [], [], []
for c in range(3):
    a, b, o = F[:, (c + 1) % 3], F[:, (c + 2) % 3], F[:, c]
    u, v = V[a] - V[o], V[b] - V[o]
    cot = np.sum(u * v, axis=1) / np.linalg.norm(np.cross(u, v), axis=1)
    I += [a, b]; J += [b, a]; W += [-0.5 * cot, -0.5 * cot]
I, J, W = np.concatenate(I), np.concatenate(J), np.concatenate(W)
L = sp.coo_matrix((W, (I, J)), shape=(nv, nv)).tocsr()
L = L - sp.diags(np.asarray(L.sum(axis=1)).ravel())
mass = np.zeros(nv)
for c in range(3):
    np.add.at(mass, F[:, c], A2 / 6)
evals = np.loadtxt(evals_txt)
phi = np.load(evecs_npy)
assert phi.dtype == np.float64 and phi.flags['C_CONTIGUOUS'], phi.dtype
assert phi.shape == (nv, K), (phi.shape, nv, K)
assert evals.shape == (K,), evals.shape
assert np.all(np.diff(evals) >= -1e-9 * abs(evals).max()), "evals not ascending"
orth = np.abs(phi.T @ (mass[:, None] * phi) - np.eye(K)).max()
res = np.linalg.norm(L @ phi - (mass[:, None] * phi) * evals[None, :], axis=0)
rel = res / np.maximum(np.linalg.norm((mass[:, None] * phi) * evals[None, :], axis=0), 1e-12)
rayleigh = np.einsum('vk,vk->k', phi, L @ phi)
print(f"V={nv} K={K} lambda_2={evals[1]:.6g} |PhiT M Phi - I|max={orth:.2e} "
      f"max rel residual (k>=1)={rel[1:].max():.2e} max |rayleigh - lambda|/lambda={np.max(np.abs(rayleigh[1:] - evals[1:]) / evals[1:]):.2e}")
assert abs(evals[0]) < 1e-8 and evals[1] > 1e-3
assert orth < 1e-8, orth
assert rel[1:].max() < 1e-6, rel
assert np.max(np.abs(rayleigh[1:] - evals[1:]) / evals[1:]) < 1e-8
PYEOF
check "eigenpairs agree with an independent SciPy cotan Laplacian" \
  $PY "$tmp/check.py" "$mesh" "$tmp/out1/tr_reg_000.evals.txt" "$tmp/out1/tr_reg_000.evecs.npy" $K

# 3. Second run: a cache hit, outputs bit-identical.
"$DFM_BIN" precompute "$mesh" --k $K --out "$tmp/out2" --cache "$tmp/cache" >"$tmp/o2" 2>"$tmp/e2"; rc=$?
check "second run exits 0" [ $rc -eq 0 ]
check "second run is a cache hit" grep -q 'loaded from cache' "$tmp/o2"
check "hit: evecs bit-identical" cmp -s "$tmp/out1/tr_reg_000.evecs.npy" "$tmp/out2/tr_reg_000.evecs.npy"
check "hit: evals identical" cmp -s "$tmp/out1/tr_reg_000.evals.txt" "$tmp/out2/tr_reg_000.evals.txt"

# 4. --no-cache: built again, identical (deterministic build), cache untouched; DFM_CACHE used.
DFM_CACHE="$tmp/envcache" "$DFM_BIN" precompute "$mesh" --k $K --out "$tmp/out3" --no-cache >"$tmp/o3" 2>&1; rc=$?
check "--no-cache exits 0" [ $rc -eq 0 ]
check "--no-cache builds" grep -q ': built in' "$tmp/o3"
check "--no-cache leaves DFM_CACHE alone" [ ! -e "$tmp/envcache" ]
check "--no-cache: evecs bit-identical (deterministic)" cmp -s "$tmp/out1/tr_reg_000.evecs.npy" "$tmp/out3/tr_reg_000.evecs.npy"
DFM_CACHE="$tmp/envcache" "$DFM_BIN" precompute "$mesh" --k $K >"$tmp/o4" 2>&1; rc=$?
check "DFM_CACHE is the default cache" [ $rc -eq 0 -a "$(ls "$tmp/envcache" 2>/dev/null | wc -l)" -eq 1 ]

# 5. A corrupt cache file: warning, rebuilt, identical outputs.
cf=$(ls "$tmp/cache"/*.ops.safetensors)
$PY -c "import sys; p=sys.argv[1]; b=bytearray(open(p,'rb').read()); b[len(b)//2]^=1; open(p,'wb').write(b)" "$cf"
"$DFM_BIN" precompute "$mesh" --k $K --out "$tmp/out5" --cache "$tmp/cache" >"$tmp/o5" 2>"$tmp/e5"; rc=$?
cat "$tmp/e5"
check "corrupt cache: exits 0" [ $rc -eq 0 ]
check "corrupt cache: warning on stderr" grep -q 'warning: .*checksum' "$tmp/e5"
check "corrupt cache: rebuilt" grep -q 'rebuilt, cached' "$tmp/o5"
check "corrupt cache: outputs identical" cmp -s "$tmp/out1/tr_reg_000.evecs.npy" "$tmp/out5/tr_reg_000.evecs.npy"

# 6. Errors.
expect_rc() {  # rc, pattern (in stderr), args...
  local want=$1 pat=$2; shift 2
  "$DFM_BIN" precompute "$@" >"$tmp/eo" 2>"$tmp/ee"; local got=$?
  if [ $got -eq "$want" ] && grep -q -- "$pat" "$tmp/ee"; then echo "ok: precompute $* -> $got"
  else echo "FAIL: precompute $* -> $got (want $want, stderr matching '$pat'):"; cat "$tmp/ee"; fails=$((fails+1)); fi
}
expect_rc 1 "no_such_mesh.off" "$tmp/no_such_mesh.off" --no-cache
expect_rc 1 "1 of 2 mesh(es) failed" "$tmp/missing.off" "$mesh" --k 8 --no-cache
expect_rc 2 "--k needs an integer in \[1, 100000\] (got 'abc')" "$mesh" --k abc
expect_rc 2 "--k needs an integer in \[1, 100000\] (got '0')" "$mesh" --k 0
expect_rc 2 "--k needs an integer in \[1, 100000\]" "$mesh" --k
expect_rc 2 "unknown option '--frobnicate'" "$mesh" --frobnicate
expect_rc 2 "no mesh given" --k 10
expect_rc 1 "needs more than 100000 vertices" "$mesh" --k 100000 --no-cache
touch "$tmp/afile"
expect_rc 2 "is a file" "$mesh" --out "$tmp/afile" --no-cache
expect_rc 2 "would both write" "$mesh" "$mesh" --out "$tmp/o" --no-cache
# --prune: the old-format file and a stale temporary file go, the cache file stays; with
# --unused-days 0 after aging it, the cache file goes too; other files are never touched.
pc=$tmp/cache
cf=$(ls "$pc" | grep '\.ops\.safetensors$' | head -1)
key=${cf%%.*}
printf 'old' > "$pc/$key.dfmops"
printf 'tmp' > "$pc/$key.ops.safetensors.tmp.AbCdEf"; touch -d '3 hours ago' "$pc/$key.ops.safetensors.tmp.AbCdEf"
printf 'mine' > "$pc/README.txt"; touch -d '1000 days ago' "$pc/README.txt"
"$DFM_BIN" precompute --prune --cache "$pc" >"$tmp/p1" 2>&1; rc=$?
cat "$tmp/p1"
check "--prune without meshes exits 0" [ $rc -eq 0 ]
check "--prune reports 1 old-format, 1 temporary, 0 unused removed, 1 kept" \
  grep -q "removed 1 old-format, 1 temporary and 0 unused file(s), 0.0 MB; kept 1 file(s)" "$tmp/p1"
check "--prune keeps the cache file and other files" [ -f "$pc/$cf" -a -f "$pc/README.txt" ]
check "--prune removed the old format and the stale temporary file" \
  [ ! -e "$pc/$key.dfmops" -a ! -e "$pc/$key.ops.safetensors.tmp.AbCdEf" ]
"$DFM_BIN" precompute "$mesh" --k $K --cache "$pc" >"$tmp/p2" 2>&1
check "a cache hit refreshes the file's time" [ "$(( $(date +%s) - $(stat -c %Y "$pc/$cf") ))" -lt 60 ]
touch -d '10 days ago' "$pc/$cf"
"$DFM_BIN" precompute --prune --unused-days 20 --cache "$pc" >"$tmp/p3" 2>&1
check "--unused-days 20 keeps a file used 10 days ago" [ -f "$pc/$cf" ]
"$DFM_BIN" precompute --prune --unused-days 5 "$mesh" --k $K --cache "$pc" >"$tmp/p4" 2>&1; rc=$?
check "--unused-days 5 removes it, then the mesh is rebuilt and cached" \
  [ $rc -eq 0 ] && grep -q "0 temporary and 1 unused" "$tmp/p4" && grep -q "built, cached" "$tmp/p4" && [ -f "$pc/$cf" ]
check "README.txt in the cache directory is untouched" [ -f "$pc/README.txt" ]
expect_rc 2 "--unused-days needs --prune" "$mesh" --unused-days 3 --cache "$pc"
expect_rc 2 "nothing to prune without a cache" --prune --no-cache
touch "$tmp/notadir"
expect_rc 1 "cannot read the directory" --prune --cache "$tmp/notadir"
"$DFM_BIN" precompute --help >"$tmp/h" 2>&1
check "--help exits 0 with usage" grep -q '^usage: dfm precompute' "$tmp/h"

echo "test_precompute: $fails failure(s)"
[ $fails -eq 0 ]
