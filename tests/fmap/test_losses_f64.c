// Functional-map losses (losses.h): values against direct formulas, gradient checks of every
// term (and of the SURFMNet total through the FM layer down to the per-vertex features),
// and the exact map of a shape and its vertex-permuted copy giving zero penalties.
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
#include "fmap/fmap_gt.h"
#include "fmap/ops/fmap_layer.h"
#include "fmap/ops/losses.h"
#include "fmap/ops/multiplication_operators.h"
#include "random_basis.h"

static int sanitizer(void) { return getenv("DFM_SANITIZER") != NULL; }

// ---- direct values -------------------------------------------------------------------------

static double frob2_of_product_minus_identity(const double *a, int ta, const double *b, int k) {
    double s = 0;
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) {
            double acc = 0;
            for (int l = 0; l < k; l++) acc += (ta ? a[l * k + i] : a[i * k + l]) * b[l * k + j];
            acc -= i == j;
            s += acc * acc;
        }
    return s;
}

static void test_values_match_formulas(void **state) {
    (void)state;
    int k = 7, nv = 60, p = 5;
    Rng rng;
    rng_seed(&rng, 3);
    double cxy[49], cyx[49], gt[49], evx[7], evy[7];
    for (int i = 0; i < k * k; i++) cxy[i] = rng_normal(&rng), cyx[i] = rng_normal(&rng), gt[i] = rng_normal(&rng);
    evx[0] = evy[0] = 0;
    for (int i = 1; i < k; i++) evx[i] = evx[i - 1] + 1 + rng_uniform(&rng), evy[i] = evy[i - 1] + 1 + rng_uniform(&rng);
    double *phx = malloc(sizeof(double) * nv * k), *mx = malloc(sizeof(double) * nv);
    double *phy = malloc(sizeof(double) * nv * k), *my = malloc(sizeof(double) * nv);
    double *fx = malloc(sizeof(double) * nv * p), *fy = malloc(sizeof(double) * nv * p);
    random_basis(phx, mx, nv, k, &rng);
    random_basis(phy, my, nv, k, &rng);
    for (int i = 0; i < nv * p; i++) fx[i] = rng_normal(&rng), fy[i] = rng_normal(&rng);

    Graph g;
    graph_init(&g, 0, 1);
    Tensor *txy = graph_const(&g, k, k, cxy), *tyx = graph_const(&g, k, k, cyx);
    double bij = frob2_of_product_minus_identity(cxy, 0, cyx, k) + frob2_of_product_minus_identity(cyx, 0, cxy, k);
    double orth = frob2_of_product_minus_identity(cxy, 1, cxy, k) + frob2_of_product_minus_identity(cyx, 1, cyx, k);
    double s = fmax(evx[k - 1], evy[k - 1]), lap = 0, sup = 0;
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) {
            // (C Λx − Λy C)_ij and (C_yx Λy − Λx C_yx)_ij
            double e1 = cxy[i * k + j] * (evx[j] - evy[i]) / s, e2 = cyx[i * k + j] * (evy[j] - evx[i]) / s;
            lap += e1 * e1 + e2 * e2;
            sup += (cxy[i * k + j] - gt[i * k + j]) * (cxy[i * k + j] - gt[i * k + j]);
        }
    assert_true(fabs(fmap_loss_bijectivity(&g, txy, tyx)->data[0] - bij) < 1e-10 * bij);
    assert_true(fabs(fmap_loss_orthogonality(&g, txy, tyx)->data[0] - orth) < 1e-10 * orth);
    assert_true(fabs(fmap_loss_laplacian_commutativity(&g, txy, tyx, evx, evy, 0)->data[0] - lap) < 1e-10 * lap);
    assert_true(fabs(fmap_loss_supervised(&g, txy, gt)->data[0] - sup) < 1e-10 * sup);
    // Raw eigenvalues with scale = 1: s² times larger.
    assert_true(fabs(fmap_loss_laplacian_commutativity(&g, txy, tyx, evx, evy, 1)->data[0] - lap * s * s) <
                1e-10 * lap * s * s);

    // Multiplication operators and descriptor commutativity against dense formulas.
    int cols[3] = {4, 0, 4};
    Tensor *ox = fmap_multiplication_operators(&g, graph_const(&g, nv, p, fx), phx, k, mx, k, cols, 3);
    Tensor *oy = fmap_multiplication_operators(&g, graph_const(&g, nv, p, fy), phy, k, my, k, cols, 3);
    assert_non_null(ox);
    assert_int_equal(ox->rows, 3 * k);
    double *X = malloc(sizeof(double) * 3 * k * k), *Y = malloc(sizeof(double) * 3 * k * k);
    double maxd = 0;
    for (int n = 0; n < 3; n++)
        for (int a = 0; a < k; a++)
            for (int b = 0; b < k; b++) {
                double sx = 0, sy = 0;
                for (int v = 0; v < nv; v++) {
                    sx += phx[v * k + a] * mx[v] * fx[v * p + cols[n]] * phx[v * k + b];
                    sy += phy[v * k + a] * my[v] * fy[v * p + cols[n]] * phy[v * k + b];
                }
                X[(n * k + a) * k + b] = sx;
                Y[(n * k + a) * k + b] = sy;
                maxd = fmax(maxd, fabs(sx - ox->data[(n * k + a) * k + b]));
            }
    assert_true(maxd < 1e-12);
    double desc = 0;
    for (int n = 0; n < 3; n++)
        for (int i = 0; i < k; i++)
            for (int j = 0; j < k; j++) {
                double e = 0, f = 0;
                for (int l = 0; l < k; l++) {
                    e += cxy[i * k + l] * X[(n * k + l) * k + j] - Y[(n * k + i) * k + l] * cxy[l * k + j];
                    f += cyx[i * k + l] * Y[(n * k + l) * k + j] - X[(n * k + i) * k + l] * cyx[l * k + j];
                }
                desc += e * e + f * f;
            }
    double got = fmap_loss_descriptor_commutativity(&g, txy, tyx, ox, oy)->data[0];
    assert_true(fabs(got - desc) < 1e-10 * desc);

    // The SURFMNet total is the weighted sum, and the terms are reported.
    SurfmnetWeights w = {.bij = 2, .orth = 3, .lap = 5, .desc = 7, .lap_scale = 0, .sub_pre = 1};
    SurfmnetShape sx = {{.nv = nv, .ld = k, .evecs = phx, .mass = mx, .evals = evx}, graph_const(&g, nv, p, fx)};
    SurfmnetShape sy = {{.nv = nv, .ld = k, .evecs = phy, .mass = my, .evals = evy}, graph_const(&g, nv, p, fy)};
    SurfmnetTerms terms;
    Tensor *tot = fmap_loss_surfmnet(&g, txy, tyx, &sx, &sy, &w, NULL, &terms);
    assert_non_null(tot);
    assert_int_equal(terms.n_desc, p);
    assert_true(fabs(terms.bij - bij) < 1e-10 * bij);
    assert_true(fabs(terms.orth - orth) < 1e-10 * orth);
    assert_true(fabs(terms.lap - lap) < 1e-10 * lap);
    double want = 2 * bij + 3 * orth + 5 * lap + 7 * terms.desc;
    assert_true(fabs(tot->data[0] - want) < 1e-10 * want);
    assert_true(fabs(terms.total - want) < 1e-10 * want);
    // The PyTorch port's scale: the descriptor term averaged over the k×k entries.
    double desc_plain = terms.desc;
    assert_true(desc_plain > 0);
    w.desc_mean_entries = 1;
    tot = fmap_loss_surfmnet(&g, txy, tyx, &sx, &sy, &w, NULL, &terms);
    assert_non_null(tot);
    assert_true(fabs(terms.desc * k * k - desc_plain) < 1e-10 * desc_plain);
    want = 2 * bij + 3 * orth + 5 * lap + 7 * desc_plain / (k * k);
    assert_true(fabs(tot->data[0] - want) < 1e-10 * want);
    SurfmnetWeights wd = fmap_surfmnet_default_weights();
    assert_int_equal(wd.desc_mean_entries, 1);

    // Errors: shape mismatch, NaN, all weights zero.
    graph_reset(&g);
    assert_null(fmap_loss_bijectivity(&g, graph_const(&g, k, k, cxy), graph_const(&g, k - 1, k - 1, cyx)));
    assert_non_null(strstr(g.err.msg, "fmap_loss_bijectivity"));
    graph_reset(&g);
    cxy[3] = NAN;
    assert_null(fmap_loss_orthogonality(&g, graph_const(&g, k, k, cxy), NULL));
    assert_non_null(strstr(g.err.msg, "NaN"));
    graph_reset(&g);
    SurfmnetWeights w0 = {0};
    assert_null(fmap_loss_surfmnet(&g, graph_const(&g, k, k, cyx), graph_const(&g, k, k, cyx), &sx, &sy, &w0, NULL, NULL));
    assert_non_null(strstr(g.err.msg, "every weight is 0"));
    graph_reset(&g);
    int badcol = p;
    assert_null(fmap_multiplication_operators(&g, graph_const(&g, nv, p, fx), phx, k, mx, k, &badcol, 1));
    assert_non_null(strstr(g.err.msg, "outside"));
    graph_free(&g);
    free(phx), free(mx), free(phy), free(my), free(fx), free(fy), free(X), free(Y);
}

