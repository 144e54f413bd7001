// Perturbed datasets with the ground truth carried through (see perturb.h).
#include "train/perturb.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

#include "core/atomic_file.h"
#include "core/hash.h"
#include "core/rng.h"
#include "fmap/eval.h"
#include "geom/decimate.h"
#include "geom/mesh_edit.h"
#include "geom/mesh_io.h"
#include "geom/mesh_noise.h"
#include "geom/mesh_normalize.h"
#include "geom/mesh_permute.h"
#include "geom/mesh_validate.h"
#include "geom/normals.h"
#include "geom/remesh.h"
#include "geom/surface_project.h"
#include "geom/vertex_track.h"
#include "geom/vts_io.h"
#include "train/dataset.h"
#include "train/fsutil.h"

// Measured on the 20 FAUST_r test shapes with the default options: Botsch-Kobbelt remeshing
// gives this fraction of the 2 / (√3 L²) vertices per unit area (remesh_expected_vertices).
#define ANISO_COUNT_CALIBRATION 0.944

static const char *KIND_NAMES[PERTURB_N_KINDS] = {"aniso", "decimate", "noise", "shuffle"};

const char *perturb_kind_name(PerturbKind k) { return k >= 0 && k < PERTURB_N_KINDS ? KIND_NAMES[k] : "?"; }

int perturb_kind_from_name(const char *s) {
    for (int k = 0; k < PERTURB_N_KINDS; k++)
        if (!strcmp(s, KIND_NAMES[k])) return k;
    return -1;
}

PerturbOptions perturb_default_options(void) {
    return (PerturbOptions){.seed = 1,
                            .shuffle = true,
                            .noise_sigma = 0.2,
                            .decimate_min = 2000,
                            .decimate_max = 3000,
                            .aniso_min = 4700,
                            .aniso_max = 6300,
                            .aniso_ratio = 3};
}

