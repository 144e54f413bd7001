// The coupling loss (coupling.h): value against a direct dense formula, gradient checks of
// C and both feature tensors (sampled and full vertex sets, through the FM layer as well),
// zero loss for the exact map of a vertex-permuted copy, and the clear errors.
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <lapacke.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "autograd/gradcheck.h"
#include "autograd/graph.h"
#include "autograd/ops.h"
#include "autograd/params.h"
#include "core/rng.h"
#include "fmap/ops/coupling.h"
#include "fmap/ops/fmap_layer.h"
#include "random_basis.h"

typedef struct Case {
    CouplingShape src, tgt;
    double tau;
    int through_layer;  // 1: C = fmap_layer(A, B) from spectral features, inputs f_src, f_tgt only
    const double *ev_src, *ev_tgt;
} Case;

static Tensor *coupling_fn(Graph *g, Tensor *const *in, int n_in, void *ctx) {
    Case *cs = ctx;
    if (!cs->through_layer) {
        (void)n_in;
        return fmap_loss_coupling(g, in[0], in[1], in[2], &cs->src, &cs->tgt, cs->tau);
    }
    // A = Φᵀ M F on both shapes, then C_src→tgt from the FM layer.
    int k = cs->src.basis.ld, P = in[0]->cols;
    Tensor *em[2];
    const CouplingShape *sh[2] = {&cs->src, &cs->tgt};
    for (int t = 0; t < 2; t++) {
        const FmapBasis *b = &sh[t]->basis;
        em[t] = graph_tensor(g, b->nv, k, "em");
        for (int v = 0; v < b->nv; v++)
            for (int q = 0; q < k; q++) em[t]->data[v * k + q] = b->mass[v] * b->evecs[v * b->ld + q];
    }
    (void)P;
    Tensor *a = ag_matmul(g, em[0], in[0], 1, 0), *b = ag_matmul(g, em[1], in[1], 1, 0);
    FmapLayerOptions o = fmap_layer_default_options();
    Tensor *c = fmap_layer(g, a, b, cs->ev_src, cs->ev_tgt, o);
    return fmap_loss_coupling(g, c, in[0], in[1], &cs->src, &cs->tgt, cs->tau);
}

// L by the definition, dense: all-pairs softmax over the src sample, residual on the tgt sample.
static double coupling_direct(const double *c, const double *fs, const double *ft, int P, const Case *cs) {
    int k = cs->src.basis.ld, n = cs->tgt.n, s = cs->src.n;
    double loss = 0;
    for (int i = 0; i < n; i++) {
        int vi = cs->tgt.samples[i];
        double logits[64], mx = -1e300, z = 0, ni = 0;
        for (int d = 0; d < P; d++) ni += ft[vi * P + d] * ft[vi * P + d];
        for (int j = 0; j < s; j++) {
            int vj = cs->src.samples[j];
            double dot = 0, nj = 0;
            for (int d = 0; d < P; d++) dot += ft[vi * P + d] * fs[vj * P + d], nj += fs[vj * P + d] * fs[vj * P + d];
            logits[j] = dot / sqrt(ni * nj) / cs->tau;
            mx = fmax(mx, logits[j]);
        }
        for (int j = 0; j < s; j++) z += exp(logits[j] - mx);
        double ss = 0;
        for (int q = 0; q < k; q++) {
            double lhs = 0, rhs = 0;
            for (int l = 0; l < k; l++) lhs += cs->tgt.basis.evecs[vi * k + l] * c[l * k + q];
            for (int j = 0; j < s; j++) rhs += exp(logits[j] - mx) / z * cs->src.basis.evecs[cs->src.samples[j] * k + q];
            ss += (lhs - rhs) * (lhs - rhs);
        }
        loss += cs->tgt.basis.mass[vi] * ss;
    }
    return loss * cs->tgt.basis.nv / n;
}

typedef struct Fixture {
    int nv, k, P;
    double *phs, *ms, *pht, *mt;
    int *samp_s, *samp_t;
} Fixture;

