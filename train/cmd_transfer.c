// dfm transfer SRC TGT (--map MAP | --fmap C) --values FILE [--labels] --out FILE
//              [--cache DIR] [--no-cache]
//
// Carries per-vertex values from SRC to TGT. Files are text, one value per line, in vertex
// order: FILE has one line per SRC vertex (integers with --labels, else real numbers), the
// output one line per TGT vertex.
//   --map MAP  the point map TGT → SRC, one line per TGT vertex naming a SRC vertex (0-based),
//              as `dfm match TGT SRC --out MAP` writes it; values are pulled back:
//              out[v] = value[MAP[v]] (labels and real values alike).
//   --fmap C   the functional map SRC → TGT, as `dfm match TGT SRC --fmap-out C` writes it
//              (fmap/fmap_file.h); real values go through the spectral bases,
//              f_tgt = Φ_tgt C Φ_srcᵀ M_src f_src, labels by their indicator functions and the
//              largest transferred value (fmap/transfer.h). The bases come from the operator
//              cache (both meshes centred and scaled to unit area, K eigenpairs as recorded).
// Note the order: a map written by `dfm match A B` goes A → B and carries values from B to A.
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "fmap/fmap_file.h"
#include "fmap/transfer.h"
#include "geom/mesh_io.h"
#include "geom/op_cache.h"
#include "geom/shape_prepare.h"
#include "train/cli_args.h"
#include "train/commands.h"
#include "train/fsutil.h"

// Reads a text file of n_expected values, one per line (blank trailing lines allowed). kind
// 'l': integer labels into ints; 'r': finite reals into reals; 'm': 0-based vertex ids in
// [0, limit) into ints. what names the file's role in messages; hint (may be NULL) is added
// when the line count is `hint_count`.
static int read_column(const char *path, int n_expected, char kind, int limit, int *ints, double *reals,
                       const char *what, int hint_count, const char *hint, DfmError *err) {
    size_t len;
    char *text = fs_read_all(path, &len, err);
    if (!text) return -1;
    int n = 0, line = 0, rc = 0;
    char *cur = text;
    while (cur && *cur && !rc) {
        char *s = cur, *nl = strchr(cur, '\n');
        cur = nl ? nl + 1 : NULL;
        if (nl) *nl = '\0';
        line++;
        while (*s == ' ' || *s == '\t' || *s == '\r') s++;
        if (!*s) {  // blank: only allowed at the end
            char *t = cur;
            while (t && (*t == ' ' || *t == '\t' || *t == '\r' || *t == '\n')) t++;
            if (t && *t) rc = dfm_error_set(err, "%s:%d: blank line (%s: one value per line)", path, line, what);
            break;
        }
        char *end;
        errno = 0;
        if (kind == 'r') {
            double v = strtod(s, &end);
            while (*end == ' ' || *end == '\t' || *end == '\r') end++;
            if (end == s || *end || errno == ERANGE || !isfinite(v)) {
                rc = dfm_error_set(err, "%s:%d: '%.40s' is not a finite number (%s)", path, line, s, what);
                break;
            }
            if (n < n_expected) reals[n] = v;
        } else {
            long v = strtol(s, &end, 10);
            while (*end == ' ' || *end == '\t' || *end == '\r') end++;
            bool ok = end != s && !*end && errno != ERANGE && v >= (kind == 'm' ? 0 : INT_MIN) &&
                      v < (kind == 'm' ? limit : (long)INT_MAX + 1);
            if (!ok) {
                rc = kind == 'm' ? dfm_error_set(err, "%s:%d: '%.40s' is not a vertex of SRC (0 to %d)", path, line, s,
                                                 limit - 1)
                                 : dfm_error_set(err, "%s:%d: '%.40s' is not an integer label%s", path, line, s,
                                                 " (real values: drop --labels)");
                break;
            }
            if (n < n_expected) ints[n] = (int)v;
        }
        n++;
    }
    free(text);
    if (!rc && n != n_expected)
        rc = dfm_error_set(err, "%s: %d lines, but %s needs %d%s%s", path, n, what, n_expected,
                           hint && n == hint_count ? ": " : "", hint && n == hint_count ? hint : "");
    return rc;
}

