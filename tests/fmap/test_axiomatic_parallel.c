// The axiomatic pipeline run on several pairs at once (OpenMP over pairs, as
// `bench/run axiomatic_faust --threads 2`) gives exactly the maps of the serial run, and the
// per-shape ZoomOut clusters give exactly the maps of ZoomOut without them (brute force).
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "fmap/axiomatic.h"
#include "test_util.h"

static const char *g_data;
static int sanitizer(void) { return getenv("DFM_SANITIZER") != NULL; }

enum { NS = 3, NP = 3 };

static void test_parallel_pairs_equal_serial(void **state) {
    (void)state;
    char p[4096];
    DfmError err = {0};
    AxiomaticShapeParams sp = fmap_axiomatic_shape_defaults();
    const int k0 = sanitizer() ? 20 : 35, k1 = sanitizer() ? 40 : 60;
    sp.k_eig = k1, sp.wks_k = k0, sp.ops_k = k0;
    AxiomaticShape s[NS];
    const char *names[NS] = {"FAUST_r/off/tr_reg_080.off", "FAUST_r/off/tr_reg_081.off", "FAUST_r/off/tr_reg_086.off"};
    for (int i = 0; i < NS; i++)
        assert_int_equal(fmap_axiomatic_shape_load(&s[i], test_path(p, sizeof p, g_data, names[i]), &sp, &err), 0);
    assert_int_equal(s[0].clusters.n, s[0].ops.nv);  // built per shape by default
    const int pairs[NP][2] = {{0, 2}, {1, 2}, {0, 1}};
    AxiomaticParams fp = fmap_axiomatic_defaults();
    fp.k = k0;
    ZoomOutParams zo = {.k_init = k0, .k_final = k1, .step = 5};
    int *ser[NP], *par[NP], *brute[NP];
    for (int q = 0; q < NP; q++) {
        const int nv = s[pairs[q][0]].ops.nv;
        ser[q] = malloc(sizeof(int) * nv), par[q] = malloc(sizeof(int) * nv), brute[q] = malloc(sizeof(int) * nv);
        assert_int_equal(fmap_axiomatic_match(ser[q], NULL, &s[pairs[q][0]], &s[pairs[q][1]], &fp, &zo, NULL, &err), 0);
    }
    int failed = 0;
#pragma omp parallel for num_threads(2) schedule(dynamic, 1) reduction(+ : failed)
    for (int q = 0; q < NP; q++) {
        DfmError e = {0};
        failed += fmap_axiomatic_match(par[q], NULL, &s[pairs[q][0]], &s[pairs[q][1]], &fp, &zo, NULL, &e) != 0;
    }
    assert_int_equal(failed, 0);
    ZoomOutParams zb = zo;
    zb.brute_force = 1;
    for (int q = 0; q < NP; q++) {
        const int nv = s[pairs[q][0]].ops.nv;
        assert_memory_equal(par[q], ser[q], sizeof(int) * nv);
        assert_int_equal(fmap_axiomatic_match(brute[q], NULL, &s[pairs[q][0]], &s[pairs[q][1]], &fp, &zb, NULL, &err), 0);
        assert_memory_equal(brute[q], ser[q], sizeof(int) * nv);
        free(ser[q]), free(par[q]), free(brute[q]);
    }
    for (int i = 0; i < NS; i++) fmap_axiomatic_shape_free(&s[i]);
}

int main(void) {
    g_data = test_data_dir_or_skip();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parallel_pairs_equal_serial),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
