"""dfm: deep functional maps for dense correspondences between non-rigid 3D shapes.

numpy arrays in and out, over libdfm (include/dfm/*.h) through ctypes. Meshes are given as a
path (OFF, OBJ, PLY) or as a pair (V, F): V float64 (n, 3), F int (m, 3) 0-based. Every failure
raises dfm.DfmError carrying libdfm's message (which names the file, line or value).

    import dfm
    V, F = dfm.read_mesh("a.off")
    evals, evecs, mass = dfm.eigenbasis(V, F, 30)
    p2p = dfm.match("a.off", "b.ply", model=dfm.Model("checkpoints/faust_r_unsupervised.safetensors"))

Not thread-safe (the eigensolver keeps global state): call dfm from one thread at a time.
"""
import ctypes
import os

import numpy as np

from . import _lib

__version__ = "0.1.0"
__all__ = ["DfmError", "Model", "read_mesh", "normalize", "laplacian", "eigenbasis", "hks", "wks",
           "pointmap_from_fmap", "fmap_from_pointmap", "zoomout", "match", "geodesic_error", "read_vts",
           "library_version"]

_C = _lib.load()
NO_CACHE = 1  # DFM_NO_CACHE of dfm/common.h


class DfmError(RuntimeError):
    """A libdfm call failed; str(e) is its DfmError message."""


def _call(fn, *args):
    """Calls fn(*args, &err); raises DfmError on failure. Returns fn's result."""
    err = _lib.Error()
    res = fn(*args, ctypes.byref(err))
    if err.failed or (fn.restype is ctypes.c_int and res < 0) or (fn.restype is ctypes.c_void_p and not res):
        msg = err.msg.decode("utf-8", "replace") if err.failed else f"{fn.__name__} failed"
        raise DfmError(msg)
    return res


def _ptr(a, ctype):
    return a.ctypes.data_as(ctypes.POINTER(ctype))


def _f64(a, name, shape=None):
    a = np.ascontiguousarray(a, dtype=np.float64)
    if shape is not None and (a.ndim != len(shape) or any(s is not None and a.shape[i] != s
                                                          for i, s in enumerate(shape))):
        raise DfmError(f"{name}: expected shape {tuple('n' if s is None else s for s in shape)}, got {a.shape}")
    return a


def _i32(a, name, shape=None):
    a = np.asarray(a)
    if a.size and not np.issubdtype(a.dtype, np.integer):
        raise DfmError(f"{name}: expected integers, got {a.dtype}")
    if a.size and (a.min() < np.iinfo(np.int32).min or a.max() > np.iinfo(np.int32).max):
        raise DfmError(f"{name}: values beyond int32")
    a = np.ascontiguousarray(a, dtype=np.int32)
    if shape is not None and (a.ndim != len(shape) or any(s is not None and a.shape[i] != s
                                                          for i, s in enumerate(shape))):
        raise DfmError(f"{name}: expected shape {tuple('n' if s is None else s for s in shape)}, got {a.shape}")
    return a


class _Mesh:
    """An owned DfmMesh handle."""

    def __init__(self, mesh):
        if isinstance(mesh, (str, bytes, os.PathLike)):
            self.h = _call(_C.dfm_mesh_read, os.fsencode(mesh))
        else:
            try:
                V, F = mesh
            except (TypeError, ValueError):
                raise DfmError("a mesh is a path or a pair (V, F)") from None
            V = _f64(V, "V", (None, 3))
            F = _i32(F, "F", (None, 3))
            self.h = _call(_C.dfm_mesh_from_arrays, _ptr(V, ctypes.c_double), V.shape[0], _ptr(F, ctypes.c_int),
                           F.shape[0])
        self.nv = _C.dfm_mesh_num_vertices(self.h)

    def arrays(self):
        V = np.empty((self.nv, 3), dtype=np.float64)
        F = np.empty((_C.dfm_mesh_num_faces(self.h), 3), dtype=np.int32)
        _C.dfm_mesh_vertices(_ptr(V, ctypes.c_double), self.h)
        _C.dfm_mesh_faces(_ptr(F, ctypes.c_int), self.h)
        return V, F

    def __del__(self):
        if getattr(self, "h", None):
            _C.dfm_mesh_free(self.h)
            self.h = None


