// detail::SparseCholesky (lib/linalg/sparse_cholesky.cpp), the CHOLMOD route of Newton's
// steps from 20 000 unknowns on: solutions against Eigen's simplicial LDLᵀ of the same matrix
// (an independent factorization), the ordering carried over to a changed pattern, and the
// positive-definiteness verdict that Newton's rigidity test relies on.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include <Eigen/Eigenvalues>

#include "linalg/sparse_cholesky.hpp"

using jamvib::detail::SparseCholesky;
using Matrix = SparseCholesky::Matrix;

namespace {

// A Hessian-shaped matrix: disks on a periodic side × side lattice, each bonded to its right,
// upper and upper-right neighbours by a spring k n̂n̂ᵀ + t (I − n̂n̂ᵀ) (random k ∈ [0.5, 1.5],
// t = 0.05 k, random direction), plus `shift` on the diagonal. Bonds whose index is in
// `dropped` are left out; disk `removed` (if ≥ 0) has no unknowns. Unknowns are 2b, 2b + 1
// for the b-th remaining disk; keys[2b + d] = 2·disk + d.
struct Lattice {
    Matrix lower;
    std::vector<std::int64_t> keys;
};

Lattice lattice(int side, double shift, std::uint64_t seed, const std::vector<int>& dropped = {}, int removed = -1) {
    const int disks = side * side;
    std::vector<int> unknown(std::size_t(disks), -1);
    std::vector<std::int64_t> keys;
    for (int i = 0; i < disks; ++i)
        if (i != removed) {
            unknown[std::size_t(i)] = int(keys.size());
            keys.push_back(2 * i);
            keys.push_back(2 * i + 1);
        }
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    std::vector<Eigen::Triplet<double>> t;
    auto add_block = [&](int a, int b, const double k[2][2], double sign) {
        if (unknown[std::size_t(a)] < 0 || unknown[std::size_t(b)] < 0) return;
        for (int r = 0; r < 2; ++r)
            for (int c = 0; c < 2; ++c) {
                const int row = unknown[std::size_t(a)] + r, column = unknown[std::size_t(b)] + c;
                if (row >= column) t.emplace_back(row, column, sign * k[r][c]);
            }
    };
    int bond = 0;
    for (int y = 0; y < side; ++y)
        for (int x = 0; x < side; ++x)
            for (const auto [ox, oy] : {std::pair{1, 0}, std::pair{0, 1}, std::pair{1, 1}}) {
                const int a = y * side + x, b = ((y + oy) % side) * side + (x + ox) % side;
                const double stiffness = 0.5 + uni(rng), angle = 6.283185307179586 * uni(rng);
                const bool skip = std::find(dropped.begin(), dropped.end(), bond++) != dropped.end();
                if (skip) continue;
                const double nx = std::cos(angle), ny = std::sin(angle), tension = 0.05 * stiffness;
                const double k[2][2] = {
                    {stiffness * nx * nx + tension * (1 - nx * nx), (stiffness - tension) * nx * ny},
                    {(stiffness - tension) * nx * ny, stiffness * ny * ny + tension * (1 - ny * ny)}};
                add_block(a, a, k, 1.0);
                add_block(b, b, k, 1.0);
                add_block(std::max(a, b), std::min(a, b), k, -1.0);  // (lower triangle: the larger index's rows)
            }
    for (std::size_t k = 0; k < keys.size(); ++k) t.emplace_back(int(k), int(k), shift);
    Lattice out;
    out.lower.resize(Eigen::Index(keys.size()), Eigen::Index(keys.size()));
    out.lower.setFromTriplets(t.begin(), t.end());
    out.lower.makeCompressed();
    out.keys = std::move(keys);
    return out;
}

// max |x − x_ref| / max |x_ref| with x_ref from Eigen's simplicial LDLᵀ.
double against_simplicial(const Matrix& lower, const Eigen::VectorXd& rhs, const Eigen::VectorXd& x) {
    Eigen::SimplicialLDLT<Matrix, Eigen::Lower> reference(lower);
    EXPECT_EQ(reference.info(), Eigen::Success);
    const Eigen::VectorXd expected = reference.solve(rhs);
    return (x - expected).lpNorm<Eigen::Infinity>() / expected.lpNorm<Eigen::Infinity>();
}

// Both factorizations are backward stable; with the diagonal shift 0.01 against bond
// stiffnesses ≤ 1.5 × 6 per disk the condition number is ~1e3, so the two solutions agree to
// ~1e3 × 1e-16 × (a growth factor of a few): 1e-11 leaves room, and an ordering or pattern
// mix-up (a wrong entry, a lost block) is off by O(1).
constexpr double agreement = 1e-11;

}  // namespace

