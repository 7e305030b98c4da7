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
/// Why not cholmod_solve2: on the N = 1e5 Hessian (192 078 unknowns, 26 306 supernodes, more
/// than half of them at most 4 columns wide) CHOLMOD's solve of 8 columns took 0.22 s, ~1 GB/s
/// over the 101 MB factor read twice, its time in OpenBLAS's dtrsm/dgemm set-up and packing
/// for tiny blocks. Here the right-hand sides are interleaved (each unknown's values
/// contiguous, 4 or 8 per unknown) so that every factor entry is one broadcast and one or two
/// 4-wide fused multiply-adds, with no BLAS call per supernode: 0.080 s for 8 columns,
/// 0.057 s for 4 (CHOLMOD 0.13 s).
void supernodal_solve(const cholmod_factor& factor, const double* rhs, double* out, std::size_t cols,
                      std::vector<double>& workspace, const double* signs = nullptr);

}  // namespace jamvib::detail