def library_version():
    """The version of the loaded libdfm ("MAJOR.MINOR.PATCH")."""
    return _C.dfm_version().decode()


def read_mesh(path):
    """Reads an OFF, OBJ or PLY mesh (validated: see include/dfm/mesh.h).

    Returns (V float64 (n, 3), F int32 (m, 3)), vertices in file order, faces 0-based.
    """
    return _Mesh(path).arrays()


def normalize(V, F):
    """V centred (area-weighted centroid) and scaled to unit total area, dfm's units. Returns (V', F)."""
    m = _Mesh((V, F))
    _call(_C.dfm_mesh_normalize, m.h)
    return m.arrays()


def laplacian(V, F):
    """The cotangent Laplacian (stiffness, PSD) and the lumped mass of the mesh as given.

    Returns (L scipy.sparse.csr_matrix (n, n), mass float64 (n,)). Needs scipy.
    """
    import scipy.sparse
    m = _Mesh((V, F))
    nnz = _call(_C.dfm_laplacian_nnz, m.h)
    indptr = np.empty(m.nv + 1, dtype=np.int32)
    indices = np.empty(nnz, dtype=np.int32)
    data = np.empty(nnz, dtype=np.float64)
    mass = np.empty(m.nv, dtype=np.float64)
    _call(_C.dfm_laplacian, _ptr(indptr, ctypes.c_int), _ptr(indices, ctypes.c_int), _ptr(data, ctypes.c_double),
          _ptr(mass, ctypes.c_double), m.h)
    return scipy.sparse.csr_matrix((data, indices, indptr), shape=(m.nv, m.nv)), mass


def eigenbasis(V, F, k):
    """The k smallest eigenpairs of L phi = lambda M phi on the mesh as given (normalize() first for
    dfm's units). Returns (evals (k,) ascending, evecs (n, k) M-orthonormal columns, mass (n,))."""
    m = _Mesh((V, F)) if not isinstance(V, _Mesh) else V
    k = int(k)
    if k < 1 or k >= m.nv:
        raise DfmError(f"eigenbasis: k = {k} eigenpairs of a mesh with {m.nv} vertices: need 1 <= k < n")
    evals = np.empty(k, dtype=np.float64)
    evecs = np.empty((m.nv, k), dtype=np.float64)
    mass = np.empty(m.nv, dtype=np.float64)
    _call(_C.dfm_eigenbasis, _ptr(evals, ctypes.c_double), _ptr(evecs, ctypes.c_double), _ptr(mass, ctypes.c_double),
          m.h, k)
    return evals, evecs, mass


def _basis(evals, evecs):
    evecs = _f64(evecs, "evecs", (None, None))
    evals = _f64(evals, "evals", (evecs.shape[1],))
    return evals, evecs


def hks(evals, evecs, times=16):
    """Heat kernel signature (n, T): times an int T (dfm's logspace(-2, 0, T)) or an array of times."""
    evals, evecs = _basis(evals, evecs)
    n, k = evecs.shape
    if np.isscalar(times):
        nt, tp = int(times), None
    else:
        t = _f64(times, "times", (None,))
        nt, tp = t.shape[0], _ptr(t, ctypes.c_double)
    out = np.empty((n, max(nt, 0)), dtype=np.float64)
    _call(_C.dfm_hks, _ptr(out, ctypes.c_double), _ptr(evals, ctypes.c_double), _ptr(evecs, ctypes.c_double), n, k,
          tp, nt)
    return out


def wks(evals, evecs, n_energies=100):
    """Wave kernel signature (n, E) with E log-normal energies (pyFM's auto_WKS parameters)."""
    evals, evecs = _basis(evals, evecs)
    n, k = evecs.shape
    out = np.empty((n, max(int(n_energies), 0)), dtype=np.float64)
    _call(_C.dfm_wks, _ptr(out, ctypes.c_double), _ptr(evals, ctypes.c_double), _ptr(evecs, ctypes.c_double), n, k,
          int(n_energies))
    return out


