// The WTFM layer in the float build (what training runs): the op converts float tensors to
// double, so C and the gradients must agree with a double evaluation of the same float
// inputs (the double kernels of fmap_solve.h with the wavelet kernels of wavelet.h) to
// float rounding of the inputs and outputs.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "autograd/graph.h"
#include "autograd/ops.h"
#include "autograd/params.h"
#include "core/rng.h"
#include "fmap/fmap_solve.h"
#include "fmap/wavelet.h"
#include "fmap/ops/wtfm_layer.h"

static void test_float_layer_matches_double_kernels(void **state) {
    (void)state;
    enum { KK = 30, PP = 64, NF = 5 };
    Rng rng;
    rng_seed(&rng, 12);
    double evx[KK], evy[KK];
    evx[0] = evy[0] = 0;
    for (int i = 1; i < KK; i++) evx[i] = evx[i - 1] + 1 + rng_uniform(&rng), evy[i] = evy[i - 1] + 1 + rng_uniform(&rng);
    ParamSet ps;
    params_init(&ps);
    Tensor *a = params_add(&ps, "A", KK, PP), *b = params_add(&ps, "B", KK, PP);
    assert_true(sizeof(real) == sizeof(float));
    static double ad[KK * PP], bd[KK * PP], w[KK * KK];
    for (int i = 0; i < KK * PP; i++) {
        a->data[i] = (real)rng_normal(&rng), b->data[i] = (real)rng_normal(&rng);
        ad[i] = a->data[i], bd[i] = b->data[i];
    }
    real wf[KK * KK];
    for (int i = 0; i < KK * KK; i++) wf[i] = (real)rng_normal(&rng), w[i] = wf[i];
    static double gx[NF * KK], gy[NF * KK], kyx[KK * KK], kxx[KK * KK], mask[KK * KK];
    DfmError err;
    dfm_error_clear(&err);
    assert_int_equal(fmap_wavelet_filters(gx, evx, KK, evx[KK - 1], NF, &err), 0);
    assert_int_equal(fmap_wavelet_filters(gy, evy, KK, evy[KK - 1], NF, &err), 0);
    fmap_wavelet_kernel(kyx, gx, KK, gy, KK, NF);
    fmap_wavelet_kernel(kxx, gx, KK, gx, KK, NF);
    for (int s = 0; s < 2; s++) {
        WtfmLayerOptions opt = wtfm_layer_default_options();
        opt.solve = s ? WTFM_SOLVE_LSTSQ : WTFM_SOLVE_PAPER;
        opt.fm.mu = 1e-2;
        Graph g;
        graph_init(&g, 0, 1);
        params_zero_grad(&ps);
        Tensor *c = wtfm_layer(&g, a, b, evx, evy, opt);
        assert_non_null(c);
        Tensor *loss = ag_sum(&g, ag_mul(&g, c, graph_const(&g, KK, KK, wf)));
        assert_int_equal(graph_backward(&g, loss), 0);
        // Double reference.
        static double cd[KK * KK], c0[KK * KK], fac[KK * KK * KK], ga[KK * PP], gb[KK * PP], gc0[KK * KK];
        fmap_mask_build(mask, FMAP_MASK_LAPLACIAN, evx, evy, KK, KK, 0.5);
        int bad;
        memset(ga, 0, sizeof ga);
        memset(gb, 0, sizeof gb);
        if (s) {
            assert_int_equal(fmap_solve_rows_filtered(cd, fac, ad, PP, bd, PP, kxx, kyx, mask, opt.fm.mu, KK, KK, PP, 0, &bad), 0);
            assert_int_equal(fmap_solve_rows_filtered_backward(ga, PP, gb, PP, fac, ad, PP, bd, PP, kxx, kyx, cd, w, KK, KK,
                                                               PP, 0), 0);
        } else {
            assert_int_equal(fmap_solve_rows(c0, fac, ad, PP, bd, PP, mask, opt.fm.mu, KK, KK, PP, 0, &bad), 0);
            for (int i = 0; i < KK; i++)
                for (int j = 0; j < KK; j++) {
                    double d = 0;
                    for (int f = 0; f < NF; f++) d += gx[f * KK + j] * gx[f * KK + j];
                    cd[i * KK + j] = c0[i * KK + j] * kyx[i * KK + j] / d;
                    gc0[i * KK + j] = w[i * KK + j] * kyx[i * KK + j] / d;
                }
            assert_int_equal(fmap_solve_rows_backward(ga, PP, gb, PP, fac, ad, PP, bd, PP, c0, gc0, KK, KK, PP, 0), 0);
        }
        double ec = 0, nc = 0, eg = 0, ng = 0;
        for (int i = 0; i < KK * KK; i++) ec = fmax(ec, fabs(c->data[i] - cd[i])), nc = fmax(nc, fabs(cd[i]));
        for (int i = 0; i < KK * PP; i++) {
            eg = fmax(eg, fmax(fabs(a->grad[i] - ga[i]), fabs(b->grad[i] - gb[i])));
            ng = fmax(ng, fmax(fabs(ga[i]), fabs(gb[i])));
        }
        printf("float wtfm layer (%s): max |C - C_double| = %.3g (|C| %.3g), max grad diff %.3g (|grad| %.3g)\n",
               wtfm_solve_name(opt.solve), ec, nc, eg, ng);
        assert_true(ec <= 1e-6 * nc + 1e-7);
        assert_true(eg <= 1e-5 * ng);
        assert_true(ng > 0);
        graph_free(&g);
    }
    params_free(&ps);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_float_layer_matches_double_kernels),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
