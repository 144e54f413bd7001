// geom/shape_prepare.h, the one way from a mesh file to its operators: geom_shape_read is
// mesh_read + mesh_normalize and geom_shape_from_mesh gives the same bytes; the spectrum-only
// build has exactly the spectrum of the full build; through the cache a miss, a hit and a
// spectrum-only hit give exactly the bytes of a build without it, and the cache file is the
// one op_cache_load_or_build names; geom_operators_copy is deep and exact; K ≥ V is an error.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "geom/mesh_io.h"
#include "geom/shape_prepare.h"
#include "geom/shapes.h"
#include "operators_asserts.h"

enum { K = 10 };

static char g_root[512];

static void spectrum_only(const Operators *o) {
    assert_non_null(o->mass);
    assert_non_null(o->evecs);
    assert_null(o->frames);
    assert_null(o->L.rowptr);
    assert_null(o->gradX.rowptr);
    assert_null(o->gradY.rowptr);
}

typedef struct Fixture {
    Mesh raw;        // a torus moved and scaled, as a file would hold it
    char path[700];  // raw written as OFF
    Mesh mesh;       // geom_shape_read of path
    Operators all;   // geom_operators_build of mesh
} Fixture;

static int setup(void **state) {
    Fixture *fx = calloc(1, sizeof *fx);
    DfmError err = {0};
    const char *t = getenv("TMPDIR");
    snprintf(g_root, sizeof g_root, "%s/dfm_test_shape_prepare_%ld", t && *t ? t : "/tmp", (long)getpid());
    if (!fx || mkdir(g_root, 0755) || shapes_torus(&fx->raw, 16, 9, 2.0, 0.7, &err)) return -1;
    const double R[9] = {1, 0, 0, 0, 0.6, -0.8, 0, 0.8, 0.6}, tr[3] = {0.3, -1.2, 4.0};
    shapes_transform(&fx->raw, R, tr, 3.5);
    snprintf(fx->path, sizeof fx->path, "%s/torus.off", g_root);
    if (mesh_write_off(fx->path, &fx->raw, &err)) return -1;
    if (geom_shape_read(&fx->mesh, NULL, fx->path, &err)) return -1;
    if (geom_operators_build(&fx->mesh, K, &fx->all, &err)) return -1;
    *state = fx;
    return 0;
}

static int teardown(void **state) {
    Fixture *fx = *state;
    geom_operators_free(&fx->all);
    mesh_free(&fx->mesh), mesh_free(&fx->raw);
    free(fx);
    char cmd[700];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", g_root);
    return system(cmd) == 0 ? 0 : -1;
}

static void same_mesh(const Mesh *a, const Mesh *b) {
    assert_int_equal(a->nv, b->nv);
    assert_int_equal(a->nf, b->nf);
    assert_memory_equal(a->verts, b->verts, sizeof(double) * 3 * a->nv);
    assert_memory_equal(a->faces, b->faces, sizeof(int) * 3 * a->nf);
}

static void test_read_is_read_then_normalise(void **state) {
    Fixture *fx = *state;
    DfmError err = {0};
    Mesh m = {0}, c = {0};
    MeshNormalization n1, n2;
    assert_int_equal(mesh_read(fx->path, &m, &err), 0);
    assert_int_equal(mesh_normalize(&m, &n1, &err), 0);
    same_mesh(&m, &fx->mesh);
    assert_true(fabs(mesh_area(&fx->mesh) - 1.0) < 1e-12);
    // From memory: the mesh as read gives the same bytes and the same transform.
    Mesh r = {0};
    assert_int_equal(mesh_read(fx->path, &r, &err), 0);
    assert_int_equal(geom_shape_from_mesh(&c, &n2, &r, "torus", &err), 0);
    same_mesh(&c, &fx->mesh);
    assert_memory_equal(&n1, &n2, sizeof n1);
    mesh_free(&m), mesh_free(&c), mesh_free(&r);
    // A missing file: the error names it, the mesh stays empty.
    char missing[800];
    snprintf(missing, sizeof missing, "%s/none.off", g_root);
    assert_int_equal(geom_shape_read(&m, NULL, missing, &err), -1);
    assert_non_null(strstr(err.msg, "none.off"));
    assert_null(m.verts);
}

