#pragma once
// Internal: the FIRE 2.0 minimizer of minimize(), with its own force loop.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/packing.hpp"

namespace jamvib::detail {

/// Outcome of fire().
struct FireOutcome {
    std::size_t steps = 0;
    bool unjammed = false;   ///< energy per particle fell below options.unjammed_energy_per_particle
    bool converged = false;  ///< relative residual below the target
};

/// FIRE 2.0 (Guénolé et al., Comput. Mater. Sci. 175, 109584, 2020; semi-implicit Euler,
/// half-step correction on uphill moves) on the disks with movable[i] != 0. Converged when
/// max |Σ_j F_ij| over the movable disks (non-rattlers only if \p skip_rattlers_in_check)
/// divided by ⟨|F_ij|⟩ is below \p target_relative. Uses options.max_fire_steps, fire_dt (fraction of the stability
/// limit), unjammed_energy_per_particle and progress. Positions are updated in place (not wrapped).
///
/// The disks are renumbered internally in row-major cell order, so that neighbours in space
/// are neighbours in memory (at N = 1e5 the unsorted pair loop misses cache on most pairs),
/// and the pair loop runs in blocks: the force of every pair of a block in a loop the
/// compiler vectorizes, then the scatter. Energies and pair statistics are only formed on
/// the steps that check convergence (on every step with a barostat).
///
/// With \p target_pressure > 0 (periodic box, every disk movable) the box edge is relaxed
/// too, isotropically: FIRE minimizes the enthalpy U + P*·A and converges when, besides the
/// forces, the virial pressure is within target_relative of P*; packing.box holds the new
/// edges on return.
FireOutcome fire(Packing& packing, const PairLaw& law, const std::vector<std::int8_t>& movable, double target_relative,
                 bool skip_rattlers_in_check, const MinimizeOptions& options, double target_pressure = 0.0);

}  // namespace jamvib::detail