void perturbed_shape_free(PerturbedShape *ps) {
    mesh_free(&ps->mesh);
    free(ps->vertex_of);
    free(ps->true_pos);
    free(ps->track_err);
    memset(ps, 0, sizeof *ps);
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

// Integer uniform in [lo, hi].
static int draw_between(Rng *rng, int lo, int hi) { return lo + (int)rng_below(rng, (uint64_t)(hi - lo + 1)); }

// The aniso sizing of a shape: the ramp along x between the 40% and 60% quantiles of the
// vertices' x, lengths in ratio opt->aniso_ratio, scaled for the target count.
static int aniso_sizing(AxisSizing *az, const Mesh *in, int dense_side, int target, double ratio, DfmError *err) {
    double *x = malloc((size_t)in->nv * sizeof *x);
    if (!x) return dfm_error_set(err, "perturb: out of memory");
    for (int v = 0; v < in->nv; v++) x[v] = in->verts[3 * v] * dense_side;  // dense at the low end
    qsort(x, (size_t)in->nv, sizeof *x, cmp_double);
    *az = (AxisSizing){.axis = {dense_side, 0, 0},
                       .lo = x[(int)(0.4 * (in->nv - 1))],
                       .hi = x[(int)(0.6 * (in->nv - 1))],
                       .len_lo = 1 / sqrt(ratio),
                       .len_hi = sqrt(ratio)};
    free(x);
    if (!(az->hi > az->lo)) return dfm_error_set(err, "perturb: the shape has no extent along x");
    // The expected count scales as 1 / s² with the lengths.
    double e1 = ANISO_COUNT_CALIBRATION * remesh_expected_vertices(in, axis_sizing, az);
    double s = sqrt(e1 / target);
    az->len_lo *= s;
    az->len_hi *= s;
    return 0;
}

// Checks a perturbed mesh against its source (see perturb.h). name for messages.
static int check_mesh(const Mesh *out, const Mesh *in, const char *name, const char *kind, DfmError *err) {
    MeshValidateOptions o = mesh_validate_defaults();
    o.quiet = true;
    o.keep_bad_faces = true;
    MeshValidation r_in, r_out;
    Mesh a, b;
    if (mesh_copy(&a, in)) return dfm_error_set(err, "perturb: out of memory");
    if (mesh_copy(&b, out)) {
        mesh_free(&a);
        return dfm_error_set(err, "perturb: out of memory");
    }
    int rc = mesh_validate(&a, name, &o, &r_in, err) || mesh_validate(&b, name, &o, &r_out, err);
    mesh_free(&a);
    mesh_free(&b);
    if (rc) return -1;
    if (r_out.n_repeated_index || r_out.n_zero_area || r_out.n_duplicate || r_out.n_unreferenced ||
        r_out.n_nonmanifold_edges || r_out.n_nonmanifold_verts || r_out.n_misoriented_edges)
        return dfm_error_set(err,
                             "perturb: %s/%s fails validation (repeated %d, zero-area %d, duplicate %d, unreferenced %d, "
                             "non-manifold edges %d / vertices %d, misoriented %d); please report this as a bug",
                             kind, name, r_out.n_repeated_index, r_out.n_zero_area, r_out.n_duplicate,
                             r_out.n_unreferenced, r_out.n_nonmanifold_edges, r_out.n_nonmanifold_verts,
                             r_out.n_misoriented_edges);
    if (r_out.n_components != r_in.n_components)
        return dfm_error_set(err, "perturb: %s/%s has %d components, the source %d; please report this as a bug", kind,
                             name, r_out.n_components, r_in.n_components);
    // E from the faces: 2E = 3F + (boundary edges), each boundary edge counted once.
    long e_in = (3L * in->nf + r_in.n_boundary_edges) / 2, e_out = (3L * out->nf + r_out.n_boundary_edges) / 2;
    long chi_in = in->nv - e_in + in->nf, chi_out = out->nv - e_out + out->nf;
    if (chi_in != chi_out)
        return dfm_error_set(err, "perturb: %s/%s has Euler characteristic %ld, the source %ld; please report this as a bug",
                             kind, name, chi_out, chi_in);
    return 0;
}

int perturb_shape(PerturbedShape *out, const Mesh *in, const char *name, PerturbKind kind,
                  const PerturbOptions *opt, DfmError *err) {
    memset(out, 0, sizeof *out);
    int V = in->nv;
    Rng rng;
    uint64_t h = dfm_hash_combine(dfm_hash_combine(opt->seed, (uint64_t)kind + 1), dfm_fnv1a64(name, strlen(name)));
    rng_seed(&rng, h);
    out->vertex_of = malloc((size_t)V * sizeof *out->vertex_of);
    out->true_pos = malloc((size_t)V * 3 * sizeof *out->true_pos);
    out->track_err = calloc((size_t)V, sizeof *out->track_err);
    double *normals = malloc((size_t)V * 3 * sizeof *normals);
    int *start = malloc((size_t)V * sizeof *start);
    int rc = 0;
    if (!out->vertex_of || !out->true_pos || !out->track_err || !normals || !start) {
        rc = dfm_error_set(err, "perturb: out of memory (%d vertices)", V);
        goto fail;
    }
    memcpy(out->true_pos, in->verts, (size_t)V * 3 * sizeof *out->true_pos);
    out->target_vertices = V;
    if (kind == PERTURB_ANISO || kind == PERTURB_DECIMATE) {
        if (geom_vertex_normals(normals, in, NULL, err)) goto fail;
        if (kind == PERTURB_ANISO) {
            out->dense_side = rng_below(&rng, 2) ? 1 : -1;
            out->target_vertices = draw_between(&rng, opt->aniso_min, opt->aniso_max);
            AxisSizing az;
            if (aniso_sizing(&az, in, out->dense_side, out->target_vertices, opt->aniso_ratio, err) ||
                remesh_adaptive(&out->mesh, start, in, axis_sizing, &az, NULL, err))
                goto fail;
        } else {
            out->target_vertices = draw_between(&rng, opt->decimate_min, opt->decimate_max);
            DecimateOptions dop = decimate_default_options(out->target_vertices);
            if (decimate_qem(&out->mesh, start, in, &dop, err)) goto fail;
        }
        if (vertex_track_nearest(out->vertex_of, &out->mesh, in->verts, normals, start, V, err) ||
            vertex_track_errors(out->track_err, &out->n_exact, &out->mesh, in->verts, normals, out->vertex_of, V,
                                err))
            goto fail;
    } else {
        if (mesh_copy(&out->mesh, in)) {
            rc = dfm_error_set(err, "perturb: out of memory");
            goto fail;
        }
        if (kind == PERTURB_NOISE) {
            if (mesh_normal_noise(&out->mesh, opt->noise_sigma * mesh_mean_edge_length(in), &rng, err)) goto fail;
            memcpy(out->true_pos, out->mesh.verts, (size_t)V * 3 * sizeof *out->true_pos);
        }
        for (int v = 0; v < V; v++) out->vertex_of[v] = v;
        out->n_exact = V;
    }
    if (opt->shuffle || kind == PERTURB_SHUFFLE) {
        int *perm = malloc((size_t)out->mesh.nv * sizeof *perm);
        if (!perm) {
            rc = dfm_error_set(err, "perturb: out of memory");
            goto fail;
        }
        random_permutation(perm, out->mesh.nv, &rng);
        rc = mesh_permute_vertices(&out->mesh, perm, err);
        for (int v = 0; v < V && !rc; v++) out->vertex_of[v] = perm[out->vertex_of[v]];
        free(perm);
        if (rc) goto fail;
    }
    if (check_mesh(&out->mesh, in, name, perturb_kind_name(kind), err)) goto fail;
    out->min_angle_deg = 180;
    for (int f = 0; f < out->mesh.nf; f++) {
        const int *t = out->mesh.faces + 3 * f;
        const double *x = out->mesh.verts;
        double a = tri_min_angle_deg(x + 3 * t[0], x + 3 * t[1], x + 3 * t[2]);
        out->min_angle_deg = fmin(out->min_angle_deg, a);
        out->n_faces_below_20 += a < 20;
    }
    free(normals);
    free(start);
    return 0;
fail:
    free(normals);
    free(start);
    perturbed_shape_free(out);
    return -1;
}

// ---------------------------------------------------------------- the dataset

typedef struct Source {
    char name[DATASET_NAME_MAX];
    Mesh mesh;
    int *gt, n_gt;    // 0-based
    int *sym, n_sym;  // 0-based, or NULL
} Source;

static int write_vts(const char *path, const int *ids, int n, DfmError *err) {
    AtomicFile af;
    if (atomic_file_open(&af, path, "w", err)) return -1;
    for (int i = 0; i < n; i++) fprintf(af.f, "%d\n", ids[i] + 1);  // 1-based
    return atomic_file_commit(&af, err);
}

// The ground-truth map's score over all pairs i < j (dfm eval's protocol): mean over pairs,
// *gt_x100 for the ground-truth vertex map (fmap_gt_pointmap), *best_x100 for the best vertex
// map (fmap_best_vertex_map: no vertex map scores lower). meshes (n), gts (n) (n_gt each). One
// geodesic table per target at a time (each is about 70 MB on FAUST_r), targets in parallel.
// Returns 0 or -1.
static int gt_floor(double *gt_x100, double *best_x100, const Mesh *meshes, int *const *gts, int n_gt, int n,
                    DfmError *err) {
    double *pair_err = calloc(2 * (size_t)n * (size_t)n, sizeof *pair_err);  // [i * n + j], then best's
    DfmError *errs = calloc((size_t)n, sizeof *errs);
    int *failed = calloc((size_t)n, sizeof *failed);
    if (!pair_err || !errs || !failed) {
        free(pair_err);
        free(errs);
        free(failed);
        return dfm_error_set(err, "perturb: out of memory");
    }
#pragma omp parallel for schedule(dynamic, 1)
    for (int j = 1; j < n; j++) {
        FmapGeoTable tab;
        if (fmap_geo_table_build(&tab, &meshes[j], gts[j], n_gt, &errs[j])) {
            failed[j] = 1;
            continue;
        }
        for (int i = 0; i < j && !failed[j]; i++) {
            int *p2p = malloc((size_t)meshes[i].nv * sizeof *p2p);
            failed[j] = !p2p ? dfm_error_set(&errs[j], "out of memory")
                             : fmap_gt_pointmap(p2p, meshes[i].nv, gts[i], gts[j], n_gt, meshes[j].nv, &errs[j]) ||
                                   fmap_eval_pair(NULL, &pair_err[(size_t)i * n + j], p2p, meshes[i].nv, gts[i],
                                                  gts[j], n_gt, &tab, &errs[j]) ||
                                   fmap_best_vertex_map(p2p, meshes[i].nv, gts[i], gts[j], n_gt, &tab, &errs[j]) ||
                                   fmap_eval_pair(NULL, &pair_err[(size_t)(n + i) * n + j], p2p, meshes[i].nv,
                                                  gts[i], gts[j], n_gt, &tab, &errs[j]);
            free(p2p);
        }
        fmap_geo_table_free(&tab);
    }
    int rc = 0;
    for (int j = 1; j < n && !rc; j++)
        if (failed[j]) rc = dfm_error_set(err, "perturb: ground-truth floor: %s", errs[j].msg);
    double sum = 0, sum_best = 0;
    int np = 0;
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++)
            sum += pair_err[(size_t)i * n + j], sum_best += pair_err[(size_t)(n + i) * n + j], np++;
    *gt_x100 = np ? sum / np : NAN;
    *best_x100 = np ? sum_best / np : NAN;
    free(pair_err);
    free(errs);
    free(failed);
    return rc ? -1 : 0;
}

