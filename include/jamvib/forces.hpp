#pragma once
/// \file forces.hpp
/// Energy, forces and virial of a packing under a pair law.
#include <memory>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/neighbors.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

/// Result of one force evaluation.
struct ForceEvaluation {
    double energy = 0.0;          ///< total potential energy V (units of ε)
    double virial = 0.0;          ///< W = Σ_pairs F_ij r_ij; the 2D pressure is p = W / (2A)
    double force_sum = 0.0;       ///< Σ_pairs |F_ij| over interacting pairs
    std::size_t interacting = 0;  ///< number of pairs with nonzero force
};

/// Evaluates V and −∇V for positions of one packing. Single-sided laws keep a Verlet
/// list (rebuilt only when a disk moved half the skin); double-sided laws use the
/// packing's reference contact network and never search for neighbours.
/// The kernel is specialised at compile time on α = 1, α = 3/2 and general α and on
/// the sidedness, so the pair loop has no branch on the law.
class ForceField {
public:
    /// Keeps a reference to \p packing (box, diameters, contacts), which must outlive this.
    ForceField(const Packing& packing, PairLaw law, double skin = 0.3);
    ~ForceField();
    ForceField(ForceField&&) noexcept;
    ForceField& operator=(ForceField&&) noexcept;
    ForceField(const ForceField&) = delete;
    ForceField& operator=(const ForceField&) = delete;

    /// Computes forces ([2N], overwritten) at \p position ([2N]) and returns energy and virial.
    ForceEvaluation compute(const double* position, double* force);
    /// Energy only.
    double energy(const double* position);
    /// The pairs evaluated last (Verlet list or contact network).
    [[nodiscard]] const std::vector<Pair>& pairs() const noexcept;
    [[nodiscard]] const PairLaw& law() const noexcept { return law_; }
    [[nodiscard]] const NeighborList& neighbor_list() const noexcept { return list_; }

private:
    const Packing* packing_;
    PairLaw law_;
    NeighborList list_;
    std::vector<Pair> network_;
};

}  // namespace jamvib
