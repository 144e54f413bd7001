// The safetensors file layout (https://github.com/huggingface/safetensors), read and
// written from scratch:
//
//   8 bytes   N, little-endian u64: length of the header
//   N bytes   JSON: {"<name>": {"dtype": "F32", "shape": [r, c], "data_offsets": [b, e]},
//                    ..., "__metadata__": {"<key>": "<string>", ...}}
//             padded with spaces to a multiple of 8 bytes
//   rest      the tensors' raw little-endian bytes; offsets are relative to the start of
//             this section, tensors tile it without gaps or overlap
//
// dfm adds one metadata entry, "dfm.checksum": 16 hex digits of dfm_hash64 (core/hash.h)
// of the data seeded with the hash of the header (whose checksum digits are set to '0'), so
// an altered byte anywhere in the file is detected, not only a truncation.
// Files without the entry (written by other tools) are read, unchecked.
//
// Reading validates everything before anything is used: the header length against the
// file size, the JSON, known dtypes, shapes against byte sizes (overflow-checked),
// offsets within the data and tiling it exactly, unique names, the checksum.
// Writing is atomic: a temporary file in the same directory, fsync, rename.
#ifndef DFM_CORE_SAFETENSORS_H
#define DFM_CORE_SAFETENSORS_H

#include <stddef.h>
#include <stdint.h>

#include "core/error.h"

typedef enum StDtype { ST_F32, ST_F64, ST_I32, ST_I64, ST_U64, ST_U8 } StDtype;

#define ST_MAX_DIMS 4
#define ST_CHECKSUM_KEY "dfm.checksum"

const char *st_dtype_name(StDtype d);  // "F32", ...
size_t st_dtype_size(StDtype d);       // bytes per element

typedef struct StTensor {
    char *name;
    StDtype dtype;
    int ndim;
    int64_t shape[ST_MAX_DIMS];
    size_t begin, end;  // byte range within the data section
} StTensor;

typedef struct StMeta {
    char *key, *value;
} StMeta;

// A file read into memory.
typedef struct StFile {
    uint8_t *bytes;       // (size) the whole file
    size_t size;
    size_t data_start;    // 8 + N
    StTensor *tensors;    // (n_tensors) in header order
    int n_tensors;
    StMeta *meta;         // (n_meta)
    int n_meta;
    int checksum_verified;  // 1 when "dfm.checksum" was present and matched
} StFile;

// Reads and validates path. Returns 0, or -1 with err naming the file and the defect.
int st_read(StFile *f, const char *path, DfmError *err);
// Same for bytes in memory (copied); name is used in messages.
int st_parse(StFile *f, const uint8_t *bytes, size_t size, const char *name, DfmError *err);
// Same, taking ownership of bytes (malloc'd; freed by st_free, or here on failure).
int st_parse_owned(StFile *f, uint8_t *bytes, size_t size, const char *name, DfmError *err);
void st_free(StFile *f);
const StTensor *st_find(const StFile *f, const char *name);
const void *st_tensor_data(const StFile *f, const StTensor *t);
const char *st_meta_get(const StFile *f, const char *key);  // NULL when absent
size_t st_numel(const StTensor *t);

// Building a file: tensors are borrowed (must stay valid until st_writer_write),
// names and metadata are copied. Tensors are written in the order added.
typedef struct StWriterEntry {
    char *name;
    StDtype dtype;
    int ndim;
    int64_t shape[ST_MAX_DIMS];
    const void *data;
} StWriterEntry;

typedef struct StWriter {
    StWriterEntry *entries;
    int n, cap;
    StMeta *meta;
    int n_meta, cap_meta;
    int oom;  // an allocation failed in an add; reported by st_writer_write
} StWriter;

void st_writer_init(StWriter *w);
void st_writer_add(StWriter *w, const char *name, StDtype dtype, int ndim, const int64_t *shape, const void *data);
void st_writer_meta(StWriter *w, const char *key, const char *value);
// Writes atomically (tmp + fsync + rename). Adds the checksum. Returns 0 or -1.
int st_writer_write(const StWriter *w, const char *path, DfmError *err);
// The same file as bytes (malloc'd, *size set), for tests; NULL on OOM.
uint8_t *st_writer_serialize(const StWriter *w, size_t *size);
void st_writer_free(StWriter *w);

#endif
