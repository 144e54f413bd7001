"""The Python package against independent computations (numpy cotan Laplacian, scipy eigsh, the
HKS formula) and against the dfm program (the same maps, byte for byte)."""
import os
import pathlib
import subprocess

import numpy as np
import pytest
import scipy.sparse
import scipy.sparse.linalg

import dfm

ROOT = pathlib.Path(__file__).resolve().parents[2]


def bumpy_torus(n=60, m=30, seed=1):
    """A closed torus mesh (n m vertices, 2 n m faces) with a smooth random radial bump, so that no
    eigenvalue is multiple (the rotational symmetries are broken)."""
    rng = np.random.default_rng(seed)
    u = 2 * np.pi * np.arange(n) / n
    v = 2 * np.pi * np.arange(m) / m
    U, W = np.meshgrid(u, v, indexing="ij")
    c = rng.normal(size=6)
    r = 0.4 * (1 + 0.15 * (c[0] * np.cos(U) + c[1] * np.sin(2 * U) + c[2] * np.cos(W + U) + c[3] * np.sin(3 * W)
                           + c[4] * np.cos(2 * U - W) + c[5] * np.sin(U + 2 * W)) / 3)
    R = 1 + 0.2 * np.cos(U + 0.3)
    V = np.stack([(R + r * np.cos(W)) * np.cos(U), (R + r * np.cos(W)) * np.sin(U), r * np.sin(W)], -1).reshape(-1, 3)
    idx = lambda i, j: (i % n) * m + (j % m)
    F = []
    for i in range(n):
        for j in range(m):
            a, b, cc, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            F += [(a, b, cc), (a, cc, d)]
    return V, np.array(F, dtype=np.int32)


def cotan_laplacian(V, F):
    """Independent numpy cotangent stiffness (L_ij = -(cot a + cot b) / 2) and lumped mass."""
    n = V.shape[0]
    rows, cols, vals = [], [], []
    mass = np.zeros(n)
    for k in range(3):
        i, j, o = F[:, k], F[:, (k + 1) % 3], F[:, (k + 2) % 3]
        e1, e2 = V[i] - V[o], V[j] - V[o]
        cot = np.einsum("ij,ij->i", e1, e2) / np.linalg.norm(np.cross(e1, e2), axis=1)
        rows += [i, j]
        cols += [j, i]
        vals += [-cot / 2, -cot / 2]
    area = np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1) / 2
    for k in range(3):
        np.add.at(mass, F[:, k], area / 3)
    L = scipy.sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    L = L - scipy.sparse.diags(np.asarray(L.sum(axis=1)).ravel())
    return L.tocsr(), mass


def read_off(path):
    """A plain OFF reader (FAUST_r's files: 'OFF', counts, vertices, triangles)."""
    tok = open(path).read().split()
    assert tok[0] == "OFF"
    nv, nf = int(tok[1]), int(tok[2])
    V = np.array(tok[4:4 + 3 * nv], dtype=np.float64).reshape(nv, 3)
    F = np.array(tok[4 + 3 * nv:4 + 3 * nv + 4 * nf], dtype=np.int64).reshape(nf, 4)[:, 1:]
    return V, F


def test_read_mesh_equals_a_plain_reader(faust):
    path = faust / "off" / "tr_reg_080.off"
    V, F = dfm.read_mesh(path)
    V0, F0 = read_off(path)
    assert V.dtype == np.float64 and V.shape == V0.shape and F.dtype == np.int32 and F.shape == F0.shape
    assert np.array_equal(V, V0) and np.array_equal(F, F0)
    assert dfm.read_mesh(str(path))[0].shape == V.shape  # str and PathLike


def test_laplacian_equals_numpy():
    V, F = bumpy_torus()
    L, mass = dfm.laplacian(V, F)
    L0, mass0 = cotan_laplacian(V, F)
    assert abs(L - L0).max() < 1e-12 * abs(L0).max()
    assert np.allclose(mass, mass0, rtol=1e-13, atol=0)
    assert abs(L - L.T).max() == 0  # exactly symmetric


