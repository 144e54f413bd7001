// dfm precompute MESH... [--k K] [--out DIR] [--cache DIR] [--no-cache] [--no-normalize]
//
// Builds (or loads from the operator cache, geom/op_cache.h; both through geom/shape_prepare.h,
// as dfm train, eval and match) each mesh's operators: cotan
// Laplacian, mass, K eigenpairs, tangent frames, gradX/gradY. Meshes are normalised (centred,
// unit area) first unless --no-normalize. One progress line per mesh on stdout. With --out DIR,
// writes DIR/<name>.evals.txt (K lines, "%.17g") and DIR/<name>.evecs.npy (V × K float64,
// C order), <name> being the file name without its extension: both files or neither (staged,
// train/staged_dir.h), and DIR is created only with the first mesh's outputs.
// --prune [--unused-days N]: first removes from the cache what no dfm opens again (old-format
// files, temporary files of killed writes; with --unused-days, cache files not used for N days:
// geom/op_cache_prune.h) and prints what it removed and kept; the meshes are then optional.
// Exit code: 0 all meshes done, 1 at least one failed (each failure is reported and the other
// meshes are still processed), 2 usage error.
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "core/npy.h"
#include "core/timer.h"
#include "geom/mesh_io.h"
#include "geom/op_cache.h"
#include "geom/op_cache_prune.h"
#include "geom/shape_prepare.h"
#include "train/cli_args.h"
#include "train/commands.h"
#include "train/fsutil.h"
#include "train/staged_dir.h"

// "dir/a/b/tr_reg_000.off" → "tr_reg_000" into buf.
static void mesh_name(char *buf, size_t n, const char *path) {
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    snprintf(buf, n, "%s", base);
    char *dot = strrchr(buf, '.');
    if (dot && dot != buf) *dot = 0;
}

static int write_evals(const char *path, const double *evals, int k, DfmError *err) {
    size_t cap = (size_t)k * 32 + 1, len = 0;
    char *text = malloc(cap);
    if (!text) return dfm_error_set(err, "%s: out of memory", path);
    for (int i = 0; i < k; i++) len += (size_t)snprintf(text + len, cap - len, "%.17g\n", evals[i]);
    int rc = fs_write_atomic(path, text, len, err);
    free(text);
    return rc;
}