// ---- gradient checks -----------------------------------------------------------------------

typedef enum Term { T_BIJ, T_ORTH, T_ORTH1, T_LAP, T_LAP1, T_SUP, T_MULT, T_DESC, T_DESC1 } Term;
static const char *TERM_NAMES[] = {"bij", "orth", "orth(one map)", "lap", "lap(one map)", "sup", "multop", "desc", "desc(one map)"};

typedef struct TermCase {
    Term term;
    int k, nv, p;
    double *evx, *evy, *gt, *phx, *mx, *phy, *my, *wmult;
    int cols[12], n_cols;
} TermCase;

// inputs: C_xy, C_yx, F_x, F_y (the last two only for T_MULT / T_DESC*).
static Tensor *term_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    TermCase *tc = ctx;
    switch (tc->term) {
    case T_BIJ: return fmap_loss_bijectivity(g, in[0], in[1]);
    case T_ORTH: return fmap_loss_orthogonality(g, in[0], in[1]);
    case T_ORTH1: return fmap_loss_orthogonality(g, in[0], NULL);
    case T_LAP: return fmap_loss_laplacian_commutativity(g, in[0], in[1], tc->evx, tc->evy, 0);
    case T_LAP1: return fmap_loss_laplacian_commutativity(g, in[0], NULL, tc->evx, tc->evy, 1);
    case T_SUP: return fmap_loss_supervised(g, in[0], tc->gt);
    case T_MULT: {
        // A linear functional of the operators, so every entry of their gradient matters.
        Tensor *ox = fmap_multiplication_operators(g, in[0], tc->phx, tc->k, tc->mx, tc->k, tc->cols, tc->n_cols);
        return ag_sum(g, ag_mul(g, ox, graph_const(g, tc->n_cols * tc->k, tc->k, tc->wmult)));
    }
    case T_DESC:
    case T_DESC1: {
        Tensor *ox = fmap_multiplication_operators(g, in[2], tc->phx, tc->k, tc->mx, tc->k, tc->cols, tc->n_cols);
        Tensor *oy = fmap_multiplication_operators(g, in[3], tc->phy, tc->k, tc->my, tc->k, tc->cols, tc->n_cols);
        return fmap_loss_descriptor_commutativity(g, in[0], tc->term == T_DESC ? in[1] : NULL, ox, oy);
    }
    }
    return NULL;
}

