#pragma once
// Internal: Newton's method on the rigid core of a packing (no FIRE).
#include <cstddef>

#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"

namespace jamvib::detail {

/// The force level below which no double-precision position can go (absolute): each
/// coordinate is off the true minimum by up to ulp(L)/2, which a contact of stiffness k
/// turns into a force error k·ulp(L); Newton reaches about k_max·ulp(L) in practice.
double rounding_floor(const Packing& packing, const PairLaw& law);

/// Outcome of newton_core().
struct CoreNewtonResult {
    std::size_t iterations = 0;
    bool converged = false;        ///< core force residual below the target or at the rounding floor
    bool rigid = false;            ///< the core Hessian was positive definite without a shift at the end
    bool empty_core = false;       ///< every mobile disk is a rattler: there is no rigid network
    double relative_residual = 0;  ///< max core |Σ_j F_ij| / ⟨|F_ij|⟩ (core pairs) at the end
    double energy = 0;             ///< core energy (pairs between non-rattlers) at the end
};

/// Newton's method with the analytic Hessian and a sparse LDLᵀ solve, on the "core": the
/// mobile disks that are not rattlers, minus one reference disk in a periodic box without
/// fixed disks (the two translations). Forces are those between core disks only; rattlers
/// do not move, so the caller relaxes them afterwards. For single-sided laws the contacts
/// and rattlers are re-identified at every iteration (contacts that open or close change
/// the core). Steps are damped by a line search that accepts an Armijo decrease of the
/// energy or, where energy differences are below rounding, a decrease of |F|²; a Hessian
/// that is not positive definite gets a Levenberg–Marquardt shift and `rigid` is false.
/// \p floor_force is the absolute force level that double-precision positions can reach;
/// within 100× of it the best iterate is kept and returned after \p floor_attempts steps
/// that do not halve its residual (each step there only picks another rounding).
/// With \p stop_when_unstable (continuation steps) it returns, not converged, at the first
/// Hessian that needs a shift of 1e-4 or more: the state is on an unstable direction.
CoreNewtonResult newton_core(Packing& packing, const PairLaw& law, double target_relative, double floor_force,
                             std::size_t max_iterations, std::size_t floor_attempts = 1,
                             bool stop_when_unstable = false);

/// dP/dφ of the packing's own contact network under an affine compression with the core
/// relaxed (linear response: one factorization of the core Hessian), where P is the virial
/// pressure Σ r f / (2A) of the pairs between core disks. For a packing in force balance this
/// is the tangent of its branch P(φ) while no contact opens or closes. \p law's sidedness picks
/// the pairs (double-sided: the stored contacts). NaN if the core Hessian is not positive
/// definite (no rigid network) or the box is not periodic.
double network_pressure_slope(const Packing& packing, const PairLaw& law);

}  // namespace jamvib::detail
