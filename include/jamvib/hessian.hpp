#pragma once
/// \file hessian.hpp
/// The dynamical matrix K = ∂²V/∂ξ∂ξ (paper Eq. 2) as 2×2 pair blocks.
#include <cstdint>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

/// Options of the Hessian.
struct HessianOptions {
    /// true: the exact block V″ n̂n̂ᵀ + (V′/r)(I − n̂n̂ᵀ); false: drop the tension term
    /// (V′/r)(I − n̂n̂ᵀ), the Δφ → 0 limit of the paper's Eq. (4).
    bool stressed = true;
    /// Divide block (i, j) by √(m_i m_j) so eigenvalues are ω².
    bool mass_weighted = true;
    /// Skip pairs that touch a rattler (their rows are dropped by the solvers).
    bool skip_rattlers = true;
};

/// The 2×2 block k of one interacting pair: K_ii += k, K_jj += k, K_ij = K_ji −= k
/// (before mass weighting, which scales K_ij by 1/√(m_i m_j)).
struct PairBlock {
    std::uint32_t i, j;
    double xx, xy, yy;
};

/// The pair blocks of every interacting pair: for single-sided laws every overlapping pair,
/// for double-sided laws the reference contact network. Not mass weighted.
std::vector<PairBlock> hessian_pair_blocks(const Packing& packing, const PairLaw& law,
                                           const HessianOptions& options = {});

/// One nonzero of a sparse matrix.
struct Triplet {
    std::int64_t row, col;
    double value;
};

/// The full 2N × 2N Hessian as triplets (duplicates summed by the consumer), with
/// mass weighting as in \p options.
std::vector<Triplet> hessian_triplets(const Packing& packing, const PairLaw& law, const HessianOptions& options = {});

}  // namespace jamvib