def pointmap_from_fmap(C, evecs_src, evecs_tgt):
    """The point map src -> tgt, int64 (n_src,), of C (k_src, k_tgt) taking coefficients on tgt to src
    (the first k_src / k_tgt columns of each basis are used)."""
    C = _f64(C, "C", (None, None))
    es = _f64(evecs_src, "evecs_src", (None, None))
    et = _f64(evecs_tgt, "evecs_tgt", (None, None))
    out = np.empty(es.shape[0], dtype=np.int32)
    _call(_C.dfm_pointmap_from_fmap, _ptr(out, ctypes.c_int), _ptr(C, ctypes.c_double), C.shape[0], C.shape[1],
          _ptr(es, ctypes.c_double), es.shape[0], es.shape[1], _ptr(et, ctypes.c_double), et.shape[0], et.shape[1])
    return out.astype(np.int64)


def fmap_from_pointmap(p2p, evecs_src, evecs_tgt, mass_src=None, k_src=None, k_tgt=None):
    """C (k_src, k_tgt) = Phi_src^+ Phi_tgt[p2p]: with mass_src the M-orthogonal projection, else least squares."""
    es = _f64(evecs_src, "evecs_src", (None, None))
    et = _f64(evecs_tgt, "evecs_tgt", (None, None))
    p2p = _i32(p2p, "p2p", (es.shape[0],))
    ks = es.shape[1] if k_src is None else int(k_src)
    kt = et.shape[1] if k_tgt is None else int(k_tgt)
    mp = None
    if mass_src is not None:
        mass_src = _f64(mass_src, "mass_src", (es.shape[0],))
        mp = _ptr(mass_src, ctypes.c_double)
    C = np.empty((max(ks, 0), max(kt, 0)), dtype=np.float64)
    _call(_C.dfm_fmap_from_pointmap, _ptr(C, ctypes.c_double), _ptr(p2p, ctypes.c_int), ks, kt,
          _ptr(es, ctypes.c_double), mp, es.shape[0], es.shape[1], _ptr(et, ctypes.c_double), et.shape[0], et.shape[1])
    return C


def zoomout(C_init, evecs_src, evecs_tgt, k_final, step=1, mass_src=None):
    """ZoomOut from C_init (k0, k0) to k_final. Returns (C (k1, k1), p2p int64 (n_src,))."""
    C_init = _f64(C_init, "C_init", (None, None))
    if C_init.shape[0] != C_init.shape[1]:
        raise DfmError(f"zoomout: C_init must be square, got {C_init.shape}")
    es = _f64(evecs_src, "evecs_src", (None, None))
    et = _f64(evecs_tgt, "evecs_tgt", (None, None))
    k1 = int(k_final)
    mp = None
    if mass_src is not None:
        mass_src = _f64(mass_src, "mass_src", (es.shape[0],))
        mp = _ptr(mass_src, ctypes.c_double)
    C = np.empty((max(k1, 0), max(k1, 0)), dtype=np.float64)
    p2p = np.empty(es.shape[0], dtype=np.int32)
    _call(_C.dfm_zoomout, _ptr(C, ctypes.c_double), _ptr(p2p, ctypes.c_int), _ptr(C_init, ctypes.c_double),
          C_init.shape[0], k1, int(step), _ptr(es, ctypes.c_double), mp, es.shape[0], es.shape[1],
          _ptr(et, ctypes.c_double), et.shape[0], et.shape[1])
    return C, p2p.astype(np.int64)