static void fixture_make(Fixture *fx, int nv, int k, int P, int ns, int nt, Rng *rng) {
    fx->nv = nv, fx->k = k, fx->P = P;
    fx->phs = malloc(sizeof(double) * nv * k), fx->ms = malloc(sizeof(double) * nv);
    fx->pht = malloc(sizeof(double) * nv * k), fx->mt = malloc(sizeof(double) * nv);
    fx->samp_s = malloc(sizeof(int) * nv), fx->samp_t = malloc(sizeof(int) * nv);
    random_basis(fx->phs, fx->ms, nv, k, rng);
    random_basis(fx->pht, fx->mt, nv, k, rng);
    assert_int_equal(fmap_coupling_sample(fx->samp_s, nv, ns, rng), ns < nv ? ns : nv);
    assert_int_equal(fmap_coupling_sample(fx->samp_t, nv, nt, rng), nt < nv ? nt : nv);
}

static void fixture_free(Fixture *fx) {
    free(fx->phs), free(fx->ms), free(fx->pht), free(fx->mt), free(fx->samp_s), free(fx->samp_t);
}

static Case case_of(const Fixture *fx, int ns, int nt, double tau) {
    Case cs = {.src = {{.nv = fx->nv, .ld = fx->k, .evecs = fx->phs, .mass = fx->ms}, fx->samp_s,
                       ns < fx->nv ? ns : fx->nv},
               .tgt = {{.nv = fx->nv, .ld = fx->k, .evecs = fx->pht, .mass = fx->mt}, fx->samp_t,
                       nt < fx->nv ? nt : fx->nv},
               .tau = tau};
    return cs;
}

static void test_value_and_gradcheck(void **state) {
    (void)state;
    // (samples src, samples tgt, tau): sampled on both sides, every vertex, a sharp softmax.
    const int cases[3][2] = {{20, 15}, {40, 40}, {25, 30}};
    const double taus[3] = {0.5, 0.2, 0.07};
    for (int t = 0; t < 3; t++) {
        Rng rng;
        rng_seed(&rng, 11 + t);
        Fixture fx;
        fixture_make(&fx, 40, 6, 5, cases[t][0], cases[t][1], &rng);
        Case cs = case_of(&fx, cases[t][0], cases[t][1], taus[t]);
        ParamSet ps;
        params_init(&ps);
        Tensor *c = params_add(&ps, "c", fx.k, fx.k);
        Tensor *fs = params_add(&ps, "fs", fx.nv, fx.P), *ft = params_add(&ps, "ft", fx.nv, fx.P);
        for (int i = 0; i < fx.k * fx.k; i++) c->data[i] = (i % (fx.k + 1) == 0) + 0.3 * rng_normal(&rng);
        for (int i = 0; i < fx.nv * fx.P; i++) fs->data[i] = rng_normal(&rng), ft->data[i] = rng_normal(&rng);

        Graph g;
        graph_init(&g, 0, 1);
        Tensor *in[3] = {c, fs, ft};
        Tensor *l = coupling_fn(&g, in, 3, &cs);
        assert_non_null(l);
        double direct = coupling_direct(c->data, fs->data, ft->data, fx.P, &cs);
        printf("coupling case %d: value %.12g, direct %.12g\n", t, l->data[0], direct);
        assert_true(fabs(l->data[0] - direct) <= 1e-10 * fabs(direct));
        graph_free(&g);

        GradcheckOptions o = gradcheck_default_options();
        o.rtol = 1e-6;
        GradcheckResult res;
        DfmError err;
        dfm_error_clear(&err);
        int rc = gradcheck(coupling_fn, in, 3, &cs, o, &res, &err);
        printf("gradcheck coupling case %d: %d checked, max abs err %.3g (worst analytic %.6g numeric %.6g)\n", t,
               res.n_checked, res.max_abs_err, res.worst_analytic, res.worst_numeric);
        if (rc) fprintf(stderr, "%s\n", err.msg);
        assert_int_equal(rc, 0);
        // Each input got a real gradient, and only the sampled feature rows got one.
        for (int i = 0; i < 3; i++) {
            double gn = 0;
            for (size_t j = 0; j < tensor_numel(in[i]); j++) gn += fabs(in[i]->grad[j]);
            assert_true(gn > 1e-6);
        }
        if (cs.src.n < fx.nv) {
            char *hit = calloc(fx.nv, 1);
            for (int j = 0; j < cs.src.n; j++) hit[cs.src.samples[j]] = 1;
            for (int v = 0; v < fx.nv; v++)
                if (!hit[v])
                    for (int d = 0; d < fx.P; d++) assert_true(fs->grad[v * fx.P + d] == 0.0);
            free(hit);
        }
        params_free(&ps);
        fixture_free(&fx);
    }
}

