// The embedded demo dataset: deformable shapes with known correspondences, generated
// procedurally (no download), in the FAUST_r layout so the same dataset code loads it:
//   DIR/off/demo_XX.off, DIR/corres/demo_XX.vts, DIR/train.txt, DIR/test.txt
//
// The template is a starfish-like "creature": a sphere carrying a head, two arms, two
// legs and a tail of different sizes at irregular directions (no symmetry, so a map
// and its mirror image are told apart), written as a radial function over the unit
// sphere, x(u) = r(u) u. Each shape:
//   - is sampled independently (remeshed): a geodesic sphere of a random frequency
//     (V = 10 nu^2 + 2, nu in [12, 16], about 1.4k-2.6k vertices), randomly rotated and
//     jittered, so connectivity and vertex positions differ from shape to shape;
//   - gets its own pose: each limb bent about its base by a random angle, a twist
//     about the vertical axis and a mild anisotropic stretch;
//   - has its vertices shuffled.
// Ground truth: n_gt fixed template points (a Fibonacci lattice on the sphere); line i of
// every .vts names the vertex whose sphere parameter is nearest to template point i,
// exactly the FAUST_r convention (several lines may name the same vertex).
#ifndef DFM_TRAIN_DEMO_DATA_H
#define DFM_TRAIN_DEMO_DATA_H

#include <stdint.h>

#include "core/error.h"
#include "geom/mesh.h"

// Largest geodesic-sphere frequency: V = 10·320² + 2 = 1,024,002 vertices (large-mesh benchmarks).
#define DEMO_FREQ_MAX 320

typedef struct DemoDataOptions {
    int n_shapes;   // 20
    int n_train;    // 14 (the rest is the test split)
    int n_gt;       // 1000 template points
    int freq_min;   // 12
    int freq_max;   // 16 (at most DEMO_FREQ_MAX)
    uint64_t seed;  // 1
} DemoDataOptions;

DemoDataOptions demo_data_default_options(void);

// One shape. Outputs: out (mesh, malloc'd), gt (n_gt) 0-based vertex ids (caller
// allocated), params_or_NULL (V, 3) malloc'd sphere parameter of every vertex (tests).
int demo_shape_generate(const DemoDataOptions *opt, int index, Mesh *out, int *gt, double **params_or_NULL,
                        DfmError *err);

// Writes the whole dataset into dir (created if needed). When dir already holds a
// complete dataset generated with the same options (DIR/demo.stamp), nothing is
// rewritten. Files are written atomically; the stamp last.
int demo_data_write(const char *dir, const DemoDataOptions *opt, DfmError *err);

// Template point i of n (the ground truth's reference points): a Fibonacci lattice on the
// unit sphere. Outputs: u (3) a unit vector.
void demo_template_point(int i, int n, double u[3]);

// The name of shape i ("demo_07"), buf of at least 24 bytes.
void demo_shape_name(char *buf, int i);

#endif
