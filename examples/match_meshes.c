// Example: match two meshes with a trained model through libdfm, and write the map as
// `dfm match SRC TGT --model CKPT --out MAP` does (one line per SRC vertex: its TGT vertex).
//
//   match_meshes SRC TGT CKPT MAP
//
// Build against an installed libdfm:  cc match_meshes.c $(pkg-config --cflags --libs dfm)
#include <stdio.h>
#include <stdlib.h>

#include <dfm/dfm.h>

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: %s SRC TGT CKPT MAP\n", argv[0]);
        return 2;
    }
    DfmError err = {0};
    DfmMesh *src = dfm_mesh_read(argv[1], &err);
    DfmMesh *tgt = src ? dfm_mesh_read(argv[2], &err) : NULL;
    DfmModel *model = tgt ? dfm_model_open(argv[3], &err) : NULL;
    int *map = NULL;
    int rc = 1;
    if (model) {
        int n = dfm_mesh_num_vertices(src);
        map = malloc(sizeof(int) * (size_t)n);
        // -1, -1: the ZoomOut the model was evaluated with (as dfm match without --zoomout).
        if (map && dfm_match(map, src, tgt, model, -1, -1, 0, &err) == 0) {
            FILE *f = fopen(argv[4], "w");
            for (int i = 0; f && i < n; i++) fprintf(f, "%d\n", map[i]);
            rc = !f || fclose(f) != 0;
            if (rc) fprintf(stderr, "%s: cannot write\n", argv[4]);
            else printf("matched %d vertices of %s to %s\n", n, argv[1], argv[2]);
        }
    }
    if (err.failed) fprintf(stderr, "match_meshes: %s\n", err.msg);
    free(map);
    dfm_model_free(model);
    dfm_mesh_free(tgt);
    dfm_mesh_free(src);
    return rc;
}
