// libdfm: HKS and WKS (include/dfm/descriptors.h) over geom/descriptors.h.
#include "dfm/descriptors.h"

#include <stdlib.h>

#include "geom/descriptors.h"

DFM_API int dfm_hks(double *hks, const double *evals, const double *evecs, int nv, int k, const double *times,
                    int nt, DfmError *err) {
    if (!hks || !evals || !evecs) return dfm_error_set(err, "dfm_hks: hks, evals and evecs must not be NULL");
    if (nt < 1 || nv < 1 || k < 1)
        return dfm_error_set(err, "dfm_hks: bad sizes (nv = %d, k = %d, nt = %d): all must be >= 1", nv, k, nt);
    double *t = NULL;
    if (!times) {
        t = malloc(sizeof(double) * (size_t)nt);
        if (!t) return dfm_error_set(err, "dfm_hks: out of memory");
        geom_hks_default_times(t, nt);
    }
    int rc = geom_hks(hks, evals, evecs, nv, k, times ? times : t, nt, err);
    free(t);
    return rc ? -1 : 0;
}

DFM_API int dfm_wks(double *wks, const double *evals, const double *evecs, int nv, int k, int ne, DfmError *err) {
    if (!wks || !evals || !evecs) return dfm_error_set(err, "dfm_wks: wks, evals and evecs must not be NULL");
    if (ne < 1 || nv < 1 || k < 1)
        return dfm_error_set(err, "dfm_wks: bad sizes (nv = %d, k = %d, ne = %d): all must be >= 1", nv, k, ne);
    return geom_wks(wks, evals, evecs, nv, k, ne, err) ? -1 : 0;
}
