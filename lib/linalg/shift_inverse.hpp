#pragma once
// Internal: the shift-and-invert operator (K − σI)⁻¹ on blocks of vectors, for a K that one
// rank holds whole (its own copy in the rank-slice routes, or a one-rank run), so that
// detail::block_krylov_schur can drive it.
#include <petscmat.h>

#include <cstdint>
#include <memory>

#include "linalg/block_krylov_schur.hpp"
#include "linalg/petsc_handles.hpp"

namespace jamvib::detail {

/// MUMPS's LDLᵀ of A − σI (symmetric, with pivoting: any σ) for a sequence of shifts. The
/// first factor() runs MUMPS's analysis; later ones copy A's values and refactor numerically
/// on the same pattern (K − σI keeps K's pattern), about half the cost of a fresh
/// factorization. Serves the inertia counts (on A's communicator, one rank or several)
/// and ShiftInverse's solves (one rank).
class MumpsShiftedFactor {
public:
    explicit MumpsShiftedFactor(Mat A) : A_(A) {}
    /// Factors A − σI; error() tells whether MUMPS succeeded.
    void factor(double sigma);
    [[nodiscard]] MatFactorError error() const;
    /// Eigenvalues of A below the last σ (the negative pivots of its LDLᵀ).
    [[nodiscard]] std::int64_t negative_count() const;
    /// y = (A − σI)⁻¹ x for \p cols columns of this rank's rows of A (column-major, leading
    /// dimension the local rows); collective over A's communicator.
    void solve(const double* x, double* y, std::size_t cols) const;
    /// Frees the factor and the shifted copy.
    void release();
    /// Frees the shifted copy of A only (MUMPS holds its own copy of the entries): for a factor
    /// that is solved with but not refactored; a later factor() makes the copy again.
    void release_shifted_copy() { shifted_.reset(); }

private:
    Mat A_;
    petsc::MatHandle shifted_, factor_;
};

/// The factorization behind a ShiftInverse.
enum class ShiftFactor {
    cholmod,      ///< CHOLMOD supernodal LLᵀ (K − σI positive definite)
    signed_ldlt,  ///< LDLᵀ on CHOLMOD's supernodes, pivoting inside each (σ inside the spectrum)
    mumps,        ///< MUMPS LDLᵀ with full pivoting (where signed_ldlt was not accurate)
};

/// (K − σI)⁻¹ for a PETSc matrix \p A on a one-rank communicator. With
/// \p positive_definite (σ below the spectrum, K a minimum) CHOLMOD factors it, with no
/// pivoting, and SparseCholesky's own supernodal substitution solves (supernodal_solve.hpp says
/// why not CHOLMOD's). Otherwise (σ inside
/// the spectrum, or CHOLMOD found a buckling mode) the same supernodes carry an LDLᵀ with
/// pivoting inside each supernode (signed_supernodal.hpp), kept if a solve of a random
/// right-hand side has a backward error within 1e-15, or within 1e-14 with one step of
/// iterative refinement added to every application; failing that, MUMPS's pivoted LDLᵀ (several
/// times slower solves: docs/design.md, "Signed supernodal LDLᵀ"). Throws jamvib::Error (numerical) if none factors.
class ShiftInverse final : public BlockOperator {
public:
    ShiftInverse(Mat A, double sigma, bool positive_definite);
    ~ShiftInverse() override;
    ShiftInverse(const ShiftInverse&) = delete;
    ShiftInverse& operator=(const ShiftInverse&) = delete;

    /// Refactors for another shift (the same matrix): the symbolic analysis is kept, only the
    /// numeric factorization is redone, with the same choice of factor as the constructor's.
    void shift_to(double sigma, bool positive_definite);

    [[nodiscard]] std::size_t rows() const override { return rows_; }
    void apply(const double* x, double* y, std::size_t cols) override;
    [[nodiscard]] ShiftFactor factor() const noexcept { return factor_; }
    /// Eigenvalues of K below σ where the factor knows them (signed_ldlt, cholmod: 0), else −1.
    [[nodiscard]] std::int64_t negative_count() const noexcept { return negative_; }

private:
    struct Cholmod;
    Mat A_;
    std::size_t rows_ = 0;
    ShiftFactor factor_ = ShiftFactor::mumps;
    std::int64_t negative_ = -1;
    std::unique_ptr<Cholmod> cholmod_;
    std::unique_ptr<MumpsShiftedFactor> mumps_;
};

}  // namespace jamvib::detail