TEST(SparseCholesky, SupernodalSolveMatchesSimplicial) {
    const Lattice m = lattice(101, 0.01, 1);  // 20 402 unknowns: the CHOLMOD route
    ASSERT_GE(m.lower.rows(), SparseCholesky::supernodal_from);
    SparseCholesky solver;
    solver.analyze(m.lower, m.keys);
    EXPECT_FALSE(solver.ordering_reused());
    ASSERT_TRUE(solver.factorize(m.lower));
    const Eigen::VectorXd rhs = Eigen::VectorXd::LinSpaced(m.lower.rows(), -1.0, 2.0).array().sin();
    EXPECT_LT(against_simplicial(m.lower, rhs, solver.solve(rhs)), agreement);
}

TEST(SparseCholesky, SeveralRightHandSidesMatchSimplicial) {
    // The supernodal solve takes columns in groups of 8 and a rest of up to 4, padding each
    // group with zeros: 1, 3, 4, 5, 8, 13 columns cover a lone padded group of 4, a full group
    // of 4, a padded group of 8, a full one and 8 + 5. Every column is checked against its
    // own simplicial solve (an independent factorization), to the same `agreement`.
    const Lattice m = lattice(101, 0.01, 2);
    SparseCholesky solver;
    solver.analyze(m.lower, m.keys);
    ASSERT_TRUE(solver.factorize(m.lower));
    Eigen::SimplicialLDLT<Matrix, Eigen::Lower> reference(m.lower);
    ASSERT_EQ(reference.info(), Eigen::Success);
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal;
    for (const Eigen::Index cols : {1, 3, 4, 5, 8, 13}) {
        Eigen::MatrixXd rhs(m.lower.rows(), cols);
        for (Eigen::Index k = 0; k < rhs.size(); ++k) rhs.data()[k] = normal(rng);
        Eigen::MatrixXd x(m.lower.rows(), cols);
        solver.solve(rhs.data(), x.data(), std::size_t(cols));
        const Eigen::MatrixXd expected = reference.solve(rhs);
        for (Eigen::Index c = 0; c < cols; ++c)
            EXPECT_LT(
                (x.col(c) - expected.col(c)).lpNorm<Eigen::Infinity>() / expected.col(c).lpNorm<Eigen::Infinity>(),
                agreement)
                << cols << " columns, column " << c;
    }
}

TEST(SparseCholesky, OrderingCarriesOverToAChangedPattern) {
    SparseCholesky solver;
    const Lattice first = lattice(101, 0.01, 2);
    solver.analyze(first.lower, first.keys);
    ASSERT_TRUE(solver.factorize(first.lower));
    const Eigen::VectorXd rhs0 = Eigen::VectorXd::Ones(first.lower.rows());
    EXPECT_LT(against_simplicial(first.lower, rhs0, solver.solve(rhs0)), agreement);

    // A few bonds gone (contacts opened) and a disk gone (it became a rattler): every unknown
    // after it is renumbered, but its key names the same coordinate.
    const Lattice second = lattice(101, 0.01, 2, {5, 400, 9000, 20000}, 3000);
    solver.analyze(second.lower, second.keys);
    EXPECT_TRUE(solver.ordering_reused());
    ASSERT_TRUE(solver.factorize(second.lower));
    const Eigen::VectorXd rhs = Eigen::VectorXd::LinSpaced(second.lower.rows(), 0.0, 5.0).array().cos();
    EXPECT_LT(against_simplicial(second.lower, rhs, solver.solve(rhs)), agreement);

    // Without keys nothing can be matched: a fresh ordering.
    solver.analyze(first.lower);
    EXPECT_FALSE(solver.ordering_reused());
    ASSERT_TRUE(solver.factorize(first.lower));
    EXPECT_LT(against_simplicial(first.lower, rhs0, solver.solve(rhs0)), agreement);
}

