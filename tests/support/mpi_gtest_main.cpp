// The main() of every MPI test executable (tests/mpi/<module>): one Session for the process,
// results printed by rank 0 only, and the exit status the worst of all ranks', so a failure
// on any rank fails the test.
#include <gtest/gtest.h>
#include <mpi.h>

#include "jamvib/parallel.hpp"

int main(int argc, char** argv) {
    ::testing::InitGoogleTest(&argc, argv);
    const jamvib::Session session;
    if (jamvib::world_rank() != 0)
        delete ::testing::UnitTest::GetInstance()->listeners().Release(
            ::testing::UnitTest::GetInstance()->listeners().default_result_printer());
    const int result = RUN_ALL_TESTS();
    int worst = result;
    MPI_Allreduce(&result, &worst, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    return worst;
}
