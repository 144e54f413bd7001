// The fixed split of a step's slots (and of eval's pairs) over MPI ranks (dist_block_lo,
// dist_block_owner), and the step count of an epoch-based run with mini-batches.
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "train/dist.h"
#include "train/train_batch.h"

// Every item in exactly one block, blocks contiguous in rank order, sizes differing by at most
// one with the larger ones first, and the owner of an item the rank whose block holds it.
static void test_blocks(void **state) {
    (void)state;
    for (int size = 1; size <= 9; size++)
        for (long n = 0; n <= 40; n++) {
            assert_int_equal(dist_block_lo(n, size, 0), 0);
            assert_int_equal(dist_block_lo(n, size, size), n);
            long prev = -1;
            for (int r = 0; r < size; r++) {
                long lo = dist_block_lo(n, size, r), hi = dist_block_lo(n, size, r + 1), len = hi - lo;
                assert_true(len == n / size || len == n / size + 1);
                if (prev >= 0) assert_true(len <= prev);  // the larger blocks first
                prev = len;
                for (long i = lo; i < hi; i++) assert_int_equal(dist_block_owner(n, size, i), r);
            }
        }
    // One slot on two ranks: rank 0 has it (train.batch = 1 under mpirun trains on rank 0).
    assert_int_equal(dist_block_lo(1, 2, 1), 1);
    assert_int_equal(dist_block_owner(1, 2, 0), 0);
}

static void test_total_steps(void **state) {
    (void)state;
    DfmConfig c;
    config_defaults(&c);
    c.train.steps = 123;
    assert_int_equal(train_batch_total_steps(&c, 12), 123);  // steps win without epochs
    c.train.epochs = 2;
    assert_int_equal(train_batch_total_steps(&c, 12), 24);   // batch 1: a step per pair
    c.train.batch = 5;
    assert_int_equal(train_batch_total_steps(&c, 12), 5);    // ceil(24 / 5)
    c.train.batch = 24;
    assert_int_equal(train_batch_total_steps(&c, 12), 1);
}

// Without mpirun the run is one process, whatever the build.
static void test_single_process(void **state) {
    (void)state;
    Dist d;
    DfmError err = {0};
    unsetenv("OMPI_COMM_WORLD_SIZE");
    unsetenv("PMIX_RANK");
    assert_int_equal(dist_init(&d, &err), 0);
    assert_int_equal(d.size, 1);
    assert_int_equal(d.rank, 0);
    assert_false(d.mpi);
    char buf[4] = "abc";
    assert_int_equal(dist_bcast(&d, buf, sizeof buf, 0, &err), 0);
    assert_int_equal(dist_barrier(&d, &err), 0);
    assert_int_equal(dist_send(&d, buf, sizeof buf, 1, &err), -1);  // no other rank to talk to
    assert_non_null(strstr(err.msg, "without MPI"));
    dist_finalize(&d);
}

int main(void) {
    const struct CMUnitTest tests[] = {cmocka_unit_test(test_blocks), cmocka_unit_test(test_total_steps),
                                       cmocka_unit_test(test_single_process)};
    return cmocka_run_group_tests(tests, NULL, NULL);
}
