#pragma once
/// \file minimize.hpp
/// Energy minimization to the rounding floor: FIRE 2.0 (Guénolé et al. 2020) to reach the
/// basin, then Newton steps with the analytic Hessian and a sparse LDLᵀ solve
/// (rattlers and one reference disk removed, so the translations do not make it singular).
#include <cstddef>
#include <functional>

#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

struct MinimizeOptions {
    /// Converged when max_i |Σ_j F_ij| / ⟨|F_ij|⟩ over mobile non-rattlers is below this.
    double relative_force_tolerance = 1e-13;
    /// FIRE hands over to Newton when the relative residual is below this.
    double newton_handover = 1e-4;
    std::size_t max_fire_steps = 2'000'000;
    std::size_t max_newton_steps = 60;
    /// Near the rounding floor Newton keeps its best iterate and stops after this many steps
    /// that do not halve the force residual (more attempts: a luckier rounding, more solves).
    std::size_t floor_attempts = 8;
    /// At the end of a Newton polish that reached the rounding floor (within 100× of it), at
    /// most this many one-ulp moves of single disks, each lowering the largest net force
    /// (a greedy search over the roundings of the minimum to doubles; 0: none).
    std::size_t rounding_search_moves = 20000;
    bool use_newton = true;
    /// Skip FIRE: Newton from the given positions (states next to their minimum, e.g. a
    /// continuation step). A core that Newton cannot balance is reported as not converged
    /// (and one without any rigid disk as unjammed) instead of being relaxed by FIRE.
    bool newton_only = false;
    /// FIRE stops early, reporting `unjammed`, if the energy per mobile disk drops below this
    /// (the system is relaxing to zero energy, i.e. it is below jamming). 0 disables it.
    double unjammed_energy_per_particle = 0.0;
    /// Largest FIRE time step as a fraction of the stability limit 2/√λ_max of its
    /// semi-implicit Euler step, where λ_max is bounded above by Gershgorin's theorem on the
    /// mass-weighted Hessian of the current pairs (refreshed at every neighbour-list rebuild);
    /// FIRE starts at a tenth of it. Beyond the limit the stiffest modes grow, every few steps
    /// go uphill and FIRE restarts (docs/design.md, "FIRE", states the measurement).
    double fire_dt = 0.8;
    /// If > 0 (periodic box, no fixed disks): FIRE relaxes the box edge too, isotropically,
    /// to this virial pressure (units ε/σ_s², as PackingSummary::pressure), by minimizing the
    /// enthalpy U + P·A; Newton then balances the forces at the box FIRE reached, so the final
    /// pressure is P within FIRE's hand-over tolerance. φ is an outcome, not an input.
    double target_pressure = 0.0;
    /// Threads of FIRE's force, update and neighbour-search loops: 0 = the library-wide
    /// thread_count() (jamvib/threads.hpp). One thread below ~2e4 disks, where a hand-off
    /// does not pay. Results are bit-identical for a given count.
    unsigned threads = 0;
    /// Called every few hundred FIRE steps with (step, energy, relative residual).
    std::function<void(std::size_t, double, double)> progress;
};

struct MinimizeResult {
    bool converged = false;
    bool unjammed = false;  ///< energy went to ~0: no rigid network
    bool rigid = false;     ///< Newton's last Hessian of the core was positive definite
    std::size_t fire_steps = 0;
    std::size_t newton_steps = 0;
    double energy = 0;
    double relative_residual = 0;  ///< max |ΣF| / ⟨|F|⟩ at the end
    double max_force = 0;
};

/// Minimizes the packing's positions in place for \p law; refreshes contacts and rattlers.
/// Fixed disks do not move.
MinimizeResult minimize(Packing& packing, const PairLaw& law, const MinimizeOptions& options = {});

}  // namespace jamvib