// A mesh read and normalised as dfm match and eval do (their bases and keys are on it).
static int read_normalised(Mesh *m, const char *path, DfmError *err) { return geom_shape_read(m, NULL, path, err); }

int cmd_transfer(int argc, char **argv) {
    const char *map_path = NULL, *fmap_path = NULL, *values = NULL, *out = NULL, *cache_dir = NULL;
    bool labels = false, no_cache = false;
    const CliOption options[] = {
        {"values", 0, CLI_STRING, &values, "FILE", "the values on SRC: real numbers, or integers with --labels",
         .what = "a path"},
        {"labels", 0, CLI_FLAG, &labels, NULL, "the values are labels (integers, e.g. a segmentation)", .what = NULL},
        {"out", 0, CLI_STRING, &out, "FILE", "the values on TGT (labels as integers, real values as %.17g)",
         .what = "a path"},
        {"map", 0, CLI_STRING, &map_path, "MAP",
         "the point map TGT -> SRC: one line per TGT vertex, the SRC vertex (0-based), as\n"
         "`dfm match TGT SRC --out MAP` writes it. out[v] = value[MAP[v]].",
         .what = "a path"},
        {"fmap", 0, CLI_STRING, &fmap_path, "C",
         "the functional map SRC -> TGT, as `dfm match TGT SRC --fmap-out C` writes it:\n"
         "real values as f_tgt = Phi_tgt C Phi_src^T M_src f_src (Phi the eigenfunctions of\n"
         "each mesh, centred and scaled to unit area; M_src its mass), labels by\n"
         "transferring each label's indicator and taking the largest at each vertex",
         .what = "a path"},
        {"cache", 0, CLI_STRING, &cache_dir, "DIR",
         "--fmap: operator cache directory for the eigenbases (default: $DFM_CACHE,\n"
         "else $XDG_CACHE_HOME/dfm, else ~/.cache/dfm)",
         .what = "a directory"},
        {"no-cache", 0, CLI_FLAG, &no_cache, NULL, "--fmap: neither read nor write the operator cache", .what = NULL},
    };
    const CliCommand cmd = {
        .name = "transfer",
        .synopsis = "SRC TGT (--map MAP | --fmap C) --values FILE [--labels] --out FILE\n"
                    "                    [--cache DIR] [--no-cache]",
        .about = "Carries per-vertex values from the mesh SRC to the mesh TGT. Text files, one value per line\n"
                 "in vertex order: FILE one line per SRC vertex, the output one line per TGT vertex.",
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .notes = "Both maps go the opposite way to the values: a map from `dfm match A B` (A -> B) carries\n"
                 "values from B to A, i.e. `dfm transfer B A`.",
        .max_pos = 2,
        .pos_names = "SRC TGT",
    };
    const char *pos[2];
    int npos, prc = cli_parse(&cmd, argc, argv, pos, &npos);
    if (prc != CLI_CONTINUE) return prc;
    const char *problem = npos != 2               ? "need the meshes SRC and TGT"
                          : !map_path == !fmap_path ? "give one of --map MAP and --fmap C"
                          : !values               ? "--values FILE is required"
                          : !out                  ? "--out FILE is required"
                          : map_path && (cache_dir || no_cache) ? "--cache and --no-cache go with --fmap"
                                                  : NULL;
    if (problem) return cli_usage_error(&cmd, "%s", problem);
    {  // Fail before the work if the output cannot be written.
        AtomicFile probe;
        DfmError perr = {0};
        if (atomic_file_open(&probe, out, "w", &perr)) {
            fprintf(stderr, "dfm transfer: cannot write the output: %s\n", perr.msg);
            return 1;
        }
        atomic_file_abort(&probe);
    }

    DfmError err = {0};
    Mesh ms = {0}, mt = {0};
    Operators os = {0}, ot = {0};
    FmapFile fm = {0};
    int *ival_s = NULL, *ival_t = NULL, *map = NULL;
    double *rval_s = NULL, *rval_t = NULL;
    int rc = 1;
    if (read_normalised(&ms, pos[0], &err) || read_normalised(&mt, pos[1], &err)) goto done;
    int Vs = ms.nv, Vt = mt.nv;
    ival_s = malloc(sizeof(int) * (size_t)Vs);
    ival_t = malloc(sizeof(int) * (size_t)Vt);
    rval_s = malloc(sizeof(double) * (size_t)Vs);
    rval_t = malloc(sizeof(double) * (size_t)Vt);
    if (!ival_s || !ival_t || !rval_s || !rval_t) {
        dfm_error_set(&err, "out of memory");
        goto done;
    }
    char what[128];
    snprintf(what, sizeof what, "the values on SRC (%d vertices)", Vs);
    if (read_column(values, Vs, labels ? 'l' : 'r', 0, ival_s, rval_s, what, Vt,
                    "that is TGT's vertex count: the values must be on SRC", &err))
        goto done;
    if (map_path) {
        map = malloc(sizeof(int) * (size_t)Vt);
        if (!map) {
            dfm_error_set(&err, "out of memory");
            goto done;
        }
        snprintf(what, sizeof what, "a map TGT -> SRC (one line per TGT vertex, %d)", Vt);
        if (read_column(map_path, Vt, 'm', Vs, map, NULL, what, Vs,
                        "that is SRC's vertex count, so this looks like a map SRC -> TGT; transfer from SRC to "
                        "TGT needs the map TGT -> SRC: dfm match TGT SRC --out MAP",
                        &err))
            goto done;
        for (int v = 0; v < Vt; v++)
            if (labels) ival_t[v] = ival_s[map[v]];
            else rval_t[v] = rval_s[map[v]];
    } else {
        if (fmap_file_read(&fm, fmap_path, &err)) goto done;
        uint64_t ks = op_cache_key(&ms, fm.from.k_eig, 1), kt = op_cache_key(&mt, fm.to.k_eig, 1);
        bool fwd = fm.from.key == ks && fm.to.key == kt;
        if (!fwd) {
            bool rev = fm.from.key == op_cache_key(&mt, fm.from.k_eig, 1) && fm.to.key == op_cache_key(&ms, fm.to.k_eig, 1);
            dfm_error_set(&err, "%s %s", fmap_path,
                          rev ? "goes from TGT to SRC (dfm match SRC TGT writes that); to carry values from SRC to TGT "
                                "use the map of dfm match TGT SRC --fmap-out C"
                              : "was computed for other meshes than SRC and TGT (its keys differ from theirs)");
            goto done;
        }
        OpCacheConfig cc;
        op_cache_default_config(&cc);
        cc.dir = cache_dir;
        cc.enabled = !no_cache;
        ShapeOpsOptions so = {.k = fm.from.k_eig, .cache = &cc, .parts = OPERATORS_SPECTRUM},
                        to = {.k = fm.to.k_eig, .cache = &cc, .parts = OPERATORS_SPECTRUM};
        if (geom_shape_operators(&os, NULL, &ms, &so, &err) || geom_shape_operators(&ot, NULL, &mt, &to, &err))
            goto done;
        FmapBasis bs = {os.nv, os.k, os.evecs, os.mass, os.evals}, bt = {ot.nv, ot.k, ot.evecs, ot.mass, ot.evals};
        if (labels ? fmap_transfer_labels(ival_t, fm.c, fm.rows, fm.cols, &bs, &bt, ival_s, &err)
                   : fmap_transfer_functions(rval_t, fm.c, fm.rows, fm.cols, &bs, &bt, rval_s, 1, &err))
            goto done;
    }
    {
        AtomicFile af;
        if (atomic_file_open(&af, out, "w", &err)) goto done;
        for (int v = 0; v < Vt; v++)
            if (labels) fprintf(af.f, "%d\n", ival_t[v]);
            else fprintf(af.f, "%.17g\n", rval_t[v]);
        if (atomic_file_commit(&af, &err)) goto done;
    }
    rc = 0;
done:
    if (rc) fprintf(stderr, "dfm transfer: %s\n", err.msg);
    mesh_free(&ms), mesh_free(&mt);
    geom_operators_free(&os), geom_operators_free(&ot);
    fmap_file_free(&fm);
    free(ival_s), free(ival_t), free(rval_s), free(rval_t), free(map);
    return rc;
}
