"""Loading libdfm and declaring the C functions of include/dfm/*.h for ctypes.

Where libdfm is looked for, in order: the file $DFM_LIBRARY; libdfm.so.0 in the libdir of
`pkg-config dfm` (an install with any prefix, PKG_CONFIG_PATH set); the system's loader path
(ctypes.util.find_library, e.g. after `cmake --install` to /usr/local and ldconfig).
"""
import ctypes
import ctypes.util
import os
import subprocess

c_int_p = ctypes.POINTER(ctypes.c_int)
c_double_p = ctypes.POINTER(ctypes.c_double)
c_float_p = ctypes.POINTER(ctypes.c_float)


class Error(ctypes.Structure):
    """struct DfmError of dfm/common.h."""
    _fields_ = [("failed", ctypes.c_bool), ("msg", ctypes.c_char * 1024)]


def _candidates():
    env = os.environ.get("DFM_LIBRARY")
    if env:
        yield env
        return
    try:
        libdir = subprocess.run(["pkg-config", "--variable=libdir", "dfm"], capture_output=True, text=True,
                                timeout=30).stdout.strip()
        if libdir:
            yield os.path.join(libdir, "libdfm.so.0")
    except (OSError, subprocess.SubprocessError):
        pass
    found = ctypes.util.find_library("dfm")
    if found:
        yield found
    yield "libdfm.so.0"


def load():
    tried = []
    for path in _candidates():
        try:
            lib = ctypes.CDLL(path)
        except OSError as e:
            tried.append(f"{path} ({e})")
            continue
        _declare(lib)
        return lib
    raise ImportError("dfm: libdfm not found (tried " + "; ".join(tried) + "). Install it with "
                      "`cmake --install build/release` (then ldconfig, or PKG_CONFIG_PATH=PREFIX/lib/pkgconfig), "
                      "or set DFM_LIBRARY=/path/to/libdfm.so")


def _declare(lib):
    E = ctypes.POINTER(Error)
    vp = ctypes.c_void_p
    i, d, cp = ctypes.c_int, ctypes.c_double, ctypes.c_char_p
    sigs = {
        "dfm_version": (cp, []),
        "dfm_mesh_read": (vp, [cp, E]),
        "dfm_mesh_from_arrays": (vp, [c_double_p, i, c_int_p, i, E]),
        "dfm_mesh_free": (None, [vp]),
        "dfm_mesh_num_vertices": (i, [vp]),
        "dfm_mesh_num_faces": (i, [vp]),
        "dfm_mesh_vertices": (None, [c_double_p, vp]),
        "dfm_mesh_faces": (None, [c_int_p, vp]),
        "dfm_mesh_normalize": (i, [vp, E]),
        "dfm_mesh_area": (d, [vp]),
        "dfm_laplacian_nnz": (i, [vp, E]),
        "dfm_laplacian": (i, [c_int_p, c_int_p, c_double_p, c_double_p, vp, E]),
        "dfm_eigenbasis": (i, [c_double_p, c_double_p, c_double_p, vp, i, E]),
        "dfm_hks": (i, [c_double_p, c_double_p, c_double_p, i, i, c_double_p, i, E]),
        "dfm_wks": (i, [c_double_p, c_double_p, c_double_p, i, i, i, E]),
        "dfm_pointmap_from_fmap": (i, [c_int_p, c_double_p, i, i, c_double_p, i, i, c_double_p, i, i, E]),
        "dfm_fmap_from_pointmap": (i, [c_double_p, c_int_p, i, i, c_double_p, c_double_p, i, i, c_double_p, i, i,
                                       E]),
        "dfm_zoomout": (i, [c_double_p, c_int_p, c_double_p, i, i, i, c_double_p, c_double_p, i, i, c_double_p, i,
                            i, E]),
        "dfm_model_open": (vp, [cp, E]),
        "dfm_model_free": (None, [vp]),
        "dfm_model_num_features": (i, [vp]),
        "dfm_model_num_eigenpairs": (i, [vp]),
        "dfm_model_features": (i, [c_float_p, vp, vp, i, E]),
        "dfm_match": (i, [c_int_p, vp, vp, vp, i, i, i, E]),
        "dfm_geodesic_error": (i, [c_double_p, c_double_p, c_int_p, i, vp, c_int_p, c_int_p, i, E]),
    }
    for name, (res, args) in sigs.items():
        f = getattr(lib, name)
        f.restype = res
        f.argtypes = args
