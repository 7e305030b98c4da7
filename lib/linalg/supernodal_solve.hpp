#pragma once
// Internal: forward and back substitution with a CHOLMOD supernodal LLᵀ factor for several
// right-hand sides at once, written for the shift-and-invert eigensolver's blocks.
#include <cholmod.h>

#include <cstddef>
#include <vector>

namespace jamvib::detail {

/// Solves P A Pᵀ = L Lᵀ for \p cols right-hand sides: out = A⁻¹ rhs (column-major,
/// factor.n × cols each; out must not overlap rhs). \p factor is a CHOLMOD supernodal LLᵀ
/// (is_super, is_ll, int indices) whose numeric factorization succeeded. \p workspace is
/// resized as needed and may be kept between calls. With \p signs (n values ±1 in
/// elimination order) the factor is L S Lᵀ = P A Pᵀ (signed_supernodal.hpp) and S is applied
/// between the two substitutions.
///
/// Why not cholmod_solve2: the Hessians' factors have many narrow supernodes (more than half
/// at most 4 columns wide), and CHOLMOD's solve spends its time in BLAS set-up and packing for
/// those tiny blocks. Here the right-hand sides are interleaved (each unknown's values
/// contiguous, 4 or 8 per unknown) so that every factor entry is one broadcast and one or two
/// 4-wide fused multiply-adds, with no BLAS call per supernode (docs/design.md, "Supernodal
/// triangular solves").
void supernodal_solve(const cholmod_factor& factor, const double* rhs, double* out, std::size_t cols,
                      std::vector<double>& workspace, const double* signs = nullptr);

}  // namespace jamvib::detail
