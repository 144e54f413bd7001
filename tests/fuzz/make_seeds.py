#!/usr/bin/python3
# Generates the seed inputs of the fuzz targets that read files other than meshes
# (tests/fuzz/seeds/<target>/; the mesh targets are seeded with tests/data/meshes and
# tests/data/malformed). Small valid files of each format, and a few near misses. The files
# are committed; rerun after editing: /usr/bin/python3 tests/fuzz/make_seeds.py
import json
import os
import struct

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
SEEDS = os.path.join(HERE, "seeds")


def out(target, name, data):
    d = os.path.join(SEEDS, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


# ---- .vts: the first byte picks the vertex bound of fuzz_vts (0: none, 1: 1, 2: 10, 3: 5000)
out("vts", "plain", b"\x02" + b"1\n2\n3\n10\n")
out("vts", "comments_crlf", b"\x03" + b"# ids\r\n5 6 7\r\n\r\n4999 # last\r\n")
out("vts", "zero_based", b"\x02" + b"0\n1\n")
out("vts", "beyond", b"\x01" + b"1\n2\n")
out("vts", "garbage", b"\x00" + b"1\n2x\n")

# ---- .npy
def npy(arr, version=(1, 0), fortran=False):
    import io
    b = io.BytesIO()
    np.lib.format.write_array(b, np.asfortranarray(arr) if fortran else arr, version=version)
    return b.getvalue()

out("npy", "f64_2d.npy", npy(np.arange(6, dtype="<f8").reshape(2, 3)))
out("npy", "f32_1d.npy", npy(np.arange(4, dtype="<f4")))
out("npy", "f64_be.npy", npy(np.arange(4, dtype=">f8").reshape(2, 2)))
out("npy", "fortran.npy", npy(np.arange(6, dtype="<f8").reshape(3, 2), fortran=True))
out("npy", "scalar.npy", npy(np.array(3.5)))
out("npy", "v2.npy", npy(np.zeros((1, 2)), version=(2, 0)))
out("npy", "empty.npy", npy(np.zeros((0, 3))))
out("npy", "int.npy", npy(np.arange(3, dtype="<i4")))
out("npy", "truncated.npy", npy(np.arange(6, dtype="<f8"))[:-5])

# ---- pairs files (names known to fuzz_pairs: a b c demo_00 demo_01 tr_reg_080 x.y #)
out("pairs", "plain.txt", "a b\nb c\n")
out("pairs", "comments.txt", "# pairs\ndemo_00 demo_01  # one\n\r\ntr_reg_080 a\r\n")
out("pairs", "self_and_repeat.txt", "a a\na b\nb a\na b\n")
out("pairs", "unknown.txt", "a nope\n")
out("pairs", "three.txt", "a b c\n")

# ---- configs (configs/*.yaml are seeds too)
out("config", "small.yaml", "data:\n  dir: demo\nmodel:\n  width: 8\n  input: wks\nfmap:\n  k: 8\n"
                           "eval:\n  zoomout: \"10:20\"\ntrain:\n  seed: 18446744073709551615\n  augment: no\n")
out("config", "flow.yaml", "{model: {width: 8, k_eig: 16}, fmap: {k: 4, mask: resolvent}}\n")
out("config", "bad_key.yaml", "model:\n  widht: 3\n")
out("config", "tab.yaml", "model:\n  width: 8\n\twidth: 3\n")
out("config", "anchors.yaml", "model: &m\n  width: 8\nfmap:\n  k: 4\n")
out("config", "quoted.yaml", "data:\n  dir: 'a \"b\" \\\\ c'\n  cache_dir: \"x\\ty\"\n")

# ---- safetensors checkpoints for the fuzz model: "w" (2, 3) and "b" (1, 3), F32, with or
# without Adam moments and RNG words; no dfm.checksum (fuzz_safetensors checks the layer
# above without it), plus files as other tools write them.
def safetensors(tensors, meta):
    header, blobs, off = {}, [], 0
    for name, dtype, shape, raw in tensors:
        header[name] = {"dtype": dtype, "shape": list(shape), "data_offsets": [off, off + len(raw)]}
        blobs.append(raw)
        off += len(raw)
    if meta is not None:
        header["__metadata__"] = meta
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    return struct.pack("<Q", len(h)) + h + b"".join(blobs)

f32 = lambda n, s=1.0: struct.pack("<%df" % n, *[s * (i + 1) for i in range(n)])
model = [("w", "F32", (2, 3), f32(6)), ("b", "F32", (1, 3), f32(3))]
moments = [("optim.m.w", "F32", (2, 3), f32(6, 0.1)), ("optim.v.w", "F32", (2, 3), f32(6, 0.01)),
           ("optim.m.b", "F32", (1, 3), f32(3, 0.1)), ("optim.v.b", "F32", (1, 3), f32(3, 0.01))]
rng = [("rng.state", "U64", (8,), struct.pack("<8Q", *range(1, 9)))]
meta = {"format": "dfm.checkpoint.1", "dtype": "F32", "step": "12", "optim.step": "12", "threads": "2",
        "config": "model:\n  width: 8\n"}
out("safetensors", "weights.safetensors", safetensors(model, {"format": "dfm.checkpoint.1", "dtype": "F32", "step": "0"}))
out("safetensors", "training.safetensors", safetensors(model + moments + rng, meta))
out("safetensors", "other_tool.safetensors",
    safetensors([("x", "F64", (2,), struct.pack("<2d", 1, 2)), ("y", "I64", (1, 1), struct.pack("<q", 7)),
                  ("z", "U8", (3,), b"abc"), ("e", "I32", (0, 4), b"")], {"note": "\u00e9\\n\"q\""}))
out("safetensors", "no_meta.safetensors", safetensors(model, None))
out("safetensors", "wrong_shape.safetensors", safetensors([("w", "F32", (3, 2), f32(6)), model[1]], meta))
out("safetensors", "truncated.safetensors", safetensors(model + moments, meta)[:-7])

# ---- operator cache files (fuzz_op_cache: first byte = mode; 3 = take key/V/F/K from the
# header and rewrite both checksums). A triangle (V 3, F 1) with K 2, and a 4-vertex strip.
def op_cache(nv, nf, k, rows, key="0000000000001234", version="2"):
    # A safetensors file in the operator cache's layout (geom/op_cache.h), without the
    # dfm.checksum entry: fuzz_op_cache's mode bit 1 adds a matching one.
    def csr(rows):
        rp, ci, va = [0], [], []
        for r in rows:
            for c in r:
                ci.append(c)
                va.append(0.5)
            rp.append(len(ci))
        return rp, ci, va
    i32 = lambda v: struct.pack("<%di" % len(v), *v)
    f64 = lambda v: struct.pack("<%dd" % len(v), *v)
    mats = [csr(rows), csr(rows), csr(rows)]
    t = [("area", "F64", (1,), f64([1.0])), ("mass", "F64", (nv,), f64([1.0 / nv] * nv))]
    t += [("L.rowptr", "I32", (nv + 1,), i32(mats[0][0])), ("L.colind", "I32", (len(mats[0][1]),), i32(mats[0][1])),
          ("L.val", "F64", (len(mats[0][2]),), f64(mats[0][2]))]
    t += [("evals", "F64", (k,), f64(range(k))), ("evecs", "F64", (nv, k), f64([0.1] * (nv * k))),
          ("frames", "F64", (nv, 9), f64([0.0] * (9 * nv)))]
    for g, m in zip(("gradX", "gradY"), mats[1:]):
        t += [(g + ".rowptr", "I32", (nv + 1,), i32(m[0])), (g + ".colind", "I32", (len(m[1]),), i32(m[1])),
              (g + ".val", "F64", (len(m[2]),), f64(m[2]))]
    meta = {"format": "dfm operators", "format_version": version, "key": key, "nv": str(nv), "nf": str(nf),
            "k": str(k), "normalized": "1"}
    return safetensors(t, meta)

for old in ("triangle_fixed", "strip_fixed", "triangle_raw", "triangle_key_only", "truncated"):
    p = os.path.join(SEEDS, "op_cache", old)
    if os.path.exists(p):
        os.remove(p)  # the binary format of version 1
tri = op_cache(3, 1, 2, [[0, 1, 2], [0, 1, 2], [0, 1, 2]])
strip = op_cache(4, 2, 3, [[0, 1, 2], [0, 1, 2, 3], [0, 1, 2, 3], [1, 2, 3]])
out("op_cache", "triangle_fixed", b"\x03" + tri)
out("op_cache", "strip_fixed", b"\x03" + strip)
out("op_cache", "triangle_raw", b"\x00" + tri)
out("op_cache", "triangle_key_only", b"\x01" + tri)
out("op_cache", "truncated", b"\x03" + strip[:-9])
out("op_cache", "unsorted_fixed", b"\x03" + op_cache(3, 1, 2, [[0, 2, 1], [0, 1, 2], [0, 1, 2]]))
out("op_cache", "version1_fixed", b"\x03" + op_cache(3, 1, 2, [[0, 1, 2], [0, 1, 2], [0, 1, 2]], version="1"))
out("op_cache", "old_format", b"\x03" + b"DFMOPS\r\n" + struct.pack("<IIII", 1, 128, 0x01020304, 1) + b"\0" * 112)
print("seeds written under", SEEDS)
