// Datasets of meshes for training and evaluation.
//
// Layout (FAUST_r's, which works as is; the demo data is written the same way):
//   DIR/off/<name>.off|.obj|.ply   meshes (or directly DIR/<name>.<ext>)
//   DIR/corres/<name>.vts          optional ground truth (line i = template point i)
//   DIR/corres/<name>.sym.vts      optional symmetric ground truth: line i = the vertex at the
//                                  left-right mirror image of template point i (FAUST_r has it);
//                                  dfm eval uses it to tell flipped maps from bad ones
//   DIR/train.txt, DIR/test.txt    optional split lists, one name per line
// Without split lists every mesh found is in both splits (sorted by name). Validation shapes
// are carved out of the training list (dataset_split_validation).
//
// Shapes are read (validated, then centred and scaled to unit area, docs/conventions.md; by
// geom_shape_read, geom/shape_prepare.h, as every command reads its meshes) in parallel.
// Operators are not kept by default: they come from a provider (train/ops_provider.h:
// geom_shape_operators through the on-disk op cache), precomputed once in parallel with a progress bar and fetched per
// step, so memory does not grow with the dataset (80 FAUST_r shapes' operators are about
// 0.5 GB); small datasets can keep them in memory.
//
// Pairs: training uses all ordered pairs (i, j), i != j, of the training shapes,
// shuffled with a seed; evaluation all pairs i < j of the test list or a pairs file
// ("src tgt" per line).
#ifndef DFM_TRAIN_DATASET_H
#define DFM_TRAIN_DATASET_H

#include <stdbool.h>
#include <stdint.h>

#include "core/error.h"
#include "core/rng.h"
#include "geom/mesh.h"
#include "geom/mesh_normalize.h"
#include "geom/operators.h"
#include "train/data_dir.h"
#include "train/progress.h"

#define DATASET_NAME_MAX 128

// Appended to the errors for a missing or empty dataset directory: the layout dfm expects and
// how to point it at a dataset (the README's section "Data" says where FAUST_r and SMAL_r come
// from; docs/formats.md has the layout).
#define DATASET_LAYOUT_HELP                                                                          \
    "dfm expects <dir>/off/<name>.off (or .obj, .ply), optional ground truth <dir>/corres/<name>.vts " \
    "(1-based vertex ids) and optional split lists <dir>/train.txt, <dir>/test.txt. FAUST_r and "    \
    "SMAL_r do not come with dfm: README.md, section \"Data\", says where to download them. Point "  \
    "dfm at a dataset with data.dir in the config, --set data.dir=DIR (dfm train) or --data DIR "     \
    "(dfm eval); a relative path is taken from the current directory. " DATA_DIR_RULE_HELP

typedef struct Shape {
    char name[DATASET_NAME_MAX];
    char path[4096];            // mesh file
    char gt_path[4096];         // "" when there is no ground truth file
    bool loaded;
    Mesh mesh;                  // normalised (unit area, centred)
    MeshNormalization norm;     // to undo it (coloured output meshes)
    int *gt;                    // (n_gt) 0-based vertex ids, or NULL
    int n_gt;
    char sym_path[4096];        // "" when there is no symmetric ground truth file
    int *sym;                   // (n_sym) 0-based vertex ids, or NULL
    int n_sym;
    Operators ops;              // valid when has_ops (kept in memory; a ShapeData views it)
    bool has_ops;
} Shape;

typedef struct Dataset {
    char dir[4096];
    Shape *shapes;   // (n) the union of the splits, in list order (train first)
    int n;
    int *train;      // (n_train) indices into shapes
    int n_train;
    int *test;       // (n_test)
    int n_test;
    int *val;        // (n_val) validation shapes, taken out of train (dataset_split_validation)
    int n_val;
    bool has_lists;  // split lists were found
} Dataset;

// Operators from somewhere (the op cache): get builds or loads the operators of the
// normalised mesh m with k eigenpairs; release frees them. Must be thread-safe.
typedef struct OpsProvider {
    int (*get)(void *ctx, const Shape *s, int k, Operators *out, DfmError *err);
    void (*release)(void *ctx, Operators *ops);
    void *ctx;
} OpsProvider;

