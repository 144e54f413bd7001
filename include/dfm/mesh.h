// Triangle meshes: reading OFF, OBJ and PLY files, meshes from arrays, normalisation.
//
// Every mesh is validated when it is made (dfm_mesh_read, dfm_mesh_from_arrays): vertices are
// never removed, reordered or merged (vertex ids are correspondences); faces with a repeated
// index, zero area or duplicated are removed with a warning on stderr; NaN/Inf coordinates,
// out-of-range indices, unreferenced vertices and triangle soups are errors. Polygons in files
// are fan-triangulated. docs/formats.md lists the accepted dialects of each format.
#ifndef DFM_MESH_H
#define DFM_MESH_H

#include "dfm/common.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct DfmMesh DfmMesh;

// Reads a mesh; the format comes from the extension (.off, .obj, .ply, any case).
// Returns the mesh, or NULL with err naming the file (and line) and the problem.
DFM_API DfmMesh *dfm_mesh_read(const char *path, DfmError *err);

// A mesh from arrays (copied).
// Inputs:  verts (nv, 3) coordinates; faces (nf, 3) 0-based vertex ids, counter-clockwise
//          seen from outside (only the orientation-aware parts of matching care).
// Returns the mesh, or NULL with err set (bad sizes, indices, coordinates; see above).
DFM_API DfmMesh *dfm_mesh_from_arrays(const double *verts, int nv, const int *faces, int nf, DfmError *err);

DFM_API void dfm_mesh_free(DfmMesh *mesh);

// V and F (after validation: F may be below the file's face count, V never changes); 0 for NULL.
DFM_API int dfm_mesh_num_vertices(const DfmMesh *mesh);
DFM_API int dfm_mesh_num_faces(const DfmMesh *mesh);

// Copies out the arrays. Outputs: verts (V, 3); faces (F, 3) 0-based.
DFM_API void dfm_mesh_vertices(double *verts, const DfmMesh *mesh);
DFM_API void dfm_mesh_faces(int *faces, const DfmMesh *mesh);

// Centres the mesh (area-weighted centroid) and scales it to unit total area, in place: the
// units of dfm's operators, descriptors and errors (dfm_match does this itself, on a copy).
// Returns 0, or -1 with err set (zero or non-finite area; the mesh is then unchanged).
DFM_API int dfm_mesh_normalize(DfmMesh *mesh, DfmError *err);

// Total surface area.
DFM_API double dfm_mesh_area(const DfmMesh *mesh);

// Writes ASCII OFF, coordinates in round-trip precision (a read gives the same doubles),
// atomically (a temporary file renamed over path). Returns 0 or -1 with err set.
DFM_API int dfm_mesh_write_off(const char *path, const DfmMesh *mesh, DfmError *err);

#ifdef __cplusplus
}
#endif

#endif
