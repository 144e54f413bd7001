// Dist: the processes of one run started by `mpirun -np N dfm ...` (Open MPI), or a single
// process. dfm train splits each step's batch over them (train_batch.h) and dfm eval shares
// its pairs; every other command ignores it.
//
// MPI is used only when dfm was built with it (CMake option DFM_MPI, on when MPI is found:
// DFM_HAVE_MPI) and the process was started by an MPI launcher (OMPI_COMM_WORLD_SIZE or
// PMIX_RANK in the environment); otherwise size = 1, rank = 0 and every call below is a
// no-op (or a copy), so one code path serves both.
//
// Messages are bytes (MPI_BYTE): exact for any type, no conversion; sizes beyond INT_MAX are
// sent in pieces. Reductions are written by the callers in a fixed order (no MPI_Reduce /
// MPI_Allreduce: their summation order is unspecified, so their sums would depend on the
// MPI library and the process count).
// Errors: a failure on any rank ends all of them: dist_abort prints nothing itself (the caller
// prints its message first) and calls MPI_Abort, which stops every rank of the run.
// Not thread-safe: call from the main thread only (MPI_THREAD_FUNNELED).
#ifndef DFM_TRAIN_DIST_H
#define DFM_TRAIN_DIST_H

#include <stdbool.h>
#include <stddef.h>

#include "core/error.h"

typedef struct Dist {
    int rank;   // 0 .. size-1; rank 0 alone writes files, logs and progress
    int size;   // number of processes (1 without MPI)
    bool mpi;   // MPI_Init was called (and dist_finalize will call MPI_Finalize)
} Dist;

// True when dfm was built with MPI.
bool dist_available(void);

// Starts MPI when launched by mpirun (see above), else a single process. A launch under
// mpirun by a dfm built without MPI is refused (every rank would run the whole job alone).
// Returns 0 or -1 with err.
int dist_init(Dist *d, DfmError *err);
// MPI_Finalize (after a barrier) when MPI was started; nothing otherwise.
void dist_finalize(Dist *d);
// Ends every rank of the run with exit code `code` (MPI_Abort); a single process returns.
void dist_abort(const Dist *d, int code);

// Waits until every rank has arrived. Returns 0 or -1 with err.
int dist_barrier(const Dist *d, DfmError *err);
// Point to point: n bytes to rank `to` / from rank `from` (blocking; messages between two ranks
// arrive in the order they were sent). Returns 0 or -1 with err.
int dist_send(const Dist *d, const void *buf, size_t n, int to, DfmError *err);
int dist_recv(const Dist *d, void *buf, size_t n, int from, DfmError *err);
// buf (n bytes) of rank `root` copied to every rank. Returns 0 or -1 with err.
int dist_bcast(const Dist *d, void *buf, size_t n, int root, DfmError *err);

// A fixed split of n items (batch slots, pairs) into contiguous blocks, one per rank in rank
// order: rank r gets [dist_block_lo(n, size, r), dist_block_lo(n, size, r + 1)), the first
// ranks one item more when size does not divide n (so with n = 1, rank 0 has it).
static inline long dist_block_lo(long n, int size, int r) {
    long q = n / size, extra = n % size;
    return r * q + (r < extra ? r : extra);
}
// The rank whose block holds item i.
int dist_block_owner(long n, int size, long i);

#endif