static void test_gradcheck_terms(void **state) {
    (void)state;
    int k = 6, nv = 40, p = 5;
    Rng rng;
    rng_seed(&rng, 5);
    TermCase tc = {.k = k, .nv = nv, .p = p, .cols = {3, 1, 3, 0}, .n_cols = 4};
    double evx[6], evy[6], gt[36], wmult[4 * 36];
    evx[0] = evy[0] = 0;
    for (int i = 1; i < k; i++) evx[i] = evx[i - 1] + 1 + rng_uniform(&rng), evy[i] = evy[i - 1] + 1 + rng_uniform(&rng);
    for (int i = 0; i < k * k; i++) gt[i] = rng_normal(&rng);
    for (int i = 0; i < 4 * k * k; i++) wmult[i] = rng_normal(&rng);
    tc.evx = evx, tc.evy = evy, tc.gt = gt, tc.wmult = wmult;
    tc.phx = malloc(sizeof(double) * nv * k), tc.mx = malloc(sizeof(double) * nv);
    tc.phy = malloc(sizeof(double) * nv * k), tc.my = malloc(sizeof(double) * nv);
    random_basis(tc.phx, tc.mx, nv, k, &rng);
    random_basis(tc.phy, tc.my, nv, k, &rng);

    ParamSet ps;
    params_init(&ps);
    Tensor *cxy = params_add(&ps, "cxy", k, k), *cyx = params_add(&ps, "cyx", k, k);
    Tensor *fx = params_add(&ps, "fx", nv, p), *fy = params_add(&ps, "fy", nv, p);
    // Near-identity maps (the regime training works in) plus noise.
    for (int i = 0; i < k * k; i++) {
        cxy->data[i] = (i % (k + 1) == 0) + 0.3 * rng_normal(&rng);
        cyx->data[i] = (i % (k + 1) == 0) + 0.3 * rng_normal(&rng);
    }
    for (int i = 0; i < nv * p; i++) fx->data[i] = rng_normal(&rng), fy->data[i] = rng_normal(&rng);

    for (int t = T_BIJ; t <= T_DESC1; t++) {
        tc.term = (Term)t;
        Tensor *in4[4] = {cxy, cyx, fx, fy};
        Tensor *in_mult[1] = {fx};
        Tensor *const *in = t == T_MULT ? in_mult : in4;
        int n_in = t == T_MULT ? 1 : (t == T_DESC || t == T_DESC1) ? 4 : 2;
        GradcheckOptions o = gradcheck_default_options();
        o.eps = 1e-6;
        o.atol = 1e-7;
        o.rtol = 1e-6;
        GradcheckResult res;
        DfmError err;
        dfm_error_clear(&err);
        int rc = gradcheck(term_loss, in, n_in, &tc, o, &res, &err);
        printf("gradcheck %-14s: %d checked, max abs err %.3g (worst analytic %.6g numeric %.6g)\n",
               TERM_NAMES[t], res.n_checked, res.max_abs_err, res.worst_analytic, res.worst_numeric);
        if (rc != 0) fprintf(stderr, "%s\n", err.msg);
        assert_int_equal(rc, 0);
        double gn = 0;
        for (int i = 0; i < n_in; i++)
            for (size_t j = 0; j < tensor_numel(in[i]); j++) gn += fabs(in[i]->grad[j]);
        assert_true(gn > 1e-3);  // the check compared real, non-zero gradients
        if (t == T_ORTH1 || t == T_LAP1 || t == T_SUP)
            for (int j = 0; j < k * k; j++) assert_true(cyx->grad[j] == 0.0);
    }
    params_free(&ps);
    free(tc.phx), free(tc.mx), free(tc.phy), free(tc.my);
}