static void test_spectrum_equals_full_build(void **state) {
    Fixture *fx = *state;
    DfmError err = {0};
    Operators s;
    ShapeOpsInfo info;
    ShapeOpsOptions o = {.k = K, .cache = NULL, .parts = OPERATORS_SPECTRUM};
    assert_int_equal(geom_shape_operators(&s, &info, &fx->mesh, &o, &err), 0);
    assert_int_equal(info.status, OP_CACHE_DISABLED);
    assert_same_spectrum(&s, &fx->all);
    spectrum_only(&s);
    assert_true(info.build.ms_frames == 0 && info.build.ms_grad == 0);
    geom_operators_free(&s);
    o.parts = OPERATORS_ALL;
    assert_int_equal(geom_shape_operators(&s, NULL, &fx->mesh, &o, &err), 0);
    assert_same_operators(&s, &fx->all);
    // geom_operators_keep_spectrum drops exactly the rest; a copy is deep and exact.
    Operators c;
    assert_int_equal(geom_operators_copy(&c, &s, &err), 0);
    assert_ptr_not_equal(c.evecs, s.evecs);
    assert_same_operators(&c, &fx->all);
    geom_operators_keep_spectrum(&c);
    spectrum_only(&c);
    assert_same_spectrum(&c, &fx->all);
    Operators c2;
    assert_int_equal(geom_operators_copy(&c2, &c, &err), 0);
    spectrum_only(&c2);
    assert_same_spectrum(&c2, &fx->all);
    geom_operators_free(&s), geom_operators_free(&c), geom_operators_free(&c2);
}

static void test_cache_gives_the_build(void **state) {
    Fixture *fx = *state;
    DfmError err = {0};
    char dir[800], path[1000];
    snprintf(dir, sizeof dir, "%s/cache", g_root);
    OpCacheConfig cc;
    op_cache_default_config(&cc);
    cc.dir = dir;
    assert_int_equal(op_cache_path(&cc, &fx->mesh, K, path, sizeof path, &err), 0);
    ShapeOpsOptions o = {.k = K, .cache = &cc, .parts = OPERATORS_SPECTRUM};
    Operators s;
    ShapeOpsInfo info;
    // A miss builds everything, stores it, and returns the spectrum.
    assert_int_equal(geom_shape_operators(&s, &info, &fx->mesh, &o, &err), 0);
    assert_int_equal(info.status, OP_CACHE_MISS);
    assert_int_equal(access(path, F_OK), 0);
    spectrum_only(&s);
    assert_same_spectrum(&s, &fx->all);
    geom_operators_free(&s);
    // Hits: the spectrum, and everything, byte for byte the build's.
    assert_int_equal(geom_shape_operators(&s, &info, &fx->mesh, &o, &err), 0);
    assert_int_equal(info.status, OP_CACHE_HIT);
    spectrum_only(&s);
    assert_same_spectrum(&s, &fx->all);
    geom_operators_free(&s);
    o.parts = OPERATORS_ALL;
    assert_int_equal(geom_shape_operators(&s, &info, &fx->mesh, &o, &err), 0);
    assert_int_equal(info.status, OP_CACHE_HIT);
    assert_same_operators(&s, &fx->all);
    geom_operators_free(&s);
    // The same file as op_cache_load_or_build's: it reads it as a hit.
    OpCacheStatus st;
    assert_int_equal(op_cache_load_or_build(&cc, &fx->mesh, K, &s, &st, &err), 0);
    assert_int_equal(st, OP_CACHE_HIT);
    geom_operators_free(&s);
    // Disabled: built, nothing read.
    cc.enabled = 0;
    assert_int_equal(geom_shape_operators(&s, &info, &fx->mesh, &o, &err), 0);
    assert_int_equal(info.status, OP_CACHE_DISABLED);
    assert_same_operators(&s, &fx->all);
    geom_operators_free(&s);
}

static void test_too_many_eigenpairs(void **state) {
    Fixture *fx = *state;
    DfmError err = {0};
    Operators s;
    ShapeOpsOptions o = {.k = fx->mesh.nv, .parts = OPERATORS_SPECTRUM};
    assert_int_equal(geom_shape_operators(&s, NULL, &fx->mesh, &o, &err), -1);
    assert_non_null(strstr(err.msg, "eigenpairs requested"));
    assert_null(s.mass);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_read_is_read_then_normalise),
        cmocka_unit_test(test_spectrum_equals_full_build),
        cmocka_unit_test(test_cache_gives_the_build),
        cmocka_unit_test(test_too_many_eigenpairs),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