// The whole chain: features → spectral projections → FM layer → coupling, differentiated
// in the features only (C then depends on them too).
static void test_gradcheck_through_layer(void **state) {
    (void)state;
    Rng rng;
    rng_seed(&rng, 21);
    Fixture fx;
    fixture_make(&fx, 40, 6, 8, 30, 25, &rng);
    Case cs = case_of(&fx, 30, 25, 0.2);
    double evs[6], evt[6];
    evs[0] = evt[0] = 0;
    for (int i = 1; i < 6; i++) evs[i] = evs[i - 1] + 1 + rng_uniform(&rng), evt[i] = evt[i - 1] + 1 + rng_uniform(&rng);
    cs.through_layer = 1, cs.ev_src = evs, cs.ev_tgt = evt;
    ParamSet ps;
    params_init(&ps);
    Tensor *fs = params_add(&ps, "fs", fx.nv, fx.P), *ft = params_add(&ps, "ft", fx.nv, fx.P);
    for (int i = 0; i < fx.nv * fx.P; i++) fs->data[i] = rng_normal(&rng), ft->data[i] = rng_normal(&rng);
    Tensor *in[2] = {fs, ft};
    GradcheckOptions o = gradcheck_default_options();
    o.rtol = 1e-6;
    GradcheckResult res;
    DfmError err;
    dfm_error_clear(&err);
    int rc = gradcheck(coupling_fn, in, 2, &cs, o, &res, &err);
    printf("gradcheck coupling through the FM layer: %d checked, max abs err %.3g\n", res.n_checked, res.max_abs_err);
    if (rc) fprintf(stderr, "%s\n", err.msg);
    assert_int_equal(rc, 0);
    params_free(&ps);
    fixture_free(&fx);
}

// tgt = src with its vertices permuted (tgt vertex i is src vertex perm[i]): with the exact
// map C = I and distinct features the sharp soft map is the permutation and L vanishes; a
// wrong C (a sign flip of one basis function) is penalised.
static void test_permuted_copy(void **state) {
    (void)state;
    int nv = 60, k = 8, P = 16;
    Rng rng;
    rng_seed(&rng, 3);
    double *phs = malloc(sizeof(double) * nv * k), *ms = malloc(sizeof(double) * nv);
    double *pht = malloc(sizeof(double) * nv * k), *mt = malloc(sizeof(double) * nv);
    int *perm = malloc(sizeof(int) * nv), *all = malloc(sizeof(int) * nv);
    random_basis(phs, ms, nv, k, &rng);
    for (int i = 0; i < nv; i++) perm[i] = i, all[i] = i;
    rng_shuffle_int(&rng, perm, nv);
    for (int i = 0; i < nv; i++) {
        mt[i] = ms[perm[i]];
        for (int q = 0; q < k; q++) pht[i * k + q] = phs[perm[i] * k + q];
    }
    ParamSet ps;
    params_init(&ps);
    Tensor *c = params_add(&ps, "c", k, k);
    Tensor *fs = params_add(&ps, "fs", nv, P), *ft = params_add(&ps, "ft", nv, P);
    for (int i = 0; i < nv * P; i++) fs->data[i] = rng_normal(&rng);
    for (int i = 0; i < nv; i++)
        for (int d = 0; d < P; d++) ft->data[i * P + d] = fs->data[perm[i] * P + d];
    for (int i = 0; i < k * k; i++) c->data[i] = (i % (k + 1) == 0);
    CouplingShape src = {.basis = {.nv = nv, .ld = k, .evecs = phs, .mass = ms}, .samples = all, .n = nv},
                  tgt = {.basis = {.nv = nv, .ld = k, .evecs = pht, .mass = mt}, .samples = all, .n = nv};
    Graph g;
    graph_init(&g, 0, 1);
    Tensor *l = fmap_loss_coupling(&g, c, fs, ft, &src, &tgt, 0.01);
    assert_non_null(l);
    double exact = l->data[0];
    c->data[3 * k + 3] = -1;
    graph_reset(&g);
    l = fmap_loss_coupling(&g, c, fs, ft, &src, &tgt, 0.01);
    double flipped = l->data[0];
    printf("permuted copy: L(exact) %.3g, L(one basis function flipped) %.3g\n", exact, flipped);
    assert_true(exact < 1e-8);
    assert_true(flipped > 1.0);  // ‖2 φ_3‖²_M = 4
    graph_free(&g);
    params_free(&ps);
    free(phs), free(ms), free(pht), free(mt), free(perm), free(all);
}

