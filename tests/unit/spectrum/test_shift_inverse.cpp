// detail::ShiftInverse (lib/linalg/shift_inverse.cpp): (K − σI)⁻¹ on blocks, checked by the
// residual of the solved systems, and its choice of factorization: CHOLMOD when K − σI is
// positive definite as promised, the unpivoted LDLᵀ when it is not (the buckling case) or when
// no promise is made, with its inertia against the ring's analytic spectrum, and MUMPS's
// pivoted LDLᵀ where the unpivoted one cannot factor (a zero diagonal).
#include <gtest/gtest.h>
#include <petscmat.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <numbers>

#include "linalg/petsc_handles.hpp"
#include "linalg/shift_inverse.hpp"
#include "spectrum_fixtures.hpp"

using jamvib::detail::ShiftFactor;
using jamvib::detail::ShiftInverse;

namespace {

// The binary's PETSc session is registered once, in test_spectrum.cpp.

/// The ring Laplacian (2 on the diagonal, −1 to both neighbours, periodic) as a sequential
/// PETSc AIJ matrix; eigenvalues 2 − 2 cos(2πq/n), q = 0 … n − 1.
jamvib::petsc::MatHandle ring(int n) {
    jamvib::petsc::MatHandle a;
    JAMVIB_PETSC(MatCreateSeqAIJ(PETSC_COMM_SELF, n, n, 3, nullptr, a.out()));
    for (PetscInt i = 0; i < n; ++i) {
        const PetscInt cols[3] = {(i + n - 1) % n, i, (i + 1) % n};
        const PetscScalar values[3] = {-1.0, 2.0, -1.0};
        JAMVIB_PETSC(MatSetValues(a.get(), 1, &i, 3, cols, values, INSERT_VALUES));
    }
    JAMVIB_PETSC(MatAssemblyBegin(a.get(), MAT_FINAL_ASSEMBLY));
    JAMVIB_PETSC(MatAssemblyEnd(a.get(), MAT_FINAL_ASSEMBLY));
    return a;
}

/// max over columns of ‖(L − σI) y − x‖ / ‖x‖ for y = op(x), x random (4 columns).
double relative_residual(ShiftInverse& op, int n, double sigma) {
    const Eigen::MatrixXd x = Eigen::MatrixXd::Random(n, 4);
    Eigen::MatrixXd y(n, 4);
    op.apply(x.data(), y.data(), 4);
    double worst = 0;
    for (int c = 0; c < 4; ++c) {
        Eigen::VectorXd r(n);
        for (int i = 0; i < n; ++i)
            r[i] = (2.0 - sigma) * y(i, c) - y((i + n - 1) % n, c) - y((i + 1) % n, c) - x(i, c);
        worst = std::max(worst, r.norm() / x.col(c).norm());
    }
    return worst;
}

/// Eigenvalues 2 − 2 cos(2πq/n) of the ring below σ.
std::int64_t ring_count_below(int n, double sigma) {
    std::int64_t count = 0;
    for (int q = 0; q < n; ++q) count += 2.0 - 2.0 * std::cos(2.0 * std::numbers::pi * q / n) < sigma ? 1 : 0;
    return count;
}

}  // namespace

// Tolerance 1e-10: a backward-stable factorization solves to ~ε κ(L − σI); κ = 4/|σ − λ_near|
// is below 1e4 for these shifts, so the residual of the solution is ~1e-12 at worst.
TEST(ShiftInverse, FactorChoiceAndSolves) {
    const int n = 400;
    const auto a = ring(n);
    const double lambda1 = 2.0 - 2.0 * std::cos(2.0 * std::numbers::pi / n);  // lowest nonzero
    {
        ShiftInverse op(a.get(), -1e-3, true);  // below the spectrum: positive definite
        EXPECT_EQ(op.factor(), ShiftFactor::cholmod);
        EXPECT_EQ(op.rows(), std::size_t(n));
        EXPECT_LT(relative_residual(op, n, -1e-3), 1e-10);
    }
    {
        // Between λ = 0 and λ₁: promised positive definite, but it is not (one negative
        // pivot, like a buckling mode below a shift near 0): CHOLMOD refuses, LDLᵀ solves.
        const double sigma = 0.5 * lambda1;
        ShiftInverse op(a.get(), sigma, true);
        EXPECT_EQ(op.factor(), ShiftFactor::signed_ldlt);
        EXPECT_EQ(op.negative_count(), 1);
        EXPECT_LT(relative_residual(op, n, sigma), 1e-10);
    }
    {
        ShiftInverse op(a.get(), 1.3, false);  // interior shift, no promise
        EXPECT_EQ(op.factor(), ShiftFactor::signed_ldlt);
        EXPECT_EQ(op.negative_count(), ring_count_below(n, 1.3));
        EXPECT_LT(relative_residual(op, n, 1.3), 1e-10);
    }
    {
        // From 2e4 rows the LDLᵀ is the supernodal one (signed_supernodal.cpp). Here σ's
        // nearest eigenvalue is ~3e-4 away, κ ≈ 1e4: still within the tolerance's reasoning.
        const int large = 20002;
        const auto b = ring(large);
        ShiftInverse op(b.get(), 1.3, false);
        EXPECT_EQ(op.factor(), ShiftFactor::signed_ldlt);
        EXPECT_EQ(op.negative_count(), ring_count_below(large, 1.3));
        EXPECT_LT(relative_residual(op, large, 1.3), 1e-10);
        // Another shift on the same analysis (the next slice), then one below the spectrum.
        op.shift_to(0.7, false);
        EXPECT_EQ(op.factor(), ShiftFactor::signed_ldlt);
        EXPECT_EQ(op.negative_count(), ring_count_below(large, 0.7));
        EXPECT_LT(relative_residual(op, large, 0.7), 1e-10);
        op.shift_to(-1e-3, true);
        EXPECT_EQ(op.factor(), ShiftFactor::cholmod);
        EXPECT_LT(relative_residual(op, large, -1e-3), 1e-10);
    }
    {
        // σ = 2 zeroes the whole diagonal (odd n: 2 is no eigenvalue, the matrix is
        // regular): every pivot candidate is 0, so only MUMPS's 2 × 2 pivots factor it.
        const int odd = 401;
        const auto c = ring(odd);
        ShiftInverse op(c.get(), 2.0, false);
        EXPECT_EQ(op.factor(), ShiftFactor::mumps);
        EXPECT_EQ(op.negative_count(), -1);
        EXPECT_LT(relative_residual(op, odd, 2.0), 1e-10);
    }
}
