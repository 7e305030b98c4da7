// detail::MumpsCholesky (MUMPS called directly, METIS order of the 2 × 2 blocks, solution
// exchanged back to the caller's rows) against Eigen's dense solve and eigenvalues of the same
// matrix, on 1 and 2 ranks with an uneven split of the rows.
#include <gtest/gtest.h>
#include <mpi.h>
#include <petscmat.h>

#include <Eigen/Dense>
#include <random>
#include <vector>

#include "jamvib/parallel.hpp"
#include "linalg/mumps_cholesky.hpp"
#include "linalg/petsc_handles.hpp"

using namespace jamvib;

namespace {

constexpr int grid_x = 12, grid_y = 15, blocks = grid_x * grid_y, rows = 2 * blocks;

/// A stiffness-like matrix of 2 × 2 blocks on a periodic grid: each bond couples its two
/// nodes by −C with C a random symmetric positive definite 2 × 2, each diagonal block the sum
/// of its bonds' C, so it is positive semi-definite with the two translations as its null
/// space, as K is. The same on every rank (fixed seed).
Eigen::MatrixXd grid_matrix() {
    std::mt19937_64 random(7);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, rows);
    for (int x = 0; x < grid_x; ++x)
        for (int y = 0; y < grid_y; ++y)
            for (const auto [dx, dy] : {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}}) {
                const int a = x * grid_y + y, b = ((x + dx) % grid_x) * grid_y + (y + dy) % grid_y;
                Eigen::Matrix2d C;
                C << 1 + u(random), u(random) - 0.5, 0, 1 + u(random);
                C(1, 0) = C(0, 1);
                A.block<2, 2>(2 * a, 2 * a) += C;
                A.block<2, 2>(2 * b, 2 * b) += C;
                A.block<2, 2>(2 * a, 2 * b) -= C;
                A.block<2, 2>(2 * b, 2 * a) -= C;
            }
    return A;
}

/// Rows of this rank: 2 ranks split 70 / 110 blocks (uneven, never cutting a block).
PetscInt local_rows() {
    if (world_size() == 1) return rows;
    const int first_share = 70;
    return 2 * (world_rank() == 0 ? first_share : (blocks - first_share) / (world_size() - 1));
}

/// \p A as a PETSc AIJ matrix on PETSC_COMM_WORLD with local_rows() rows here.
petsc::MatHandle petsc_matrix(const Eigen::MatrixXd& A) {
    petsc::MatHandle M;
    JAMVIB_PETSC(
        MatCreateAIJ(PETSC_COMM_WORLD, local_rows(), local_rows(), rows, rows, 20, nullptr, 20, nullptr, M.out()));
    PetscInt first = 0, end = 0;
    JAMVIB_PETSC(MatGetOwnershipRange(M.get(), &first, &end));
    for (PetscInt i = first; i < end; ++i)
        for (PetscInt j = 0; j < rows; ++j)
            if (A(i, j) != 0.0) JAMVIB_PETSC(MatSetValue(M.get(), i, j, A(i, j), INSERT_VALUES));
    JAMVIB_PETSC(MatAssemblyBegin(M.get(), MAT_FINAL_ASSEMBLY));
    JAMVIB_PETSC(MatAssemblyEnd(M.get(), MAT_FINAL_ASSEMBLY));
    return M;
}

