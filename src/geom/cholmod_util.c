#include "geom/cholmod_util.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int shifted_solver_init(ShiftedSolver *ss, const SparseD *L, const double *mass, int supernodal,
                        DfmError *err) {
    memset(ss, 0, sizeof *ss);
    const int n = L->rows;
    ss->n = n;
    ss->sval = malloc(sizeof(double) * (size_t)(L->nnz ? L->nnz : 1)); // (nnz)
    double *isq = malloc(sizeof(double) * (size_t)n);                   // (V) m^{-1/2}
    if (!ss->sval || !isq) {
        free(ss->sval);
        free(isq);
        return dfm_error_set(err, "eigensolver: out of memory (%d vertices)", n);
    }
    for (int i = 0; i < n; i++) isq[i] = 1.0 / sqrt(mass[i]);
    for (int i = 0; i < n; i++)
        for (int p = L->rowptr[i]; p < L->rowptr[i + 1]; p++) ss->sval[p] = L->val[p] * isq[i] * isq[L->colind[p]];
    free(isq);

    cholmod_start(&ss->c);
    ss->started = 1;
    ss->c.print = 0;
    ss->c.error_handler = NULL;
    ss->c.quick_return_if_not_posdef = 1;
    if (supernodal == 1) {
        ss->c.supernodal = CHOLMOD_SUPERNODAL;
    } else if (supernodal == 0) {
        ss->c.supernodal = CHOLMOD_SIMPLICIAL;
        ss->c.final_ll = 0;
        ss->indefinite_ok = 1;
    } else {
        ss->c.supernodal = CHOLMOD_AUTO;
    }
    // Fill-reducing ordering: CHOLMOD's default tries AMD and moves to METIS only when AMD's fill
    // is very high, which on surface meshes happens from about 100k vertices on. From
    // CHOLMOD_METIS_MIN_ROWS on, METIS (nested dissection) directly: measured on a 41k-vertex
    // mesh, factor 0.52 -> 0.23 s and a solve 5.7 -> 4.4 ms (fill 2.38M -> 1.79M); at 164k the
    // default picked METIS itself (the same factor); below, AMD stays (FAUST_r, 5k: AMD's fill
    // is the smaller, 82k against 95k).
    if (n >= CHOLMOD_METIS_MIN_ROWS) {
        ss->c.nmethods = 1;
        ss->c.method[0].ordering = CHOLMOD_METIS;
    }
    // The CSR arrays of a symmetric matrix are its CSC arrays; stype 1 reads the upper triangle.
    cholmod_sparse *S = &ss->S;
    S->nrow = S->ncol = (size_t)n;
    S->nzmax = (size_t)L->nnz;
    S->p = L->rowptr;
    S->i = L->colind;
    S->nz = NULL;
    S->x = ss->sval;
    S->z = NULL;
    S->stype = 1;
    S->itype = CHOLMOD_INT;
    S->xtype = CHOLMOD_REAL;
    S->dtype = CHOLMOD_DOUBLE;
    S->sorted = 1;
    S->packed = 1;
    ss->F = cholmod_analyze(S, &ss->c);
    if (!ss->F || ss->c.status < CHOLMOD_OK) {
        int st = ss->c.status;
        shifted_solver_free(ss);
        return dfm_error_set(err, "eigensolver: CHOLMOD analyze failed (status %d) for a %d x %d matrix", st, n, n);
    }
    return 0;
}

int shifted_solver_factor(ShiftedSolver *ss, double sigma, DfmError *err) {
    double beta[2] = {-sigma, 0.0};
    ss->sigma = sigma;
    int ok = cholmod_factorize_p(&ss->S, beta, NULL, 0, ss->F, &ss->c);
    if (ss->c.status == CHOLMOD_NOT_POSDEF) {
        if (!ss->indefinite_ok) return 1;
        // LDLᵀ hit an exactly zero pivot: unusable at this shift.
        return 1;
    }
    if (!ok || ss->c.status < CHOLMOD_OK)
        return dfm_error_set(err, "eigensolver: CHOLMOD factorisation failed (status %d) at shift %g", ss->c.status,
                             sigma);
    return 0;
}

int shifted_solver_solve(ShiftedSolver *ss, const double *b, double *x, int ncols, DfmError *err) {
    cholmod_dense B;
    memset(&B, 0, sizeof B);
    B.nrow = (size_t)ss->n;
    B.ncol = (size_t)ncols;
    B.nzmax = (size_t)ss->n * (size_t)ncols;
    B.d = (size_t)ss->n;
    B.x = (void *)b;
    B.xtype = CHOLMOD_REAL;
    B.dtype = CHOLMOD_DOUBLE;
    if (!cholmod_solve2(CHOLMOD_A, ss->F, &B, NULL, &ss->X, NULL, &ss->Y, &ss->E, &ss->c))
        return dfm_error_set(err, "eigensolver: CHOLMOD solve failed (status %d)", ss->c.status);
    memcpy(x, ss->X->x, sizeof(double) * (size_t)ss->n * (size_t)ncols);
    return 0;
}

int shifted_solver_count_below(const ShiftedSolver *ss) {
    const cholmod_factor *F = ss->F;
    if (!F || F->is_super || F->is_ll) return -1;
    const int *p = F->p;
    const double *x = F->x;
    int neg = 0;
    for (size_t j = 0; j < F->n; j++)
        if (x[p[j]] < 0) neg++; // the first entry of column j of a simplicial LDLᵀ is D_jj
    return neg;
}

void shifted_solver_free(ShiftedSolver *ss) {
    if (!ss) return;
    if (ss->started) {
        cholmod_free_factor(&ss->F, &ss->c);
        cholmod_free_dense(&ss->X, &ss->c);
        cholmod_free_dense(&ss->Y, &ss->c);
        cholmod_free_dense(&ss->E, &ss->c);
        cholmod_finish(&ss->c);
    }
    free(ss->sval);
    memset(ss, 0, sizeof *ss);
}
