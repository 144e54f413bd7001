// real_gemm_mt (gemm_mt.h): the threaded split against one plain BLAS call, for every
// transpose combination, splits by rows (tall C) and by columns (wide C), beta 0 and 1,
// strided operands, 1 and 2 threads; and the split helpers' contract.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "autograd/gemm_mt.h"
#include "core/rng.h"

static void fill(real *d, size_t n, Rng *rng) {
    for (size_t i = 0; i < n; i++) d[i] = (real)(2 * rng_uniform(rng) - 1);
}

static void test_matches_one_call(void **state) {
    (void)state;
    Rng rng;
    rng_seed(&rng, 1);
    // {M, N, K}: tall (split by rows, with a ragged end), wide (split by columns), small.
    const int shapes[3][3] = {{1037, 96, 70}, {40, 600, 300}, {9, 7, 5}};
    for (int s = 0; s < 3; s++)
        for (int ta = 0; ta < 2; ta++)
            for (int tb = 0; tb < 2; tb++)
                for (int beta = 0; beta < 2; beta++)
                    for (int threads = 1; threads <= 2; threads++) {
                        int M = shapes[s][0], N = shapes[s][1], K = shapes[s][2];
                        int lda = (ta ? M : K) + 3, ldb = (tb ? K : N) + 5, ldc = N + 2;
                        size_t na = (size_t)(ta ? K : M) * lda, nb = (size_t)(tb ? N : K) * ldb,
                               nc = (size_t)M * ldc;
                        real *A = malloc(sizeof(real) * na), *B = malloc(sizeof(real) * nb);
                        real *C0 = malloc(sizeof(real) * nc), *C1 = malloc(sizeof(real) * nc);
                        fill(A, na, &rng);
                        fill(B, nb, &rng);
                        fill(C0, nc, &rng);
                        memcpy(C1, C0, sizeof(real) * nc);
                        omp_set_num_threads(threads);
                        real_gemm_1(ta, tb, M, N, K, (real)0.75, A, lda, B, ldb, (real)beta, C0, ldc);
                        real_gemm_mt(ta, tb, M, N, K, (real)0.75, A, lda, B, ldb, (real)beta, C1, ldc);
                        // Each entry by one call: equal up to rounding (the BLAS may block
                        // a column slice's inner products differently; one thread: bits).
                        double worst = 0;
                        for (int i = 0; i < M; i++)
                            for (int j = 0; j < ldc; j++) {
                                size_t q = (size_t)i * ldc + j;
                                double d = fabs((double)C0[q] - (double)C1[q]);
                                if (j >= N) assert_true(d == 0);  // padding untouched
                                worst = fmax(worst, d / (1 + fabs((double)C0[q])));
                            }
                        if (threads == 1) assert_true(worst == 0);
                        assert_true(worst <= 1e-5);
                        free(A);
                        free(B);
                        free(C0);
                        free(C1);
                    }
    omp_set_num_threads(2);
}

static void test_split_helpers(void **state) {
    (void)state;
    for (int n = 1; n < 300; n += 7)
        for (int T = 1; T <= 4; T++) {
            assert_int_equal(gemm_mt_split(n, 0, T), 0);
            assert_int_equal(gemm_mt_split(n, T, T), n);
            for (int t = 0; t < T; t++) {
                int a = gemm_mt_split(n, t, T), b = gemm_mt_split(n, t + 1, T);
                assert_true(a <= b);
                assert_int_equal(a % 16, 0);
            }
        }
    omp_set_num_threads(2);
    assert_int_equal(gemm_mt_threads(100, 1000, 64), 1);       // small work: one call
    assert_int_equal(gemm_mt_threads(100000000, 100, 64), 1);  // too narrow to split
    assert_true(gemm_mt_threads(100000000, 1000, 64) == omp_get_max_threads());
    int inside = 0;
#pragma omp parallel num_threads(2)
    {
#pragma omp single
        inside = gemm_mt_threads(100000000, 1000, 64);
    }
    if (omp_get_max_threads() > 1) assert_int_equal(inside, 1);  // nested: one thread
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_matches_one_call),
        cmocka_unit_test(test_split_helpers),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