def test_eigenbasis_equals_scipy():
    V, F = dfm.normalize(*bumpy_torus())
    assert abs(np.linalg.norm(np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]]), axis=1).sum() / 2 - 1) < 1e-12
    k = 30
    evals, evecs, mass = dfm.eigenbasis(V, F, k)
    assert evals.shape == (k,) and evecs.shape == (V.shape[0], k) and mass.shape == (V.shape[0],)
    L, M = cotan_laplacian(V, F)
    ref_vals, ref_vecs = scipy.sparse.linalg.eigsh(L.tocsc(), k=k, M=scipy.sparse.diags(M).tocsc(), sigma=-1e-8,
                                                   which="LM", tol=1e-12)
    order = np.argsort(ref_vals)
    ref_vals, ref_vecs = ref_vals[order], ref_vecs[:, order]
    assert abs(evals[0]) < 1e-9
    assert np.allclose(evals[1:], ref_vals[1:], rtol=1e-8, atol=0)
    G = evecs.T @ (M[:, None] * evecs)
    assert abs(G - np.eye(k)).max() < 1e-9  # M-orthonormal
    gaps = np.minimum(np.diff(ref_vals, prepend=-np.inf), np.diff(ref_vals, append=np.inf)) / np.maximum(ref_vals, 1)
    # Each column is an eigenvector of the numpy L (residual relative to lambda M phi) ...
    res = np.linalg.norm(L @ evecs - M[:, None] * evecs * evals, axis=0) / np.linalg.norm(M[:, None] * evecs, axis=0)
    assert np.all(res[1:] < 1e-7 * evals[1:]) and res[0] < 1e-7
    # ... and, where the eigenvalue is well separated from its neighbours, scipy's up to sign.
    simple = gaps > 1e-3
    assert simple.sum() >= 10
    dots = np.abs(np.einsum("vi,v,vi->i", evecs, M, ref_vecs))
    assert np.all(dots[simple] > 1 - 1e-8)
    # Sign convention: the entry of largest magnitude of each eigenvector is positive.
    assert np.all(evecs[np.abs(evecs).argmax(axis=0), np.arange(k)] > 0)


def test_hks_and_wks():
    V, F = dfm.normalize(*bumpy_torus(40, 20))
    evals, evecs, mass = dfm.eigenbasis(V, F, 20)
    t = np.logspace(-2, 0, 16)
    h = dfm.hks(evals, evecs)  # default times
    ref = (evecs ** 2) @ np.exp(-np.outer(evals, t))
    assert h.shape == (V.shape[0], 16) and np.allclose(h, ref, rtol=1e-10, atol=0)
    assert np.allclose(dfm.hks(evals, evecs, t[:3]), ref[:, :3], rtol=1e-10, atol=0)
    w = dfm.wks(evals, evecs, 50)
    assert w.shape == (V.shape[0], 50) and np.all(w >= 0)
    assert np.allclose(mass @ w, 1, atol=1e-9)  # each energy's WKS has unit integral


def test_fmap_pointmap_roundtrip():
    V, F = dfm.normalize(*bumpy_torus(40, 20))
    evals, evecs, mass = dfm.eigenbasis(V, F, 20)
    ident = np.arange(V.shape[0])
    C = dfm.fmap_from_pointmap(ident, evecs, evecs, mass)
    assert np.allclose(C, np.eye(20), atol=1e-9)
    assert np.array_equal(dfm.pointmap_from_fmap(C, evecs, evecs), ident)
    C1, p2p = dfm.zoomout(C[:10, :10], evecs, evecs, 20, step=5, mass_src=mass)
    assert C1.shape == (20, 20) and np.array_equal(p2p, ident)


