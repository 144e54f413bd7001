#include "train/dist.h"

#include <limits.h>
#include <stdlib.h>
#include <string.h>

#ifdef DFM_HAVE_MPI
#include <mpi.h>
#endif

// Launched by an MPI launcher: Open MPI's mpirun sets OMPI_COMM_WORLD_SIZE, PMIx-based ones
// PMIX_RANK.
static bool launched_by_mpirun(void) { return getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMIX_RANK"); }

bool dist_available(void) {
#ifdef DFM_HAVE_MPI
    return true;
#else
    return false;
#endif
}

int dist_block_owner(long n, int size, long i) {
    for (int r = 0; r < size; r++)
        if (i < dist_block_lo(n, size, r + 1)) return r;
    return size - 1;
}

#ifdef DFM_HAVE_MPI

static int mpi_fail(DfmError *err, const char *what, int code) {
    char msg[MPI_MAX_ERROR_STRING];
    int len = 0;
    if (MPI_Error_string(code, msg, &len) != MPI_SUCCESS) snprintf(msg, sizeof msg, "MPI error %d", code);
    return dfm_error_set(err, "%s failed: %s", what, msg);
}

int dist_init(Dist *d, DfmError *err) {
    memset(d, 0, sizeof *d);
    d->size = 1;
    if (!launched_by_mpirun()) return 0;
    int provided = 0, rc = MPI_Init_thread(NULL, NULL, MPI_THREAD_FUNNELED, &provided);
    if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Init_thread", rc);
    d->mpi = true;
    // Errors come back as codes (reported through err), not as MPI's own abort.
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &d->rank);
    MPI_Comm_size(MPI_COMM_WORLD, &d->size);
    return 0;
}

void dist_finalize(Dist *d) {
    if (!d->mpi) return;
    MPI_Barrier(MPI_COMM_WORLD);
    MPI_Finalize();
    d->mpi = false;
}

void dist_abort(const Dist *d, int code) {
    if (d->mpi && d->size > 1) MPI_Abort(MPI_COMM_WORLD, code);
}

int dist_barrier(const Dist *d, DfmError *err) {
    if (!d->mpi) return 0;
    int rc = MPI_Barrier(MPI_COMM_WORLD);
    return rc == MPI_SUCCESS ? 0 : mpi_fail(err, "MPI_Barrier", rc);
}

// The largest piece of one message (an int count of MPI_BYTE).
#define PIECE ((size_t)1 << 30)

int dist_send(const Dist *d, const void *buf, size_t n, int to, DfmError *err) {
    if (!d->mpi) return dfm_error_set(err, "dist_send to rank %d without MPI (internal)", to);
    size_t off = 0;
    do {  // one empty message when n = 0
        size_t len = n - off < PIECE ? n - off : PIECE;
        int rc = MPI_Send((const char *)buf + off, (int)len, MPI_BYTE, to, 0, MPI_COMM_WORLD);
        if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Send", rc);
        off += len;
    } while (off < n);
    return 0;
}

int dist_recv(const Dist *d, void *buf, size_t n, int from, DfmError *err) {
    if (!d->mpi) return dfm_error_set(err, "dist_recv from rank %d without MPI (internal)", from);
    size_t off = 0;
    do {
        size_t len = n - off < PIECE ? n - off : PIECE;
        MPI_Status st;
        int rc = MPI_Recv((char *)buf + off, (int)len, MPI_BYTE, from, 0, MPI_COMM_WORLD, &st);
        if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Recv", rc);
        int got = 0;
        MPI_Get_count(&st, MPI_BYTE, &got);
        if ((size_t)got != len)
            return dfm_error_set(err, "MPI_Recv from rank %d: %d bytes, expected %zu (the ranks disagree: same "
                                      "config and data on every rank?)", from, got, len);
        off += len;
    } while (off < n);
    return 0;
}

int dist_bcast(const Dist *d, void *buf, size_t n, int root, DfmError *err) {
    if (!d->mpi || d->size == 1) return 0;
    for (size_t off = 0; off < n; off += PIECE) {
        size_t len = n - off < PIECE ? n - off : PIECE;
        int rc = MPI_Bcast((char *)buf + off, (int)len, MPI_BYTE, root, MPI_COMM_WORLD);
        if (rc != MPI_SUCCESS) return mpi_fail(err, "MPI_Bcast", rc);
    }
    return 0;
}

#else  // built without MPI: a single process

int dist_init(Dist *d, DfmError *err) {
    memset(d, 0, sizeof *d);
    d->size = 1;
    if (launched_by_mpirun())
        return dfm_error_set(err, "started by mpirun, but this dfm was built without MPI (every rank would run the "
                                  "whole job alone); install libopenmpi-dev (tools/install-deps.sh) and rebuild, or "
                                  "run without mpirun");
    return 0;
}

void dist_finalize(Dist *d) { (void)d; }

void dist_abort(const Dist *d, int code) { (void)d, (void)code; }

int dist_barrier(const Dist *d, DfmError *err) { (void)d, (void)err; return 0; }

int dist_send(const Dist *d, const void *buf, size_t n, int to, DfmError *err) {
    (void)d, (void)buf, (void)n;
    return dfm_error_set(err, "dist_send to rank %d without MPI (internal)", to);
}

int dist_recv(const Dist *d, void *buf, size_t n, int from, DfmError *err) {
    (void)d, (void)buf, (void)n;
    return dfm_error_set(err, "dist_recv from rank %d without MPI (internal)", from);
}

int dist_bcast(const Dist *d, void *buf, size_t n, int root, DfmError *err) {
    (void)d, (void)buf, (void)n, (void)root, (void)err;
    return 0;
}

#endif