// Large enough for the OpenMP path of the multiplication operators (V·k(k+1)/2·n > 4e6):
// sampled gradient check and a few entries against the dense formula.
static void test_multop_parallel_path(void **state) {
    (void)state;
    int nv = 2100, k = 20, p = 14;
    Rng rng;
    rng_seed(&rng, 31);
    TermCase tc = {.term = T_MULT, .k = k, .nv = nv, .p = p, .n_cols = 12};
    int cols[12] = {0, 3, 5, 7, 8, 9, 10, 11, 12, 13, 3, 1};
    tc.phx = malloc(sizeof(double) * nv * k), tc.mx = malloc(sizeof(double) * nv);
    random_basis(tc.phx, tc.mx, nv, k, &rng);
    tc.wmult = malloc(sizeof(double) * 12 * k * k);
    for (int i = 0; i < 12 * k * k; i++) tc.wmult[i] = rng_normal(&rng);
    ParamSet ps;
    params_init(&ps);
    Tensor *fx = params_add(&ps, "fx", nv, p);
    for (int i = 0; i < nv * p; i++) fx->data[i] = rng_normal(&rng);
    // Forward entries against the dense sum.
    Graph g;
    graph_init(&g, 0, 1);
    Tensor *ox = fmap_multiplication_operators(&g, fx, tc.phx, k, tc.mx, k, cols, 12);
    assert_non_null(ox);
    double maxd = 0;
    for (int n = 0; n < 12; n += 5)
        for (int a = 0; a < k; a += 3)
            for (int b = 0; b < k; b += 2) {
                double sx = 0;
                for (int v = 0; v < nv; v++) sx += tc.phx[v * k + a] * tc.mx[v] * fx->data[v * p + cols[n]] * tc.phx[v * k + b];
                maxd = fmax(maxd, fabs(sx - ox->data[(n * k + a) * k + b]));
            }
    printf("multop parallel path: max forward diff %.3g\n", maxd);
    assert_true(maxd < 1e-12);
    graph_free(&g);
    memcpy(tc.cols, cols, sizeof tc.cols);
    Tensor *in[1] = {fx};
    GradcheckOptions o = gradcheck_default_options();
    o.max_entries = sanitizer() ? 10 : 40;
    o.rtol = 1e-6;
    GradcheckResult res;
    DfmError err;
    dfm_error_clear(&err);
    int rc = gradcheck(term_loss, in, 1, &tc, o, &res, &err);
    printf("gradcheck multop (parallel path): %d checked, max abs err %.3g\n", res.n_checked, res.max_abs_err);
    assert_int_equal(rc, 0);
    params_free(&ps);
    free(tc.phx), free(tc.mx), free(tc.wmult);
}