class Model:
    """A trained dfm model (a checkpoint of dfm train, e.g. checkpoints/faust_r_unsupervised.safetensors)."""

    def __init__(self, path):
        self.path = os.fspath(path)
        self.h = _call(_C.dfm_model_open, os.fsencode(path))
        self.num_features = _C.dfm_model_num_features(self.h)
        self.num_eigenpairs = _C.dfm_model_num_eigenpairs(self.h)

    def features(self, V, F=None, cache=True):
        """Per-vertex network features float32 (n, P) of the mesh (V, F) (or a path as V), computed on
        a copy scaled to unit area; operators from the operator cache unless cache=False."""
        m = _Mesh(V if F is None else (V, F))
        out = np.empty((m.nv, self.num_features), dtype=np.float32)
        _call(_C.dfm_model_features, _ptr(out, ctypes.c_float), self.h, m.h, 0 if cache else NO_CACHE)
        return out

    def close(self):
        if getattr(self, "h", None):
            _C.dfm_model_free(self.h)
            self.h = None

    def __del__(self):
        self.close()


def _zoomout_range(zoomout):
    if zoomout is None:
        return -1, -1
    if zoomout is False or (isinstance(zoomout, str) and zoomout == "none"):
        return 0, 0
    if isinstance(zoomout, str):
        try:
            k0, k1 = (int(x) for x in zoomout.split(":"))
        except ValueError:
            raise DfmError(f"zoomout: expected 'K0:K1', 'none', (K0, K1) or None, got {zoomout!r}") from None
        return k0, k1
    try:
        k0, k1 = zoomout
        return int(k0), int(k1)
    except (TypeError, ValueError):
        raise DfmError(f"zoomout: expected 'K0:K1', 'none', (K0, K1) or None, got {zoomout!r}") from None


def match(src, tgt, model=None, zoomout=None, cache=True):
    """The point map src -> tgt, int64 (n_src,): the tgt vertex of each src vertex, as `dfm match SRC TGT
    [--model CKPT] [--zoomout K0:K1] --out MAP` writes it (the same code, the same numbers).

    src, tgt: a path or a pair (V, F). model: None (axiomatic: WKS + functional map), a Model or a
    checkpoint path. zoomout: None (dfm match's default: with a model its eval.zoomout, without
    none), 'none' or False, or (K0, K1) / 'K0:K1'. cache=False: no operator cache.
    """
    k0, k1 = _zoomout_range(zoomout)
    if model is not None and not isinstance(model, Model):
        model = Model(model)
    ms = _Mesh(src)
    mt = _Mesh(tgt)
    out = np.empty(ms.nv, dtype=np.int32)
    _call(_C.dfm_match, _ptr(out, ctypes.c_int), ms.h, mt.h, model.h if model is not None else None, k0, k1,
          0 if cache else NO_CACHE)
    return out.astype(np.int64)


def geodesic_error(p2p, tgt, gt_src, gt_tgt):
    """The mean geodesic error x100 of a point map src -> tgt against ground truth gt_src[i] <-> gt_tgt[i]
    (0-based vertex ids), as `dfm match --gt` reports it. tgt: a path or (V, F).

    Returns (mean_x100, errors float64 (n,) per point, not x100).
    """
    mt = _Mesh(tgt)
    p2p = _i32(p2p, "p2p", (None,))
    gs = _i32(gt_src, "gt_src", (None,))
    gt = _i32(gt_tgt, "gt_tgt", (gs.shape[0],))
    mean = ctypes.c_double(0)
    errors = np.empty(gs.shape[0], dtype=np.float64)
    _call(_C.dfm_geodesic_error, ctypes.byref(mean), _ptr(errors, ctypes.c_double), _ptr(p2p, ctypes.c_int),
          p2p.shape[0], mt.h, _ptr(gs, ctypes.c_int), _ptr(gt, ctypes.c_int), gs.shape[0])
    return mean.value, errors


def read_vts(path):
    """Ground-truth correspondences of a .vts file (1-based vertex ids, one per line) as int64, 0-based."""
    ids = np.loadtxt(os.fspath(path), dtype=np.int64, ndmin=1, comments="#")
    if ids.size and ids.min() < 1:
        raise DfmError(f"{os.fspath(path)}: .vts ids are 1-based; found {ids.min()}")
    return ids - 1
