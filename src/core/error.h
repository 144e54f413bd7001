// Error reporting for dfm: a small struct that carries the first error message.
//
// Every fallible function takes a `DfmError *err` and returns a status (0 = ok,
// non-zero = failed) or NULL. The first error wins: later errors are dropped so the
// message names the real cause (ggml-style "sticky" error). Nothing here exits the
// program; only `train/` decides to print and return a non-zero exit code.
#ifndef DFM_CORE_ERROR_H
#define DFM_CORE_ERROR_H

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

// DfmError { bool failed; char msg[1024]; } is defined in the public header (libdfm's API
// passes it through unchanged).
#include "dfm/common.h"

// Records a printf-style message if no error is recorded yet. Always returns -1 so
// callers can write `return dfm_error_set(err, ...);`. `err` may be NULL. A message longer
// than msg keeps its first third and its end, with " [...] " between: the file named at the
// start and the reason at the end survive a long path or value in the middle.
int dfm_error_set(DfmError *err, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

// Echoing a user's value in a message: at most DFM_ECHO_MAX bytes of it followed by "...",
// so a long value never pushes the reason out of the 1,024-byte message. Use with "%.*s%s":
//   dfm_error_set(err, "%s: '%.*s%s' is not a number", path, DFM_ECHO(text));      (C string)
//   dfm_error_set(err, "%s: '%.*s%s' is not a number", path, DFM_ECHO_N(tok, n));  (n bytes)
// (the arguments are evaluated more than once.)
#define DFM_ECHO_MAX 120
#define DFM_ECHO_N(s, n) (int)((size_t)(n) > DFM_ECHO_MAX ? DFM_ECHO_MAX : (size_t)(n)), (s), \
                         ((size_t)(n) > DFM_ECHO_MAX ? "..." : "")
#define DFM_ECHO(s) DFM_ECHO_N((s), strlen(s))

// Clears the error so the struct can be reused.
void dfm_error_clear(DfmError *err);

// Programming errors (violated preconditions inside the library, never user input):
// prints file, line and the failed expectation, then aborts.
#define DFM_ASSERT(cond, ...)                                                       \
    do {                                                                            \
        if (!(cond)) {                                                              \
            fprintf(stderr, "%s:%d: assertion failed: %s: ", __FILE__, __LINE__,    \
                    #cond);                                                         \
            fprintf(stderr, __VA_ARGS__);                                           \
            fputc('\n', stderr);                                                    \
            abort();                                                                \
        }                                                                           \
    } while (0)

#endif