// The whole unsupervised objective from per-vertex features: F → A = Φᵀ M F (ag ops) →
// FM layer (both directions) → SURFMNet total with descriptor commutativity on F itself.
typedef struct ChainCase {
    int nv, k, p;
    real *phtx, *phty;     // (k, V) Φᵀ
    double *phx, *phy, *mx, *my, *evx, *evy;
    SurfmnetWeights w;
    FmapMaskKind mask;
} ChainCase;

static Tensor *chain_loss(Graph *g, Tensor *const *in, int n, void *ctx) {
    (void)n;
    ChainCase *cc = ctx;
    Tensor *a = ag_matmul(g, graph_const(g, cc->k, cc->nv, cc->phtx), ag_scale_rows(g, in[0], cc->mx), 0, 0);
    Tensor *b = ag_matmul(g, graph_const(g, cc->k, cc->nv, cc->phty), ag_scale_rows(g, in[1], cc->my), 0, 0);
    FmapLayerOptions opt = fmap_layer_default_options();
    opt.mask = cc->mask;
    opt.mu = cc->mask == FMAP_MASK_RESOLVENT ? 1.0 : 1e-2;
    Tensor *cxy, *cyx;
    if (fmap_layer_both(g, a, b, cc->evx, cc->evy, opt, &cxy, &cyx) != 0) return NULL;
    SurfmnetShape sx = {{.nv = cc->nv, .ld = cc->k, .evecs = cc->phx, .mass = cc->mx, .evals = cc->evx}, in[0]};
    SurfmnetShape sy = {{.nv = cc->nv, .ld = cc->k, .evecs = cc->phy, .mass = cc->my, .evals = cc->evy}, in[1]};
    Rng rng;
    rng_seed(&rng, 77);  // the same descriptor subset on every call
    return fmap_loss_surfmnet(g, cxy, cyx, &sx, &sy, &cc->w, &rng, NULL);
}

