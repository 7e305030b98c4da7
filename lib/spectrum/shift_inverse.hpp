#pragma once
// Internal: the shift-and-invert operator (K − σI)⁻¹ on blocks of vectors, for a K that one
// rank holds whole (its own copy in the rank-slice routes, or a one-rank run), so that
// detail::block_krylov_schur can drive it.
#include <petscmat.h>

#include <memory>
#include <string>

#include "spectrum/block_krylov_schur.hpp"
#include "spectrum/petsc_handles.hpp"

namespace jamvib::detail {

/// The factorization behind a ShiftInverse.
enum class ShiftFactor {
    cholmod,  ///< CHOLMOD supernodal LLᵀ (K − σI positive definite)
    mumps,    ///< MUMPS LDLᵀ (any symmetric K − σI, e.g. σ inside the spectrum)
};

/// (K − σI)⁻¹ for a PETSc matrix \p A on a one-rank communicator. With
/// \p positive_definite (σ below the spectrum, K a minimum) CHOLMOD factors it: its solves on
/// 16 columns take 27 ms per column at N = 1e5, and it needs no pivoting. If CHOLMOD finds
/// K − σI not positive definite after all (a buckling mode), or without that promise, MUMPS's
/// LDLᵀ is used. Throws jamvib::Error (numerical) if neither factors.
class ShiftInverse final : public BlockOperator {
public:
    ShiftInverse(Mat A, double sigma, bool positive_definite);
    ~ShiftInverse() override;
    ShiftInverse(const ShiftInverse&) = delete;
    ShiftInverse& operator=(const ShiftInverse&) = delete;

    [[nodiscard]] std::size_t rows() const override { return rows_; }
    void apply(const double* x, double* y, std::size_t cols) override;
    [[nodiscard]] ShiftFactor factor() const noexcept { return factor_; }

private:
    struct Cholmod;
    std::size_t rows_ = 0;
    ShiftFactor factor_ = ShiftFactor::mumps;
    std::unique_ptr<Cholmod> cholmod_;
    petsc::MatHandle shifted_, mumps_;
};

/// "cholmod" or "mumps".
[[nodiscard]] std::string to_string(ShiftFactor factor);

}  // namespace jamvib::detail
