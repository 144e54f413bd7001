// OFF and PLY writers (formats documented in mesh_io.h). Both write to a temporary file in
// the destination directory and rename it over the target, so readers never see half a file.
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/atomic_file.h"
#include "geom/mesh_io.h"
#include "geom/mesh_text.h"

// Commits the temp file, or removes it when ok is false (a write failed: errno tells why).
static int finish(AtomicFile *af, const char *path, int ok, DfmError *err) {
    if (!ok) {
        atomic_file_abort(af);  // keeps errno
        return dfm_error_set(err, "%s: write failed (disk full?): %s", path, strerror(errno));
    }
    return atomic_file_commit(af, err);
}

static int check_mesh(const Mesh *m, const char *path, DfmError *err) {
    if (!m || m->nv < 0 || m->nf < 0 || (m->nv > 0 && !m->verts) || (m->nf > 0 && !m->faces))
        return dfm_error_set(err, "%s: cannot write an invalid mesh (missing arrays or negative counts)", path);
    for (int i = 0; i < 3 * m->nf; i++)
        if (m->faces[i] < 0 || m->faces[i] >= m->nv)
            return dfm_error_set(err, "%s: cannot write: face %d has vertex index %d out of range 0..%d", path,
                                 i / 3, m->faces[i], m->nv - 1);
    return 0;
}

int mesh_write_off(const char *path, const Mesh *m, DfmError *err) {
    if (check_mesh(m, path, err)) return -1;
    AtomicFile af;
    if (atomic_file_open(&af, path, "wb", err)) return -1;
    FILE *f = af.f;
    TextLocale loc = text_c_locale_begin();  // '.' decimal point whatever the host locale
    int ok = fprintf(f, "OFF\n%d %d 0\n", m->nv, m->nf) > 0;
    // %.17g is enough digits for strtod to give back the same double.
    for (int v = 0; ok && v < m->nv; v++)
        ok = fprintf(f, "%.17g %.17g %.17g\n", m->verts[3 * v], m->verts[3 * v + 1], m->verts[3 * v + 2]) > 0;
    for (int t = 0; ok && t < m->nf; t++)
        ok = fprintf(f, "3 %d %d %d\n", m->faces[3 * t], m->faces[3 * t + 1], m->faces[3 * t + 2]) > 0;
    text_c_locale_end(loc);
    return finish(&af, path, ok, err);
}

// Little-endian byte images, independent of the host byte order.
static void put_le64(unsigned char *p, double x) {
    uint64_t u;
    memcpy(&u, &x, 8);
    for (int i = 0; i < 8; i++) p[i] = (unsigned char)(u >> (8 * i));
}
static void put_le32(unsigned char *p, int32_t x) {
    uint32_t u = (uint32_t)x;
    for (int i = 0; i < 4; i++) p[i] = (unsigned char)(u >> (8 * i));
}

int mesh_write_ply(const char *path, const Mesh *m, const unsigned char *rgb, DfmError *err) {
    if (check_mesh(m, path, err)) return -1;
    AtomicFile af;
    if (atomic_file_open(&af, path, "wb", err)) return -1;
    FILE *f = af.f;
    int ok = fprintf(f,
                     "ply\nformat binary_little_endian 1.0\ncomment written by dfm\n"
                     "element vertex %d\nproperty double x\nproperty double y\nproperty double z\n%s"
                     "element face %d\nproperty list uchar int vertex_indices\nend_header\n",
                     m->nv,
                     rgb ? "property uchar red\nproperty uchar green\nproperty uchar blue\n" : "", m->nf) > 0;
    unsigned char rec[27];  // one vertex: 3 doubles + 3 colour bytes; one face: 1 + 3 * 4 bytes
    for (int v = 0; ok && v < m->nv; v++) {
        for (int k = 0; k < 3; k++) put_le64(rec + 8 * k, m->verts[3 * v + k]);
        size_t n = 24;
        if (rgb) {
            memcpy(rec + 24, rgb + 3 * (size_t)v, 3);
            n = 27;
        }
        ok = fwrite(rec, 1, n, f) == n;
    }
    for (int t = 0; ok && t < m->nf; t++) {
        rec[0] = 3;
        for (int k = 0; k < 3; k++) put_le32(rec + 1 + 4 * k, m->faces[3 * t + k]);
        ok = fwrite(rec, 1, 13, f) == 13;
    }
    return finish(&af, path, ok, err);
}