static int write_variant(const char *out_dir, PerturbKind kind, const Source *src, int n, const PerturbOptions *opt,
                         bool floor, FILE *log, DfmError *err) {
    const char *kname = perturb_kind_name(kind);
    char dir[4096], path[4096 + 256];
    if (snprintf(dir, sizeof dir, "%s/%s", out_dir, kname) >= (int)sizeof dir)
        return dfm_error_set(err, "perturb: output path too long");
    snprintf(path, sizeof path, "%s/off", dir);
    if (fs_mkdir_p(path, err)) return -1;
    snprintf(path, sizeof path, "%s/corres", dir);
    if (fs_mkdir_p(path, err)) return -1;
    PerturbedShape *ps = calloc((size_t)n, sizeof *ps);
    DfmError *errs = calloc((size_t)n, sizeof *errs);
    int *failed = calloc((size_t)n, sizeof *failed);
    if (!ps || !errs || !failed) {
        free(ps);
        free(errs);
        free(failed);
        return dfm_error_set(err, "perturb: out of memory");
    }
#pragma omp parallel for schedule(dynamic, 1)
    for (int i = 0; i < n; i++) failed[i] = perturb_shape(&ps[i], &src[i].mesh, src[i].name, kind, opt, &errs[i]) != 0;
    int rc = 0;
    for (int i = 0; i < n && !rc; i++)
        if (failed[i]) rc = dfm_error_set(err, "%s", errs[i].msg);
    int **gt_new = calloc((size_t)n, sizeof *gt_new);
    Mesh *meshes = calloc((size_t)n, sizeof *meshes);
    if (!rc && (!gt_new || !meshes)) rc = dfm_error_set(err, "perturb: out of memory");
    // Per shape: the mesh, the carried ground truth, the statistics.
    AtomicFile csv;
    bool csv_open = false;
    if (!rc) {
        snprintf(path, sizeof path, "%s/perturb.csv", dir);
        rc = atomic_file_open(&csv, path, "w", err);
        csv_open = !rc;
        if (!rc)
            fprintf(csv.f, "name,vertices,faces,target_vertices,dense_side,min_angle_deg,faces_below_20deg,"
                           "track_mean_x100,track_max_x100,track_exact_fraction\n");
    }
    double tr_sum = 0, tr_max = 0, ang_min = 180;
    int v_min = 1 << 30, v_max = 0, below20 = 0;
    for (int i = 0; i < n && !rc; i++) {
        const Source *s = &src[i];
        PerturbedShape *p = &ps[i];
        int *ids = malloc((size_t)s->n_gt * sizeof *ids);
        if (!ids) {
            rc = dfm_error_set(err, "perturb: out of memory");
            break;
        }
        gt_new[i] = ids;
        double area = mesh_area(&p->mesh), m = 0, mx = 0;
        for (int k = 0; k < s->n_gt; k++) {
            ids[k] = p->vertex_of[s->gt[k]];
            double e = p->track_err[s->gt[k]] / sqrt(area) * 100;
            m += e;
            mx = fmax(mx, e);
        }
        m /= s->n_gt;
        tr_sum += m;
        tr_max = fmax(tr_max, mx);
        ang_min = fmin(ang_min, p->min_angle_deg);
        below20 += p->n_faces_below_20;
        v_min = p->mesh.nv < v_min ? p->mesh.nv : v_min;
        v_max = p->mesh.nv > v_max ? p->mesh.nv : v_max;
        fprintf(csv.f, "%s,%d,%d,%d,%d,%.3f,%d,%.4f,%.4f,%.4f\n", s->name, p->mesh.nv, p->mesh.nf, p->target_vertices,
                p->dense_side, p->min_angle_deg, p->n_faces_below_20, m, mx, (double)p->n_exact / s->mesh.nv);
        snprintf(path, sizeof path, "%s/off/%s.off", dir, s->name);
        rc = mesh_write_off(path, &p->mesh, err);
        snprintf(path, sizeof path, "%s/corres/%s.vts", dir, s->name);
        if (!rc) rc = write_vts(path, ids, s->n_gt, err);
        if (!rc && s->sym) {
            int *sy = malloc((size_t)s->n_sym * sizeof *sy);
            if (!sy) {
                rc = dfm_error_set(err, "perturb: out of memory");
                break;
            }
            for (int k = 0; k < s->n_sym; k++) sy[k] = p->vertex_of[s->sym[k]];
            snprintf(path, sizeof path, "%s/corres/%s.sym.vts", dir, s->name);
            rc = write_vts(path, sy, s->n_sym, err);
            free(sy);
        }
        meshes[i] = p->mesh;  // borrowed for the floor
    }
    if (csv_open) {
        if (rc) atomic_file_abort(&csv);
        else rc = atomic_file_commit(&csv, err);
    }
    if (!rc) {  // the split list and the options
        char *txt = malloc((size_t)n * (DATASET_NAME_MAX + 1) + 1);
        size_t len = 0;
        if (!txt) rc = dfm_error_set(err, "perturb: out of memory");
        for (int i = 0; i < n && !rc; i++) len += (size_t)sprintf(txt + len, "%s\n", src[i].name);
        snprintf(path, sizeof path, "%s/test.txt", dir);
        if (!rc) rc = fs_write_atomic(path, txt, len, err);
        free(txt);
        char opts[1024];
        int ol = snprintf(opts, sizeof opts,
                          "dfm perturb: variant %s, seed %llu, shuffle %d, noise_sigma %g, decimate %d:%d, aniso %d:%d, "
                          "aniso_ratio %g\n",
                          kname, (unsigned long long)opt->seed, opt->shuffle, opt->noise_sigma, opt->decimate_min,
                          opt->decimate_max, opt->aniso_min, opt->aniso_max, opt->aniso_ratio);
        snprintf(path, sizeof path, "%s/perturb.txt", dir);
        if (!rc) rc = fs_write_atomic(path, opts, (size_t)ol, err);
    }
    double fl = NAN, fl_best = NAN;
    if (!rc && floor) rc = gt_floor(&fl, &fl_best, meshes, gt_new, src[0].n_gt, n, err);
    if (!rc && log) {
        fprintf(log, "%-9s %6d  %5d-%-5d  %9.2f  %9d  %11.3f  %10.3f", kname, n, v_min, v_max, ang_min, below20,
                tr_sum / n, tr_max);
        if (floor) fprintf(log, "  %14.3f  %14.3f", fl, fl_best);
        fprintf(log, "\n");
    }
    for (int i = 0; i < n; i++) {
        if (gt_new) free(gt_new[i]);
        perturbed_shape_free(&ps[i]);
    }
    free(gt_new);
    free(meshes);
    free(ps);
    free(errs);
    free(failed);
    return rc ? -1 : 0;
}

