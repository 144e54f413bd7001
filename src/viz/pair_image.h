// The picture of a point map: the source and the target side by side, each from the front
// and from the back, shaded (render.h), the source coloured by a smooth colour field (its
// normalised coordinates as RGB, map_colours.h) and the target by the same colours carried
// through the map. Labels name the shapes and the views.
//
// Views: the front view looks from the `front` side with `up` up (default from +z with +y
// up: FAUST_r's people face +z), the back view from the opposite side. With auto_front, each
// shape is seen along its own horizontal axis of least spread (render_view_direction), for
// data without a common heading: SMAL_r's animals then show their sides. All four views share
// one scale, so the shapes keep their relative sizes.
//
// Layout: tall shapes (taller than wide from the front, e.g. people) get one row of four
// panels [source front | source back | target front | target back]; wide ones (animals seen
// from the side) two rows, front above back, source left, target right. The panels' height
// follows the shapes' aspect; the width is fixed by the options.
#ifndef DFM_VIZ_PAIR_IMAGE_H
#define DFM_VIZ_PAIR_IMAGE_H

#include "core/error.h"
#include "core/png_plot.h"
#include "geom/mesh.h"

typedef struct VizPairImageOptions {
    int width;         // pixels (400..20000; default 1200)
    int supersample;   // render at this factor, then box-filter down (1..4; default 2)
    double up[3];      // world up direction (default +y: FAUST_r; SMAL_r stands along -y)
    double front[3];   // the front view's viewer side (default +z); made perpendicular to up
    bool auto_front;   // per shape, the horizontal axis of least spread (front as the hint)
} VizPairImageOptions;

VizPairImageOptions viz_pair_image_defaults(void);

// An axis name "+x", "-x", "x" (= "+x"), ... "-z" as a unit vector. Returns 0, or -1 for
// anything else.
int viz_parse_axis(double out[3], const char *s);

// The command-line options of dfm match/eval --render: "--render-up AXIS",
// "--render-front AXIS|auto" and "--render-width W" (800..8000). Returns 1 when name is one of
// them and value was parsed into o, 0 when name is not one of them, -1 for a bad value.
int viz_parse_render_option(VizPairImageOptions *o, const char *name, const char *value);

// The help texts and the allowed values of the render options, for the commands' option tables.
#define VIZ_RENDER_UP_HELP "the shapes' up axis: +x, -x, +y (default; FAUST_r), -y (SMAL_r), +z, -z"
#define VIZ_RENDER_UP_VALUES "+x, -x, +y, -y, +z or -z"
#define VIZ_RENDER_FRONT_HELP                                                          \
    "the side the front view looks from: an axis (default +z: FAUST_r's people\n"     \
    "face +z), or auto: per shape, the horizontal axis along which it is thinner\n"   \
    "(animals from the side; for SMAL_r)"
#define VIZ_RENDER_FRONT_VALUES "+x, -x, +y, -y, +z, -z or auto"
#define VIZ_RENDER_WIDTH_HELP "the picture's width in pixels, 800..8000 (default 1200)"

// Inputs:  src, tgt meshes (any coordinates: each view is fitted to its mesh's bounding box);
//          p2p_st (src->nv) the map src → tgt, values in [0, tgt->nv); src_name, tgt_name
//          labels (may be NULL); opt (NULL: defaults).
// Outputs: out allocated (free with image_free). Returns 0 or -1 with err set.
int viz_pair_image(Image *out, const Mesh *src, const Mesh *tgt, const int *p2p_st, const char *src_name,
                   const char *tgt_name, const VizPairImageOptions *opt, DfmError *err);

// The same, written as a PNG file (atomically).
int viz_pair_image_write(const char *path, const Mesh *src, const Mesh *tgt, const int *p2p_st, const char *src_name,
                         const char *tgt_name, const VizPairImageOptions *opt, DfmError *err);

#endif
