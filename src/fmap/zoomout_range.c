// The ZoomOut range rule: see zoomout_range.h.
#include "fmap/zoomout_range.h"

#include <ctype.h>
#include <errno.h>
#include <stdlib.h>

// A decimal integer in [FMAP_ZOOMOUT_K_MIN, FMAP_ZOOMOUT_K_MAX] at *s, ending at `stop`.
static int parse_k(const char *s, char stop, const char **next, int *out) {
    if (!isdigit((unsigned char)*s)) return -1;  // strtol would take spaces and signs
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || *end != stop || v < FMAP_ZOOMOUT_K_MIN || v > FMAP_ZOOMOUT_K_MAX) return -1;
    *out = (int)v;
    *next = end;
    return 0;
}

int fmap_zoomout_range_parse(const char *text, int *k0, int *k1, DfmError *err) {
    const char *p = text;
    int a, b;
    if (!text || parse_k(p, ':', &p, &a) || parse_k(p + 1, '\0', &p, &b) || a > b)
        return dfm_error_set(err, "'%.60s': expected " FMAP_ZOOMOUT_RANGE_RULE, text ? text : "");
    *k0 = a;
    *k1 = b;
    return 0;
}