int perturb_dataset_write(const char *src_dir, const char *list, const char *out_dir,
                          const bool want[PERTURB_N_KINDS], const PerturbOptions *opt, bool floor, FILE *log,
                          DfmError *err) {
    if (opt->decimate_min < 4 || opt->decimate_max < opt->decimate_min || opt->aniso_min < 4 ||
        opt->aniso_max < opt->aniso_min || !(opt->aniso_ratio >= 1) || !(opt->noise_sigma >= 0))
        return dfm_error_set(err, "perturb: bad options (decimate %d:%d, aniso %d:%d, ratio %g, sigma %g)",
                             opt->decimate_min, opt->decimate_max, opt->aniso_min, opt->aniso_max, opt->aniso_ratio,
                             opt->noise_sigma);
    Dataset ds;
    if (dataset_open(&ds, src_dir, NULL, list, err)) return -1;
    if (!ds.has_lists) {
        dataset_free(&ds, NULL);
        return dfm_error_set(err, "perturb: no list '%s' in %s (name the shapes to perturb with --list)", list, src_dir);
    }
    int n = ds.n_test;
    Source *src = calloc((size_t)n, sizeof *src);
    DfmError *errs = calloc((size_t)n, sizeof *errs);
    int *failed = calloc((size_t)n, sizeof *failed);
    int rc = (!src || !errs || !failed) ? dfm_error_set(err, "perturb: out of memory") : 0;
#pragma omp parallel for schedule(dynamic, 1)
    for (int i = 0; i < n; i++) {
        if (rc) continue;
        const Shape *s = &ds.shapes[ds.test[i]];
        Source *o = &src[i];
        snprintf(o->name, sizeof o->name, "%s", s->name);
        if (!s->gt_path[0]) {
            failed[i] = dfm_error_set(&errs[i], "perturb: %s has no ground truth (expected %s/corres/%s.vts)", s->name,
                                      src_dir, s->name);
            continue;
        }
        failed[i] = mesh_read(s->path, &o->mesh, &errs[i]) || vts_read(s->gt_path, o->mesh.nv, &o->gt, &o->n_gt, &errs[i]) ||
                    (s->sym_path[0] && vts_read(s->sym_path, o->mesh.nv, &o->sym, &o->n_sym, &errs[i]));
    }
    for (int i = 0; i < n && !rc; i++)
        if (failed[i]) rc = dfm_error_set(err, "%s", errs[i].msg);
    for (int i = 0; i < n && !rc; i++)
        if (src[i].n_gt != src[0].n_gt)
            rc = dfm_error_set(err, "perturb: %s has %d ground-truth lines, %s has %d", src[i].name, src[i].n_gt,
                               src[0].name, src[0].n_gt);
    if (!rc && log) {
        fprintf(log, "track: geodesic distance on the new mesh from each template point's ground-truth vertex to its\n"
                     "true position, x100 / sqrt(area): the mean over points (averaged over shapes) and the largest.\n"
                     "GT floor: the ground-truth vertex map scored like dfm eval, mean over all pairs i < j;\n"
                     "best map: the best vertex map (each shared source vertex sent to the 1-median of its points'\n"
                     "partners), the lowest score any map from vertices to vertices can reach on these pairs.\n");
        fprintf(log, "%-9s %6s  %-11s  %9s  %9s  %11s  %10s%s\n", "variant", "shapes", "vertices", "min angle",
                "faces<20", "track mean", "track max", floor ? "  GT floor x100  best map x100" : "");
        if (floor) {
            Mesh *meshes = malloc((size_t)n * sizeof *meshes);
            int **gts = malloc((size_t)n * sizeof *gts);
            double fl = NAN, fl_best = NAN;
            if (!meshes || !gts) rc = dfm_error_set(err, "perturb: out of memory");
            for (int i = 0; i < n && !rc; i++) meshes[i] = src[i].mesh, gts[i] = src[i].gt;
            if (!rc) rc = gt_floor(&fl, &fl_best, meshes, gts, src[0].n_gt, n, err);
            if (!rc)
                fprintf(log, "%-9s %6d  %-11s  %9s  %9s  %11s  %10s  %14.3f  %14.3f\n", "source", n, "", "", "", "", "",
                        fl, fl_best);
            free(meshes);
            free(gts);
        }
    }
    for (int k = 0; k < PERTURB_N_KINDS && !rc; k++)
        if (want[k]) rc = write_variant(out_dir, (PerturbKind)k, src, n, opt, floor, log, err);
    for (int i = 0; src && i < n; i++) {
        mesh_free(&src[i].mesh);
        free(src[i].gt);
        free(src[i].sym);
    }
    free(src);
    free(errs);
    free(failed);
    dataset_free(&ds, NULL);
    return rc ? -1 : 0;
}