static void test_gradcheck_surfmnet_through_layer(void **state) {
    (void)state;
    int nv = 50, k = 6, p = 10;
    Rng rng;
    rng_seed(&rng, 8);
    ChainCase cc = {.nv = nv, .k = k, .p = p};
    cc.phx = malloc(sizeof(double) * nv * k), cc.mx = malloc(sizeof(double) * nv);
    cc.phy = malloc(sizeof(double) * nv * k), cc.my = malloc(sizeof(double) * nv);
    cc.phtx = malloc(sizeof(real) * nv * k), cc.phty = malloc(sizeof(real) * nv * k);
    cc.evx = malloc(sizeof(double) * k), cc.evy = malloc(sizeof(double) * k);
    random_basis(cc.phx, cc.mx, nv, k, &rng);
    random_basis(cc.phy, cc.my, nv, k, &rng);
    for (int v = 0; v < nv; v++)
        for (int j = 0; j < k; j++) cc.phtx[j * nv + v] = cc.phx[v * k + j], cc.phty[j * nv + v] = cc.phy[v * k + j];
    cc.evx[0] = cc.evy[0] = 0;
    for (int i = 1; i < k; i++) cc.evx[i] = cc.evx[i - 1] + 1 + rng_uniform(&rng), cc.evy[i] = cc.evy[i - 1] + 1 + rng_uniform(&rng);
    ParamSet ps;
    params_init(&ps);
    Tensor *fx = params_add(&ps, "fx", nv, p), *fy = params_add(&ps, "fy", nv, p);
    for (int i = 0; i < nv * p; i++) fx->data[i] = rng_normal(&rng), fy->data[i] = rng_normal(&rng);
    Tensor *in[2] = {fx, fy};
    cc.w = (SurfmnetWeights){.bij = 1, .orth = 1, .lap = 1e-1, .desc = 10, .lap_scale = 0, .sub_pre = 0.3};
    for (int m = 0; m < 2; m++) {
        cc.mask = m ? FMAP_MASK_RESOLVENT : FMAP_MASK_LAPLACIAN;
        GradcheckOptions o = gradcheck_default_options();
        o.eps = 1e-6;
        o.atol = 1e-6;
        o.rtol = 1e-5;
        o.max_entries = sanitizer() ? 60 : 0;
        GradcheckResult res;
        DfmError err;
        dfm_error_clear(&err);
        int rc = gradcheck(chain_loss, in, 2, &cc, o, &res, &err);
        printf("gradcheck SURFMNet total through the %s layer: %d checked, max abs err %.3g (worst analytic %.6g numeric %.6g)\n",
               fmap_mask_name(cc.mask), res.n_checked, res.max_abs_err, res.worst_analytic, res.worst_numeric);
        if (rc != 0) fprintf(stderr, "%s\n", err.msg);
        assert_int_equal(rc, 0);
    }
    params_free(&ps);
    free(cc.phx), free(cc.mx), free(cc.phy), free(cc.my), free(cc.phtx), free(cc.phty), free(cc.evx), free(cc.evy);
}

