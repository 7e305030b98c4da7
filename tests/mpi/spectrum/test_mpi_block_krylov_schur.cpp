// detail::block_krylov_schur with its basis split by rows over MPI_COMM_WORLD
// (RowSplitOperator around an operator every rank holds whole), against the analytic spectra
// of tests/unit/spectrum/block_operators.hpp, on 1 and 2 ranks.
#include <gtest/gtest.h>
#include <mpi.h>

#include <vector>

#include "unit/spectrum/block_operators.hpp"

using jamvib::detail::block_krylov_schur;
using jamvib::detail::BlockKrylovSchurOptions;
using jamvib::detail::RowSplitOperator;
using namespace block_test;

namespace {

/// Every rank's rows of \p local (rows × cols, this rank's share of \p op's split) stacked
/// into the whole matrix, on every rank.
Eigen::MatrixXd gather(const Eigen::MatrixXd& local, const RowSplitOperator& op, std::size_t n) {
    int ranks = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &ranks);
    std::vector<int> counts(std::size_t(ranks), 0), firsts(std::size_t(ranks), 0);
    const int mine = int(op.rows()), first = int(op.first_row());
    MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    MPI_Allgather(&first, 1, MPI_INT, firsts.data(), 1, MPI_INT, MPI_COMM_WORLD);
    Eigen::MatrixXd whole(Eigen::Index(n), local.cols());
    for (Eigen::Index c = 0; c < local.cols(); ++c) {
        const Eigen::VectorXd column = local.col(c);
        MPI_Allgatherv(column.data(), mine, MPI_DOUBLE, whole.col(c).data(), counts.data(), firsts.data(), MPI_DOUBLE,
                       MPI_COMM_WORLD);
    }
    return whole;
}

}  // namespace

// The ring's lowest modes (degenerate pairs) at σ < 0 with the zero mode deflated, each block
// of 7 split 3 + 4 over 2 ranks for the solves (an uneven share); bounds as in the unit test (tolerance·|k − σ|
// plus 100 ε‖L − σI‖ of factorization backward error).
TEST(MpiBlockKrylovSchur, RowSplitRingLowestModes) {
    const int n = 3000;
    const double sigma = -1e-6;
    RingInverse whole(n, sigma);
    RowSplitOperator op(whole, MPI_COMM_WORLD);
    BlockKrylovSchurOptions o;
    o.want = 30;
    o.block = 7;
    o.tolerance = 1e-10;
    o.comm = MPI_COMM_WORLD;
    const Eigen::MatrixXd deflation =
        constant_vector(n).middleRows(Eigen::Index(op.first_row()), Eigen::Index(op.rows()));
    const auto r = block_krylov_schur(op, deflation, o);
    ASSERT_EQ(r.values.size(), 30);
    ASSERT_EQ(std::size_t(r.vectors.rows()), op.rows());
    const std::vector<double> k = shifted_back(r.values, sigma);
    const auto exact = ring_eigenvalues(n);
    for (std::size_t i = 0; i < k.size(); ++i)
        EXPECT_NEAR(k[i], exact[i + 1], o.tolerance * std::abs(exact[i + 1] - sigma) + 100 * 2.2e-16 * 4.0) << i;
    const Eigen::MatrixXd V = gather(r.vectors, op, std::size_t(n));
    EXPECT_LT((V.transpose() * V - Eigen::MatrixXd::Identity(30, 30)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((constant_vector(n).transpose() * V).cwiseAbs().maxCoeff(), 1e-12);
    const Eigen::SparseMatrix<double> L = ring(n, 0.0).selfadjointView<Eigen::Lower>();
    for (Eigen::Index i = 0; i < r.values.size(); ++i) {
        const double ki = sigma + 1.0 / r.values[i];
        EXPECT_LT((L * V.col(i) - ki * V.col(i)).norm(), 4.0 * o.tolerance + 1e-13) << i;
    }
}

// Three distinct eigenvalues, each 100-fold: the second block is numerically dependent and is
// replaced by random directions drawn in global row order and orthogonalized over both ranks.
TEST(MpiBlockKrylovSchur, RowSplitBreakdownReplacesDependentColumns) {
    Eigen::VectorXd d(300);
    for (int i = 0; i < 300; ++i) d[i] = 1.0 + double(i % 3);
    Diagonal whole(d);
    RowSplitOperator op(whole, MPI_COMM_WORLD);
    BlockKrylovSchurOptions o;
    o.want = 12;
    o.block = 8;
    o.tolerance = 1e-12;
    o.comm = MPI_COMM_WORLD;
    const auto r = block_krylov_schur(op, Eigen::MatrixXd(Eigen::Index(op.rows()), 0), o);
    for (Eigen::Index i = 0; i < r.values.size(); ++i) EXPECT_NEAR(r.values[i], 3.0, 1e-11) << i;
    const Eigen::MatrixXd V = gather(r.vectors, op, 300);
    EXPECT_LT((V.transpose() * V - Eigen::MatrixXd::Identity(12, 12)).cwiseAbs().maxCoeff(), 1e-12);
}