int cmd_precompute(int argc, char **argv) {
    int k = 128;
    bool normalize = true, no_cache = false, prune = false;
    int unused_days = -1;
    const char *out_dir = NULL;
    OpCacheConfig cfg;
    op_cache_default_config(&cfg);
    const CliOption options[] = {
        {"k", 0, CLI_INT, &k, "K", "eigenpairs per mesh (default 128)", .lo = 1, .hi = 100000},
        {"out", 0, CLI_STRING, &out_dir, "DIR",
         "also write DIR/<name>.evals.txt and DIR/<name>.evecs.npy (V x K float64)", .what = "a directory"},
        {"cache", 0, CLI_STRING, &cfg.dir, "DIR",
         "operator cache directory (default: $DFM_CACHE, else $XDG_CACHE_HOME/dfm,\nelse ~/.cache/dfm)",
         .what = "a non-empty directory"},
        {"no-cache", 0, CLI_FLAG, &no_cache, NULL, "neither read nor write the cache", .what = NULL},
        {"no-normalize", 0, CLI_UNSET, &normalize, NULL,
         "use the coordinates as they are (default: centre, scale to unit area)", .what = NULL},
        {"prune", 0, CLI_FLAG, &prune, NULL,
         "first remove from the cache what no dfm reads again (old-format .dfmops files,\n"
         "temporary files of killed writes); MESH... is then optional",
         .what = NULL},
        {"unused-days", 0, CLI_INT, &unused_days, "N",
         "with --prune, also remove cache files not used for N days (a cache hit counts as a use)", .lo = 0,
         .hi = 100000},
    };
    const CliCommand cmd = {
        .name = "precompute",
        .synopsis = "MESH... [--k K] [--out DIR] [--cache DIR] [--no-cache] [--no-normalize] [--prune [--unused-days N]]",
        .about = "Builds (or loads from the operator cache) each mesh's Laplacian, mass, K eigenpairs,\n"
                 "tangent frames and gradient operators.",
        .options = options,
        .n_options = (int)(sizeof options / sizeof options[0]),
        .max_pos = -1,
        .pos_names = "MESH...",
    };
    const char **meshes = malloc(sizeof(char *) * (size_t)(argc > 1 ? argc : 1));
    if (!meshes) return 1;
    int nm, prc = cli_parse(&cmd, argc, argv, meshes, &nm);
    if (prc != CLI_CONTINUE) {
        free(meshes);
        return prc;
    }
    if (no_cache) cfg.enabled = 0;
    if (unused_days >= 0 && !prune) {
        free(meshes);
        return cli_usage_error(&cmd, "--unused-days needs --prune");
    }
    if (prune) {
        if (no_cache) {
            free(meshes);
            return cli_usage_error(&cmd, "--prune and --no-cache: nothing to prune without a cache");
        }
        DfmError err = {0};
        OpCachePruneStats st;
        char dir[4096] = "";
        int rc = op_cache_dir(&cfg, dir, sizeof dir, &err) ||
                 op_cache_prune(&cfg, unused_days >= 0 ? (long long)unused_days * 86400 : -1, (long long)time(NULL),
                                &st, &err);
        if (rc) {
            fprintf(stderr, "dfm precompute: --prune: %s\n", err.msg);
            free(meshes);
            return 1;
        }
        printf("dfm precompute: cache %s: removed %d old-format, %d temporary and %d unused file(s), %.1f MB; "
               "kept %d file(s), %.1f MB\n",
               dir, st.removed_old_format, st.removed_tmp, st.removed_unused, (double)st.bytes_removed / 1e6, st.kept,
               (double)st.bytes_kept / 1e6);
        fflush(stdout);
        if (nm == 0) {
            free(meshes);
            return 0;
        }
    }
    if (nm == 0) {
        free(meshes);
        return cli_usage_error(&cmd, "no mesh given");
    }
    cfg.normalized = normalize;
    // Two meshes with the same name would overwrite each other's outputs.
    if (out_dir) {
        for (int i = 0; i < nm; i++)
            for (int j = i + 1; j < nm; j++) {
                char a[1024], b[1024];
                mesh_name(a, sizeof a, meshes[i]);
                mesh_name(b, sizeof b, meshes[j]);
                if (!strcmp(a, b)) {
                    fprintf(stderr, "dfm precompute: '%s' and '%s' would both write %s/%s.*; rename one\n",
                            meshes[i], meshes[j], out_dir, a);
                    free(meshes);
                    return 2;
                }
            }
        if (fs_is_file(out_dir)) {
            fprintf(stderr, "dfm precompute: --out '%s' is a file, not a directory\n", out_dir);
            free(meshes);
            return 2;
        }
        // DIR itself is created with the first mesh's outputs (none for a mesh that fails).
    }
    char cache_dir[4096] = "";
    if (cfg.enabled) {
        DfmError err = {0};
        if (op_cache_dir(&cfg, cache_dir, sizeof cache_dir, &err)) snprintf(cache_dir, sizeof cache_dir, "(none)");
    }
    printf("dfm precompute: %d mesh(es), K=%d, %s, cache %s\n", nm, k, normalize ? "normalised" : "not normalised",
           cfg.enabled ? cache_dir : "disabled");
    fflush(stdout);
    int failed = 0;
    for (int i = 0; i < nm; i++) {
        DfmError err = {0};
        Mesh m = {0};
        Operators ops = {0};
        char name[1024];
        mesh_name(name, sizeof name, meshes[i]);
        double t0 = dfm_now_ms();
        OpCacheStatus st = OP_CACHE_DISABLED;
        int ok = (normalize ? geom_shape_read(&m, NULL, meshes[i], &err) : mesh_read(meshes[i], &m, &err)) == 0;
        if (ok && k > m.nv - 1) {
            dfm_error_set(&err, "%s: --k %d needs more than %d vertices (the mesh has %d)", meshes[i], k, k, m.nv);
            ok = 0;
        }
        ShapeOpsInfo info = {.status = OP_CACHE_DISABLED};
        if (ok) ok = geom_shape_operators(&ops, &info, &m, &(ShapeOpsOptions){.k = k, .cache = &cfg}, &err) == 0;
        st = info.status;
        if (ok && out_dir) {
            // Both files or neither: staged beside DIR, moved in together.
            StagedDir stage;
            char p[8192];
            ok = staged_dir_begin(&stage, out_dir, &err) == 0;
            if (ok) {
                snprintf(p, sizeof p, "%s/%s.evals.txt", stage.stage, name);
                ok = write_evals(p, ops.evals, k, &err) == 0;
            }
            if (ok) {
                snprintf(p, sizeof p, "%s/%s.evecs.npy", stage.stage, name);
                ok = npy_write_f64(p, ops.evecs, ops.nv, ops.k, &err) == 0;
            }
            if (ok) ok = staged_dir_commit(&stage, NULL, &err) == 0;
            else staged_dir_abort(&stage);
        }
        double t1 = dfm_now_ms();
        if (ok) {
            static const char *what[] = {"built", "loaded from cache", "built, cached", "rebuilt, cached",
                                         "built, NOT cached (see the warning)"};
            printf("[%d/%d] %s: V=%d F=%d K=%d lambda_2=%.6g lambda_K=%.6g: %s in %.0f ms\n", i + 1, nm, name, m.nv,
                   m.nf, k, k > 1 ? ops.evals[1] : ops.evals[0], ops.evals[k - 1], what[st], t1 - t0);
        } else {
            printf("[%d/%d] %s: FAILED\n", i + 1, nm, name);
            fprintf(stderr, "dfm precompute: %s\n", err.msg);
            failed++;
        }
        fflush(stdout);
        geom_operators_free(&ops);
        mesh_free(&m);
    }
    free(meshes);
    if (failed) {
        fprintf(stderr, "dfm precompute: %d of %d mesh(es) failed\n", failed, nm);
        return 1;
    }
    return 0;
}
