// The one rule for a ZoomOut range written as text ("K0:K1"), in dfm eval, dfm match and the
// config's eval.zoomout: two decimal integers with FMAP_ZOOMOUT_K_MIN <= K0 <= K1 <=
// FMAP_ZOOMOUT_K_MAX. What a model or a mesh allows on top (K0 <= fmap.k, K1 <= model.k_eig,
// K1 < the vertex count) is checked where the model or the mesh is known.
#ifndef DFM_FMAP_ZOOMOUT_RANGE_H
#define DFM_FMAP_ZOOMOUT_RANGE_H

#include "core/error.h"

#define FMAP_ZOOMOUT_K_MIN 2
#define FMAP_ZOOMOUT_K_MAX 1024
#define FMAP_ZOOMOUT_RANGE_RULE "K0:K1 with 2 <= K0 <= K1 <= 1024 (e.g. 30:100)"

// Inputs:  text, e.g. "30:100" (no spaces, no sign).
// Outputs: *k0, *k1 (untouched on failure).
// Returns 0, or -1 with err set to "'TEXT': expected " FMAP_ZOOMOUT_RANGE_RULE.
int fmap_zoomout_range_parse(const char *text, int *k0, int *k1, DfmError *err);

#endif
