// Median selection for the space-partitioning code of fmap (nn_tree.c, nn_cells.c): keys
// (value, index), all distinct (ties in the value go by index), so the partition is a
// deterministic function of the input.
#ifndef DFM_FMAP_NN_SELECT_H
#define DFM_FMAP_NN_SELECT_H

typedef struct ProjKey {
    double p;  // coordinate along the split axis
    int idx;   // reference index (tie-break: all keys distinct)
} ProjKey;

static inline int key_less(const ProjKey *a, const ProjKey *b) {
    return a->p < b->p || (a->p == b->p && a->idx < b->idx);
}

// Reorders k[0, n) so that k[0, m) holds the m smallest keys (Hoare partition around a
// median of three, iterated on the side that holds position m). Deterministic.
static inline void select_smallest(ProjKey *k, int n, int m) {
    int lo = 0, hi = n - 1;
    while (hi > lo) {
        int mid = lo + (hi - lo) / 2;
        if (key_less(&k[mid], &k[lo])) { ProjKey x = k[mid]; k[mid] = k[lo]; k[lo] = x; }
        if (key_less(&k[hi], &k[lo])) { ProjKey x = k[hi]; k[hi] = k[lo]; k[lo] = x; }
        if (key_less(&k[hi], &k[mid])) { ProjKey x = k[hi]; k[hi] = k[mid]; k[mid] = x; }
        const ProjKey piv = k[mid];
        int i = lo, j = hi;
        while (i <= j) {
            while (key_less(&k[i], &piv)) i++;
            while (key_less(&piv, &k[j])) j--;
            if (i <= j) {
                ProjKey x = k[i];
                k[i] = k[j], k[j] = x;
                i++, j--;
            }
        }
        if (m - 1 <= j) hi = j;
        else if (m >= i) lo = i;
        else return;
    }
}

#endif
