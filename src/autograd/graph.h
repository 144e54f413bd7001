// The Graph: the context of one forward/backward pass (one training step).
//
// It owns an arena for activations, gradients and saved data, the tape of recorded
// ops, the dropout RNG and the first error. There is no global state: every op takes
// the Graph as its first argument.
//
// Errors are sticky: an op that gets bad input (shape mismatch, NaN reaching a loss,
// allocation failure) records a message naming the op and the shapes in g->err and
// returns NULL; every op given a NULL input returns NULL at once. So a model can be
// written without checks after each call; the caller tests `g->err.failed` (or a NULL
// result) once at the end and prints g->err.msg.
#ifndef DFM_AUTOGRAD_GRAPH_H
#define DFM_AUTOGRAD_GRAPH_H

#include <stdbool.h>

#include "autograd/op.h"
#include "autograd/tensor.h"
#include "core/arena.h"
#include "core/error.h"
#include "core/rng.h"

typedef struct Graph Graph;
struct TapeEntry;

// An op defined outside src/autograd (the FM layer, fused DiffusionNet kernels): its
// name and its backward. Defined once as a static const in the op's own file.
typedef struct CustomOp {
    const char *name;
    // Accumulates gradients of e->in[*] from e->out->grad (out->grad is never NULL here).
    void (*backward)(Graph *g, struct TapeEntry *e);
} CustomOp;

// One recorded op. Inputs first, then scalar arguments, then saved data.
#define TAPE_MAX_IN 8
typedef struct TapeEntry {
    OpKind op;
    const CustomOp *custom;  // op == OP_CUSTOM only
    Tensor *out;
    Tensor *in[TAPE_MAX_IN];
    int n_in;
    int iarg[4];    // op-specific integers (transpose flags, column offsets, ...)
    double farg[2]; // op-specific scalars (scale factor, dropout probability, ...)
    void *aux;      // op-specific saved data, in the arena (dropout mask, ...)
    const void *cptr; // op-specific constant (CSR matrix, row-scale vector), not owned
} TapeEntry;

struct Graph {
    Arena arena;       // everything of one step; reset by graph_reset
    TapeEntry *tape;   // malloc'd, grows; cleared by graph_reset
    int n_tape, cap_tape;
    Rng rng;           // dropout masks; advanced by each dropout call
    bool training;     // dropout active
    bool record;       // false: ops compute but record nothing (evaluation)
    DfmError err;      // first error of this pass
    // Optional profile: when set (n_tape entries), graph_backward_from writes the wall time
    // of each tape entry's backward in ms into it (0 for entries no gradient reached).
    double *profile_ms;
    bool in_walk;      // inside the backward walk (graph_backward_from)
    bool walk_alloc;   // a gradient was allocated inside the current entry's backward
};

// A position in the graph's arena (graph_mark), to give back scratch memory allocated
// after it (graph_rewind).
typedef struct GraphMark {
    ArenaBlock *block;
    size_t used, in_use;
} GraphMark;

// arena_block: default arena block in bytes (0 = 64 MB). seed: dropout RNG.
// A new graph has training = true (dropout active) and record = true.
void graph_init(Graph *g, size_t arena_block, unsigned long long seed);
// Forgets the tape, the activations and the error; keeps the memory for reuse.
// Parameter gradients (in the ParamSet) are untouched.
void graph_reset(Graph *g);
void graph_free(Graph *g);

// New (rows, cols) tensor in the arena; data uninitialised (graph_zeros: zero-filled).
// Returns NULL and records an error on allocation failure.
Tensor *graph_tensor(Graph *g, int rows, int cols, const char *for_op);
Tensor *graph_zeros(Graph *g, int rows, int cols, const char *for_op);
// A tensor wrapping caller-owned constant data (no gradient), e.g. Φ or features.
Tensor *graph_const(Graph *g, int rows, int cols, real *data);
// Copies caller data into a new arena tensor (no gradient).
Tensor *graph_const_copy(Graph *g, int rows, int cols, const real *data);

// Sets out->requires_grad = g->record && (some input requires grad) and, when set,
// appends a tape entry for `out`. Returns the entry (so the op can fill args at once: the
// pointer is valid until the next record) or NULL when nothing is recorded or on error
// (out of memory growing the tape: g->err set, so test g->err.failed after the call).
// A custom op's backward must only accumulate into inputs with requires_grad.
TapeEntry *graph_record(Graph *g, OpKind op, Tensor *out, Tensor *const *in, int n_in);
TapeEntry *graph_record_custom(Graph *g, const CustomOp *op, Tensor *out, Tensor *const *in,
                               int n_in);

// The gradient buffer of t, allocated zero-filled in the arena on first use (a buffer
// that backward allocated but nobody wrote yet is zero-filled now).
real *graph_grad(Graph *g, Tensor *t);
// For a backward that writes EVERY entry of the gradient of t: the buffer, with *store
// set to true when no contribution has reached it yet. The caller then stores (=, or a
// GEMM with beta = 0) instead of adding (+=), so backward skips zero-filling gradient
// buffers (graph_backward_from allocates them unset). *store = false: add as usual.
real *graph_grad_store(Graph *g, Tensor *t, bool *store);

// Scratch memory: everything allocated in the arena after graph_mark(g) is given back by
// graph_rewind(g, mark) (no tensor or pointer into it may be used afterwards). Used for a
// kernel's temporaries, e.g. a forward buffer that backward does not need.
GraphMark graph_mark(const Graph *g);
void graph_rewind(Graph *g, GraphMark m);

// Runs backward from a scalar (1×1) loss: sets d loss = 1 and walks the tape in reverse,
// accumulating (+=) into the gradients of every tensor that requires them, including
// parameters. All gradient buffers are allocated before the walk, so out of memory fails
// early ("backward: out of memory allocating the gradient of input 0 (RxC) of OP") and
// graph_grad never returns NULL inside a backward. Memory a backward allocates in the
// arena is scratch: it is given back after that entry's backward (graph_rewind), so a
// backward must not keep pointers into it. Call it once per pass (a second call would
// add the intermediate gradients again; backward may also consume saved data in place).
// Returns 0, or -1 with g->err set.
int graph_backward(Graph *g, Tensor *loss);
// Same walk, seeded by the caller instead: out->grad must already hold d(something)/d out
// (e.g. filled after graph_grad(g, out)); out need not be a scalar. For vector-valued
// checks and benchmarks. Returns 0, or -1 with g->err set.
int graph_backward_from(Graph *g, Tensor *out);

// Records "op: message" in g->err with the shapes of up to two tensors; returns NULL.
Tensor *graph_fail(Graph *g, const char *op, const Tensor *a, const Tensor *b, const char *what);

#endif