static void test_errors(void **state) {
    (void)state;
    Rng rng;
    rng_seed(&rng, 4);
    Fixture fx;
    fixture_make(&fx, 20, 4, 3, 10, 10, &rng);
    ParamSet ps;
    params_init(&ps);
    Tensor *c = params_add(&ps, "c", 4, 4), *fs = params_add(&ps, "fs", 20, 3), *ft = params_add(&ps, "ft", 20, 3);
    Tensor *bad_c = params_add(&ps, "bad_c", 4, 3), *narrow = params_add(&ps, "narrow", 20, 2);
    for (int i = 0; i < 60; i++) fs->data[i] = 1 + i, ft->data[i] = 2 + i;
    Graph g;
    graph_init(&g, 0, 1);
    struct {
        const char *expect;
        int which;
    } cases[] = {{"square", 0}, {"same width", 1}, {"tau", 2}, {"zero", 3}, {"samples", 4}};
    for (int t = 0; t < 5; t++) {
        graph_reset(&g);
        Case cs = case_of(&fx, 10, 10, t == 2 ? 0.0 : 0.1);
        int saved = fx.samp_s[0];
        if (t == 4) fx.samp_s[0] = 99;
        if (t == 3)
            for (int d = 0; d < 3; d++) fs->data[fx.samp_s[0] * 3 + d] = 0;
        Tensor *l = fmap_loss_coupling(&g, t == 0 ? bad_c : c, fs, t == 1 ? narrow : ft, &cs.src, &cs.tgt, cs.tau);
        assert_null(l);
        assert_true(g.err.failed);
        printf("error case %d: %s\n", t, g.err.msg);
        assert_non_null(strstr(g.err.msg, cases[t].expect));
        fx.samp_s[0] = saved;
    }
    graph_free(&g);
    params_free(&ps);
    fixture_free(&fx);
}

static void test_sample(void **state) {
    (void)state;
    Rng rng;
    rng_seed(&rng, 9);
    int idx[100];
    for (int rep = 0; rep < 50; rep++) {
        int n = fmap_coupling_sample(idx, 100, 37, &rng);
        assert_int_equal(n, 37);
        char seen[100] = {0};
        for (int i = 0; i < n; i++) {
            assert_true(idx[i] >= 0 && idx[i] < 100);
            assert_int_equal(seen[idx[i]], 0);
            seen[idx[i]] = 1;
        }
    }
    assert_int_equal(fmap_coupling_sample(idx, 100, 500, &rng), 100);
    for (int i = 0; i < 100; i++) assert_int_equal(idx[i], i);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sample),
        cmocka_unit_test(test_value_and_gradcheck),
        cmocka_unit_test(test_gradcheck_through_layer),
        cmocka_unit_test(test_permuted_copy),
        cmocka_unit_test(test_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