// Finds the shapes of dir (split lists train_list / test_list relative to dir, "" or
// missing files = no lists). Checks that every listed mesh exists. Reads nothing else.
int dataset_open(Dataset *ds, const char *dir, const char *train_list, const char *test_list, DfmError *err);
// A dataset of the given mesh files (n ≥ 1), in argument order (not sorted): shape i is
// paths[i], named by its file name without the extension; no ground truth, no split lists
// (both splits are all shapes). Checks that each path names an existing .off/.obj/.ply file
// (dataset_load refuses one that is not a regular file).
int dataset_from_files(Dataset *ds, const char *const *paths, int n, DfmError *err);
// A dataset of meshes in memory (n ≥ 1, validated as mesh_read leaves them), in argument
// order: shape i is a copy of meshes[i], centred and scaled to unit area as dataset_load does
// for a file, named names[i] (also its path in messages), already loaded; no ground truth, no
// split lists.
int dataset_from_meshes(Dataset *ds, const Mesh *const *meshes, const char *const *names, int n, DfmError *err);
void dataset_free(Dataset *ds, const OpsProvider *ops);
int dataset_find(const Dataset *ds, const char *name);  // index of the first shape so named, or -1

// Reads, validates and normalises the meshes `which` (n) and their ground truth, in
// parallel. need_gt: a missing .vts is an error. Already loaded shapes are skipped.
int dataset_load(Dataset *ds, const int *which, int n, bool need_gt, DfmError *err);

// Makes sure the operators (k eigenpairs) of `which` exist (the provider caches them),
// in parallel over shapes, with a progress bar on `progress_out` (NULL: silent);
// keep: hold them in memory (Shape.ops) rather than releasing them.
int dataset_precompute(Dataset *ds, const int *which, int n, int k, const OpsProvider *ops, bool keep,
                       FILE *progress_out, DfmError *err);

// The operators of shape i: the in-memory ones (*owned = false) or fetched from the
// provider (*owned = true: release them with ops->release).
int dataset_shape_ops(const Dataset *ds, int i, int k, const OpsProvider *ops, Operators *out, bool *owned,
                      DfmError *err);

// Takes the validation shapes out of the training shapes: the last val_last of the training
// list (val_last > 0), or those named in val_list (a names file relative to the dataset
// directory, like the split lists; every name must be a training shape). ds->val keeps the
// list order; at least 2 training shapes must remain. Neither given: no validation shapes.
// Returns 0, or -1 with err naming the list and the shape.
int dataset_split_validation(Dataset *ds, const char *val_list, int val_last, DfmError *err);

// The validation pairs: all pairs (a, b), a before b in ds->val (scored a → b, as the test
// pairs), or, when 0 < cap < their count, cap of them drawn with seed; sorted by (target,
// source) shape index, the order dfm eval scores pairs in. Needs n_val >= 2.
// Outputs: *pairs (2 n) malloc'd as (src, tgt) shape indices.
int dataset_val_pairs(const Dataset *ds, int cap, uint64_t seed, int **pairs, int *n, DfmError *err);

// All ordered pairs (i, j), i != j, of the training shapes, shuffled by rng.
// Outputs: *pairs (2 n) malloc'd as (src, tgt) shape indices.
int dataset_train_pairs(const Dataset *ds, Rng *rng, int **pairs, int *n, DfmError *err);
// All pairs i < j of the test list, in list order.
int dataset_test_pairs(const Dataset *ds, int **pairs, int *n, DfmError *err);
// Pairs from a file (train/pairs_file.h): "src tgt" per line, '#' comments and blank lines
// skipped; a name not in the dataset is an error naming the line. Self-pairs are skipped and
// repeated pairs counted once, each with a warning on stderr naming the first line.
int dataset_read_pairs(const Dataset *ds, const char *path, int **pairs, int *n, DfmError *err);

#endif