TEST(SparseCholesky, ReportsMatricesThatAreNotPositiveDefinite) {
    // The bonds' matrix has the two translations as null vectors (periodic lattice); a
    // negative diagonal shift makes it indefinite, as a floppy or buckling core would be.
    for (const bool large : {true, false}) {
        const Lattice m = lattice(large ? 101 : 20, -1e-3, 3);
        SparseCholesky solver;
        solver.analyze(m.lower, m.keys);
        EXPECT_FALSE(solver.factorize(m.lower)) << (large ? "supernodal" : "simplicial");
        const Lattice ok = lattice(large ? 101 : 20, 1e-3, 3);
        solver.analyze(ok.lower, ok.keys);
        EXPECT_TRUE(solver.factorize(ok.lower)) << (large ? "supernodal" : "simplicial");
    }
}

namespace {

// ‖A x − b‖∞ / (‖A‖∞ ‖x‖∞ + ‖b‖∞) for A given by its lower triangle: the backward error,
// which a stable factorization keeps at a small multiple of 1e-16 however ill-conditioned A
// is (an interior shift makes K − σI as ill-conditioned as σ is close to an eigenvalue).
double backward_error(const Matrix& lower, const Eigen::VectorXd& x, const Eigen::VectorXd& b) {
    const Matrix full = lower.selfadjointView<Eigen::Lower>();
    const Eigen::VectorXd r = full * x - b;
    double norm = 0.0;
    for (Eigen::Index c = 0; c < full.outerSize(); ++c) {
        double column = 0.0;
        for (Matrix::InnerIterator it(full, c); it; ++it) column += std::abs(it.value());
        norm = std::max(norm, column);
    }
    return r.lpNorm<Eigen::Infinity>() / (norm * x.lpNorm<Eigen::Infinity>() + b.lpNorm<Eigen::Infinity>());
}

// Backward error allowed for the signed (unpivoted) LDLᵀ: its growth is bounded only by how
// close the leading blocks come to singular; 1e-12 is 1e4 ulps, far above what a healthy
// factor gives (~1e-16 measured) and far below what a wrong sign or a lost update gives (O(1)).
constexpr double signed_backward = 1e-12;

}  // namespace

TEST(SparseCholesky, IndefiniteFactorCountsInertiaAndSolves) {
    // K − σI with σ inside the lattice's spectrum: some hundreds of eigenvalues below σ. The
    // inertia is checked against Eigen's simplicial LDLᵀ (its own AMD ordering, so other
    // pivots) on the supernodal route and against dense eigenvalues on the simplicial one;
    // solves by their backward error, for 1, 5 and 13 columns (the sign step in every group
    // layout of the supernodal solve).
    for (const int side : {101, 20}) {
        // (σ = 0.05 puts ~100 of the 20 402 eigenvalues below it; the 800 of the small
        // lattice are sparser at the bottom, so σ = 1 there.)
        const Lattice m = lattice(side, side == 101 ? -0.05 : -1.0, 4);
        SparseCholesky solver;
        solver.analyze(m.lower, m.keys);
        EXPECT_FALSE(solver.factorize(m.lower));
        ASSERT_TRUE(solver.factorize_indefinite(m.lower)) << side;
        std::int64_t expected = 0;
        if (side == 101) {
            Eigen::SimplicialLDLT<Matrix, Eigen::Lower> reference(m.lower);
            ASSERT_EQ(reference.info(), Eigen::Success);
            expected = (reference.vectorD().array() < 0).count();
        } else {
            const Eigen::MatrixXd dense = Matrix(m.lower.selfadjointView<Eigen::Lower>()).toDense();
            expected = (Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(dense).eigenvalues().array() < 0).count();
        }
        EXPECT_GT(expected, 10) << side;
        EXPECT_EQ(solver.negative_pivots(), expected) << side;
        std::mt19937_64 rng(11);
        std::normal_distribution<double> normal;
        for (const Eigen::Index cols : {1, 5, 13}) {
            Eigen::MatrixXd rhs(m.lower.rows(), cols), x(m.lower.rows(), cols);
            for (Eigen::Index k = 0; k < rhs.size(); ++k) rhs.data()[k] = normal(rng);
            solver.solve(rhs.data(), x.data(), std::size_t(cols));
            for (Eigen::Index c = 0; c < cols; ++c)
                EXPECT_LT(backward_error(m.lower, x.col(c), rhs.col(c)), signed_backward) << side << ", column " << c;
        }
        // A positive definite factorization afterwards solves with its own factor again.
        const Lattice ok = lattice(side, 0.01, 4);
        ASSERT_TRUE(solver.factorize(ok.lower));
        const Eigen::VectorXd rhs = Eigen::VectorXd::Ones(ok.lower.rows());
        EXPECT_LT(against_simplicial(ok.lower, rhs, solver.solve(rhs)), agreement) << side;
    }
}