// ---- a shape and its vertex-permuted copy --------------------------------------------------
// Φ_y = P Φ_x Q (rows permuted: vertex v of y is vertex π(v) of x), M_y = P M_x, with Q
// orthogonal: random signs (eigenvector sign ambiguity) and a rotation inside a repeated
// eigenvalue (eigenspace ambiguity). Then C_xy = Qᵀ exactly, C_yx = Q, and every SURFMNet
// penalty of the exact maps is zero: bijectivity and orthogonality because Q is orthogonal,
// Laplacian commutativity because Q commutes with Λ, descriptor commutativity because
// Y_{Pf} = Qᵀ X_f Q.
static void test_permuted_copy_exact_map_is_free(void **state) {
    (void)state;
    int nv = sanitizer() ? 300 : 1000, k = 12, p = 6;
    Rng rng;
    rng_seed(&rng, 21);
    double *phx = malloc(sizeof(double) * nv * k), *mx = malloc(sizeof(double) * nv);
    double *phy = malloc(sizeof(double) * nv * k), *my = malloc(sizeof(double) * nv);
    double *fx = malloc(sizeof(double) * nv * p), *fy = malloc(sizeof(double) * nv * p);
    int *perm = malloc(sizeof(int) * nv), *ids = malloc(sizeof(int) * nv);
    random_basis(phx, mx, nv, k, &rng);
    for (int v = 0; v < nv; v++) perm[v] = v, ids[v] = v;
    rng_shuffle_int(&rng, perm, nv);
    double evals[12] = {0, 1.5, 1.5, 3, 4, 5.5, 6, 7, 7.5, 9, 10, 12};
    double q[144] = {0};
    for (int i = 0; i < k; i++) q[i * k + i] = rng_uniform(&rng) < 0.5 ? -1 : 1;
    double th = 0.7;  // rotation in the repeated pair (1, 2)
    q[1 * k + 1] = cos(th), q[1 * k + 2] = -sin(th), q[2 * k + 1] = sin(th), q[2 * k + 2] = cos(th);
    for (int v = 0; v < nv; v++) {
        my[v] = mx[perm[v]];
        for (int j = 0; j < k; j++) {
            double s = 0;
            for (int l = 0; l < k; l++) s += phx[perm[v] * k + l] * q[l * k + j];
            phy[v * k + j] = s;
        }
    }
    for (int v = 0; v < nv; v++)
        for (int c = 0; c < p; c++) {
            fx[v * p + c] = rng_normal(&rng);
        }
    for (int v = 0; v < nv; v++)
        for (int c = 0; c < p; c++) fy[v * p + c] = fx[perm[v] * p + c];
    // Correspondences: vertex v of y <-> perm[v] of x, given in a shuffled order.
    int *gtx = malloc(sizeof(int) * nv), *gty = malloc(sizeof(int) * nv);
    rng_shuffle_int(&rng, ids, nv);
    for (int i = 0; i < nv; i++) gty[i] = ids[i], gtx[i] = perm[ids[i]];
    double cxy[144], cyx[144];
    DfmError err;
    dfm_error_clear(&err);
    assert_int_equal(fmap_gt_from_correspondences(cxy, phx, nv, k, k, phy, nv, k, k, gtx, gty, nv, &err), 0);
    assert_int_equal(fmap_gt_from_correspondences(cyx, phy, nv, k, k, phx, nv, k, k, gty, gtx, nv, &err), 0);
    double dq = 0;
    for (int i = 0; i < k; i++)
        for (int j = 0; j < k; j++) dq = fmax(dq, fabs(cxy[i * k + j] - q[j * k + i]) + fabs(cyx[i * k + j] - q[i * k + j]));
    printf("permuted copy: max |C_xy - Q^T| + |C_yx - Q| = %.3g\n", dq);
    assert_true(dq < 1e-10);

    Graph g;
    graph_init(&g, 0, 1);
    SurfmnetShape sx = {{.nv = nv, .ld = k, .evecs = phx, .mass = mx, .evals = evals}, graph_const(&g, nv, p, fx)};
    SurfmnetShape sy = {{.nv = nv, .ld = k, .evecs = phy, .mass = my, .evals = evals}, graph_const(&g, nv, p, fy)};
    SurfmnetWeights w = {.bij = 1, .orth = 1, .lap = 1, .desc = 1, .lap_scale = 0, .sub_pre = 1};
    SurfmnetTerms t;
    assert_non_null(fmap_loss_surfmnet(&g, graph_const(&g, k, k, cxy), graph_const(&g, k, k, cyx), &sx, &sy, &w, NULL, &t));
    printf("exact map: bij %.3g orth %.3g lap %.3g desc %.3g\n", t.bij, t.orth, t.lap, t.desc);
    assert_true(t.bij < 1e-20 && t.orth < 1e-20 && t.lap < 1e-20 && t.desc < 1e-20);
    // A slightly wrong map is penalised by every term (the check can fail).
    cxy[1] += 0.05;
    cyx[k + 3] -= 0.05;
    assert_non_null(fmap_loss_surfmnet(&g, graph_const(&g, k, k, cxy), graph_const(&g, k, k, cyx), &sx, &sy, &w, NULL, &t));
    printf("perturbed map: bij %.3g orth %.3g lap %.3g desc %.3g\n", t.bij, t.orth, t.lap, t.desc);
    assert_true(t.bij > 1e-4 && t.orth > 1e-4 && t.lap > 1e-6 && t.desc > 1e-8);
    graph_free(&g);
    free(phx), free(mx), free(phy), free(my), free(fx), free(fy), free(perm), free(ids), free(gtx), free(gty);
}

static void test_sample_descriptors(void **state) {
    (void)state;
    Rng rng;
    rng_seed(&rng, 1);
    int cols[128];
    int n = fmap_sample_descriptors(cols, 128, 0.2, &rng);
    assert_int_equal(n, 25);  // floor(0.2 * 128), as int(P * sub_pre)
    int seen[128] = {0};
    for (int i = 0; i < n; i++) {
        assert_true(cols[i] >= 0 && cols[i] < 128);
        assert_int_equal(seen[cols[i]]++, 0);  // distinct
    }
    assert_int_equal(fmap_sample_descriptors(cols, 3, 0.01, &rng), 1);
    assert_int_equal(fmap_sample_descriptors(cols, 3, 1.0, &rng), 3);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_values_match_formulas),
        cmocka_unit_test(test_sample_descriptors),
        cmocka_unit_test(test_permuted_copy_exact_map_is_free),
        cmocka_unit_test(test_gradcheck_terms),
        cmocka_unit_test(test_multop_parallel_path),
        cmocka_unit_test(test_gradcheck_surfmnet_through_layer),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