/// (A − σI)⁻¹ X by MumpsCholesky, each rank solving its rows, stacked whole on every rank.
Eigen::MatrixXd distributed_solve(const detail::MumpsCholesky& f, Mat M, const Eigen::MatrixXd& X) {
    PetscInt first = 0, end = 0;
    JAMVIB_PETSC(MatGetOwnershipRange(M, &first, &end));
    const Eigen::Index local = end - first, cols = X.cols();
    const Eigen::MatrixXd mine = X.middleRows(first, local);
    Eigen::MatrixXd y(local, cols);
    f.solve(mine.data(), y.data(), std::size_t(cols));
    const auto ranks = static_cast<std::size_t>(world_size());
    std::vector<int> counts(ranks), firsts(ranks);
    const int n_mine = int(local), first_mine = int(first);
    MPI_Allgather(&n_mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    MPI_Allgather(&first_mine, 1, MPI_INT, firsts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    Eigen::MatrixXd whole(rows, cols);
    for (Eigen::Index c = 0; c < cols; ++c) {
        const Eigen::VectorXd column = y.col(c);
        MPI_Allgatherv(column.data(), n_mine, MPI_DOUBLE, whole.col(c).data(), counts.data(), firsts.data(), MPI_DOUBLE,
                       MPI_COMM_WORLD);
    }
    return whole;
}

Eigen::MatrixXd right_hand_sides(Eigen::Index cols) {
    std::mt19937_64 random(3);
    std::normal_distribution<double> g;
    Eigen::MatrixXd X(rows, cols);
    for (Eigen::Index i = 0; i < X.size(); ++i) X.data()[i] = g(random);
    return X;
}

double relative_error(const Eigen::MatrixXd& y, const Eigen::MatrixXd& exact) {
    return (y - exact).cwiseAbs().maxCoeff() / exact.cwiseAbs().maxCoeff();
}

}  // namespace

// σ below the spectrum: the unpivoted factorization, no negative pivot. Tolerance 1e-11: the
// condition number of A − σI is λ_max/|σ| ≈ 30/0.1 = 300, so a backward-stable solve is
// accurate to ~300 · 1e-16 · growth; the dense reference is as accurate.
TEST(MpiMumpsCholesky, PositiveDefiniteSolveMatchesDense) {
    const Eigen::MatrixXd A = grid_matrix();
    const petsc::MatHandle M = petsc_matrix(A);
    const double sigma = -0.1;
    const detail::MumpsCholesky f(M.get(), sigma, true);
    EXPECT_FALSE(f.pivoted());
    EXPECT_EQ(f.negative_count(), 0);
    EXPECT_GT(f.factor_entries(), rows);
    EXPECT_LT(f.factor_entries(), std::int64_t(rows) * (rows + 1) / 2);
    const Eigen::MatrixXd shifted = A - sigma * Eigen::MatrixXd::Identity(rows, rows);
    for (const Eigen::Index cols : {1, 5}) {  // one column and a block; the exchange plan is reused
        const Eigen::MatrixXd X = right_hand_sides(cols);
        EXPECT_LT(relative_error(distributed_solve(f, M.get(), X), shifted.ldlt().solve(X)), 1e-11) << cols;
    }
}

// σ inside the spectrum with the factor wrongly claimed positive definite: a negative pivot
// sends it to the pivoted LDLᵀ, whose inertia counts the eigenvalues below σ exactly (σ is
// midway between two dense eigenvalues, far from either against rounding) and whose solve
// agrees with the dense one to cond · ε (λ_max over the half gap, ~1e4 here: tolerance 1e-9).
TEST(MpiMumpsCholesky, IndefiniteShiftPivotsAndCountsInertia) {
    const Eigen::MatrixXd A = grid_matrix();
    const petsc::MatHandle M = petsc_matrix(A);
    const Eigen::VectorXd k = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(A).eigenvalues();
    const double sigma = 0.5 * (k(20) + k(21));
    const detail::MumpsCholesky f(M.get(), sigma, true);
    EXPECT_TRUE(f.pivoted());
    EXPECT_EQ(f.negative_count(), 21);
    const Eigen::MatrixXd X = right_hand_sides(3);
    const Eigen::MatrixXd shifted = A - sigma * Eigen::MatrixXd::Identity(rows, rows);
    EXPECT_LT(relative_error(distributed_solve(f, M.get(), X), shifted.fullPivLu().solve(X)), 1e-9);
}

// A caller's MUMPS option reaches MUMPS: -mat_mumps_icntl_7 0 (AMD) replaces the METIS
// order, and the factor is as accurate (tolerance as in the first test).
TEST(MpiMumpsCholesky, CallersOrderingOptionIsUsed) {
    const Eigen::MatrixXd A = grid_matrix();
    const petsc::MatHandle M = petsc_matrix(A);
    const double sigma = -0.1;
    std::int64_t metis_entries = 0, amd_entries = 0;
    {
        const detail::MumpsCholesky f(M.get(), sigma, true);
        metis_entries = f.factor_entries();
    }
    JAMVIB_PETSC(PetscOptionsSetValue(nullptr, "-mat_mumps_icntl_7", "0"));
    {
        const detail::MumpsCholesky f(M.get(), sigma, true);
        amd_entries = f.factor_entries();
        const Eigen::MatrixXd X = right_hand_sides(2);
        const Eigen::MatrixXd shifted = A - sigma * Eigen::MatrixXd::Identity(rows, rows);
        EXPECT_LT(relative_error(distributed_solve(f, M.get(), X), shifted.ldlt().solve(X)), 1e-11);
    }
    PetscBool used = PETSC_FALSE;
    JAMVIB_PETSC(PetscOptionsUsed(nullptr, "mat_mumps_icntl_7", &used));
    JAMVIB_PETSC(PetscOptionsClearValue(nullptr, "-mat_mumps_icntl_7"));
    EXPECT_TRUE(used);
    EXPECT_NE(metis_entries, amd_entries);  // a different order, so a different fill
}
