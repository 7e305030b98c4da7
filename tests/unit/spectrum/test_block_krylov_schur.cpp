// detail::block_krylov_schur (lib/linalg/block_krylov_schur.cpp) against analytic spectra:
// the periodic ring Laplacian (every eigenvalue but the lowest and highest is doubly
// degenerate, and the constant vector is a zero mode deflated as the translations are),
// shift-and-invert at a negative shift and in the interior, and an operator with a few
// distinct eigenvalues of high multiplicity that forces the block to break down.
#include <gtest/gtest.h>

#include <Eigen/Sparse>
#include <algorithm>
#include <cmath>
#include <vector>

#include "jamvib/error.hpp"
#include "unit/spectrum/block_operators.hpp"

using jamvib::detail::block_krylov_schur;
using jamvib::detail::BlockKrylovSchurOptions;
using jamvib::detail::BlockOperator;

using namespace block_test;

// Lowest modes of the ring at σ < 0 with the zero mode deflated: all of them come in
// degenerate pairs, which a block of ≥ 2 vectors resolves (a single vector would need
// rounding to find the second member of each pair).
TEST(BlockKrylovSchur, RingLowestModesInDegeneratePairs) {
    const int n = 3000;
    const double sigma = -1e-6;
    RingInverse op(n, sigma);
    BlockKrylovSchurOptions o;
    o.want = 30;
    o.block = 8;
    o.tolerance = 1e-10;
    const auto r = block_krylov_schur(op, constant_vector(n), o);
    ASSERT_EQ(r.values.size(), 30);
    const std::vector<double> k = shifted_back(r.values, sigma);
    const auto exact = ring_eigenvalues(n);  // exact[0] = 0 is the deflated constant mode
    for (std::size_t i = 0; i < k.size(); ++i) {
        // A Ritz value is within ‖r‖ ≤ tol·|θ| of an eigenvalue of T, so k within tol·|k − σ|;
        // the factorization's backward error adds ~ε‖L − σI‖ (‖L‖ = 4): 100 ε of margin.
        const double bound = o.tolerance * std::abs(exact[i + 1] - sigma) + 100 * 2.2e-16 * 4.0;
        EXPECT_NEAR(k[i], exact[i + 1], bound) << "mode " << i + 1;
    }
    // Orthonormal, and orthogonal to the deflated zero mode, to rounding (n = 3000 entries).
    const Eigen::MatrixXd gram = r.vectors.transpose() * r.vectors;
    EXPECT_LT((gram - Eigen::MatrixXd::Identity(30, 30)).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_LT((constant_vector(n).transpose() * r.vectors).cwiseAbs().maxCoeff(), 1e-12);
    // True residuals in L: ‖(L − k)y‖ ≤ ‖L − σ‖ · tol (see block_krylov_schur.hpp).
    const auto lower = ring(n, 0.0);
    const Eigen::SparseMatrix<double> L = lower.selfadjointView<Eigen::Lower>();
    for (Eigen::Index i = 0; i < r.values.size(); ++i) {
        const double ki = sigma + 1.0 / r.values[i];
        EXPECT_LT((L * r.vectors.col(i) - ki * r.vectors.col(i)).norm(), 4.0 * o.tolerance + 1e-13) << i;
    }
    EXPECT_GT(r.applications, 0u);
}

// Interior shift: the wanted modes are those nearest σ, on both sides (θ of both signs).
TEST(BlockKrylovSchur, InteriorShiftFindsTheModesNearestSigma) {
    const int n = 2000;
    const double sigma = 0.3009;  // between ring eigenvalues, not on one
    RingInverse op(n, sigma);
    BlockKrylovSchurOptions o;
    o.want = 24;
    o.block = 6;
    o.tolerance = 1e-11;
    const auto r = block_krylov_schur(op, constant_vector(n), o);
    const std::vector<double> k = shifted_back(r.values, sigma);
    auto exact = ring_eigenvalues(n);
    exact.erase(exact.begin());  // deflated zero mode
    std::stable_sort(exact.begin(), exact.end(),
                     [&](double a, double b) { return std::abs(a - sigma) < std::abs(b - sigma); });
    exact.resize(24);
    std::sort(exact.begin(), exact.end());
    bool both_sides = false;
    for (std::size_t i = 0; i < k.size(); ++i) {
        EXPECT_NEAR(k[i], exact[i], o.tolerance * std::abs(exact[i] - sigma) + 100 * 2.2e-16 * 4.0) << i;
        both_sides = both_sides || (i > 0 && k[i - 1] < sigma && k[i] > sigma);
    }
    EXPECT_TRUE(both_sides);
}

// Three distinct eigenvalues, each 100-fold: the Krylov space of a block of 8 holds an
// invariant subspace after one step, the next block is numerically dependent and must be
// replaced by fresh directions rather than normalized noise.
TEST(BlockKrylovSchur, BreakdownOnAFewDistinctEigenvalues) {
    Eigen::VectorXd d(300);
    for (int i = 0; i < 300; ++i) d[i] = 1.0 + double(i % 3);  // 1, 2, 3, 1, 2, 3, ...
    Diagonal op(d);
    BlockKrylovSchurOptions o;
    o.want = 12;
    o.block = 8;
    o.tolerance = 1e-12;
    const auto r = block_krylov_schur(op, Eigen::MatrixXd(300, 0), o);
    for (Eigen::Index i = 0; i < r.values.size(); ++i) EXPECT_NEAR(r.values[i], 3.0, 1e-11) << i;
    const Eigen::MatrixXd gram = r.vectors.transpose() * r.vectors;
    EXPECT_LT((gram - Eigen::MatrixXd::Identity(12, 12)).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(BlockKrylovSchur, RejectsABasisTooLargeForTheSpace) {
    Diagonal op(Eigen::VectorXd::LinSpaced(40, 1.0, 2.0));
    BlockKrylovSchurOptions o;
    o.want = 10;
    o.block = 8;  // basis max(2·10 + 16, 10 + 48) = 58: more than 40 rows − 1 deflated
    EXPECT_THROW(block_krylov_schur(op, constant_vector(40), o), jamvib::Error);
    o.basis = 20;  // fewer than want + 2 blocks
    EXPECT_THROW(block_krylov_schur(op, constant_vector(40), o), jamvib::Error);
}