def cli_map(dfm_bin, tmp_path, *args):
    out = tmp_path / "cli.map"
    r = subprocess.run([dfm_bin, "match", *map(str, args), "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out.read_bytes(), r.stdout


def as_bytes(p2p):
    return "".join(f"{v}\n" for v in p2p).encode()


def test_match_with_model_equals_dfm_match(faust, dfm_bin, checkpoint, tmp_path):
    src, tgt = faust / "off" / "tr_reg_081.off", faust / "off" / "tr_reg_082.off"
    ref, _ = cli_map(dfm_bin, tmp_path, src, tgt, "--model", checkpoint)
    model = dfm.Model(checkpoint)
    p2p = dfm.match(src, tgt, model=model)
    assert p2p.dtype == np.int64 and p2p.shape == (5001,)
    assert as_bytes(p2p) == ref
    assert as_bytes(dfm.match(dfm.read_mesh(src), dfm.read_mesh(tgt), model=str(checkpoint))) == ref  # (V, F)
    assert np.array_equal(dfm.match(tgt, tgt, model=model, cache=False), np.arange(5000))  # itself: identity
    gs, gt = dfm.read_vts(faust / "corres" / "tr_reg_081.vts"), dfm.read_vts(faust / "corres" / "tr_reg_082.vts")
    mean, errors = dfm.geodesic_error(p2p, tgt, gs, gt)
    assert errors.shape == gs.shape and 0.3 < mean < 4 and abs(errors.mean() * 100 - mean) < 1e-9


def test_match_axiomatic_and_geodesic_error_equal_dfm_match(faust, dfm_bin, tmp_path):
    src, tgt = faust / "off" / "tr_reg_083.off", faust / "off" / "tr_reg_084.off"
    vs, vt = faust / "corres" / "tr_reg_083.vts", faust / "corres" / "tr_reg_084.vts"
    ref, out = cli_map(dfm_bin, tmp_path, src, tgt, "--zoomout", "35:60", "--gt", vs, vt)
    p2p = dfm.match(src, tgt, zoomout=(35, 60))
    assert as_bytes(p2p) == ref
    mean, _ = dfm.geodesic_error(p2p, tgt, dfm.read_vts(vs), dfm.read_vts(vt))
    assert f"mean geodesic error x100: {mean:.4f}" in out


def test_model_features(faust, checkpoint):
    model = dfm.Model(checkpoint)
    V, F = dfm.read_mesh(faust / "off" / "tr_reg_080.off")
    f = model.features(V, F)
    assert f.dtype == np.float32 and f.shape == (V.shape[0], model.num_features) and np.isfinite(f).all()
    assert np.array_equal(f, model.features(V, F, cache=False))  # cached operators: the same numbers
    assert np.array_equal(f, model.features(faust / "off" / "tr_reg_080.off"))
    # Computed on the unit-area copy: a scaled mesh gives the same features up to float rounding
    # (measured 1.3e-4 of the largest, 5.2, on tr_reg_080).
    assert np.abs(model.features(V * 3.0, F) - f).max() < 1e-3 * np.abs(f).max()
    assert model.num_eigenpairs == 128


def test_errors_carry_the_message(tmp_path, checkpoint):
    junk = tmp_path / "junk.off"
    junk.write_text("not a mesh\n")
    with pytest.raises(dfm.DfmError, match="junk.off"):
        dfm.read_mesh(junk)
    with pytest.raises(dfm.DfmError, match="junk.off"):
        dfm.Model(junk)
    V, F = bumpy_torus(20, 10)
    with pytest.raises(dfm.DfmError, match="out of range|index"):
        dfm.eigenbasis(V, F + 1000, 5)
    with pytest.raises(dfm.DfmError, match="zoomout"):
        dfm.match((V, F), (V, F), zoomout=(50, 10))
    with pytest.raises(dfm.DfmError, match="expected shape"):
        dfm.eigenbasis(V[:, :2], F, 5)
    with pytest.raises(dfm.DfmError, match="need 1 <= k"):
        dfm.eigenbasis(V, F, V.shape[0])
    small = bumpy_torus(10, 8)  # 80 vertices, fewer than the model's 128 eigenpairs
    with pytest.raises(dfm.DfmError, match="vertices"):
        dfm.match(small, small, model=dfm.Model(checkpoint))


def test_readme_example(faust, checkpoint, tmp_path):
    """The README's "Use from Python" example runs as written (in a directory with the two meshes
    and the checkpoint under the names it uses)."""
    text = (ROOT / "README.md").read_text()
    marker = "<!-- python-example: tested by python/tests/test_dfm.py -->"
    assert marker in text
    block = text.split(marker, 1)[1].split("```python\n", 1)[1].split("```", 1)[0]
    (tmp_path / "checkpoints").mkdir()
    os.symlink(checkpoint, tmp_path / "checkpoints" / checkpoint.name)
    os.symlink(faust / "off" / "tr_reg_081.off", tmp_path / "a.off")
    os.symlink(faust / "off" / "tr_reg_082.off", tmp_path / "b.off")
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        scope = {}
        exec(compile(block, "README.md", "exec"), scope)
    finally:
        os.chdir(cwd)
    assert scope["p2p"].shape == (5001,) and scope["evecs"].shape == (5001, 30)
