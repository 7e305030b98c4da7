#pragma once
/// \file jamming.hpp
/// Mechanically stable packings at a target Δφ above jamming onset.
///
/// Protocol (the compression/decompression idea of Gao, Blawzdziewicz & O'Hern, PRE 73,
/// 061304, 2006, run as a quasi-static continuation):
///  1. random positions at φ = initial_phi (0.86), minimized by FIRE + Newton; compressed by
///     0.01 and minimized again while the state is unjammed (relaxes to zero energy or has
///     no rigid core);
///  2. decompression along the packing's branch with a minimization after every step:
///     Newton alone (a predictor on the state's own network, then the single-sided law on
///     the rigid core), steps at most 8× closer to onset and shortened where Newton fails.
///     On one network p^(1/α) is linear in φ − φ_J, so the secant through two states on the
///     same network gives the branch's onset φ_J. Where the branch ends at finite pressure
///     (a contact opens and leaves the network floppy), the packing rearranges by a full
///     FIRE + Newton minimization just below, compressed again in doubling steps while
///     unjammed, and the decompression continues on the new branch;
///  3. φ_J is taken from a secant within min(Δφ, max(Δφ/10, 1e-5)) of onset, and the packing
///     is moved along its branch to φ_J + Δφ and polished to the rounding floor.
/// From N = large_n (5000) on, steps 2–3 are replaced: a branch of ~1e4 disks rearranges
/// every few contact openings, and each rearrangement near onset is a full minimization.
/// There φ_J is extrapolated from the tangent of p^(1/α) on the state's own contact network
/// at the target (linear response of that network: one factorization of its Hessian): the
/// packing is moved to φ_J + Δφ by the current estimate, by a full minimization (FIRE +
/// Newton) or, for moves within 10 % of the distance, by a Newton continuation step along its
/// branch (a full minimization where that fails), and the tangent taken again,
/// until the tangent's φ − φ_J is Δφ within delta_phi_tolerance (at most 12 moves, or until
/// the moves alternate between two networks on either side of the target; the best state
/// is kept if within delta_phi_acceptance of the target, and delta_phi records what it has;
/// further off, the protocol fails). φ_J is then that of the final branch extrapolated over Δφ, not the end
/// of a branch followed to zero pressure.
/// From N = aimed_start_n (5e4) on, for Δφ of at least a quarter of the quench's distance
/// from onset, the route starts aimed instead of from a quench to the floor: a pilot
/// packing of pilot_n (1e4) disks with the same options, quenched at initial_phi and moved
/// once to its φ_J + Δφ, gives the tangent's slope dg/dφ of g = p^(1/α) (an intensive
/// number: within 0.5 % of the large packing's own) and how far the tangent's onset moves
/// along such a move; the large packing is quenched by 8192 FIRE steps only, its distance
/// from onset estimated from its pressure with the pilot's slope, moved to the aimed φ and
/// minimized fully there, and the tangent moves above correct the rest. (Most of a quench's
/// FIRE steps are its slow tail, and the first move's minimization relaxes it anyway.)
/// Where the pilot or the aimed state is not jammed, the quench route runs instead.
/// From N = 5e4 on, every minimization of the protocol hands over from FIRE to Newton at
/// min(minimize.newton_handover, 1e-6) instead of the minimizer's 1e-4: at 1e-4 a large
/// packing is still rearranging somewhere and Newton's shifted steps stall.
/// Trace of every step: log topic "jamming" (jamvib/log.hpp).
#include <cstdint>
#include <functional>
#include <string>

#include "jamvib/law.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

struct JammingOptions {
    std::size_t n = 128;          ///< number of disks, ≥ 4
    double delta_phi = 1e-5;      ///< target φ − φ_J, in [1e-9, 0.2]
    double alpha = 1.0;           ///< law exponent
    double diameter_ratio = 1.4;  ///< large/small diameter, ≥ 1
    double large_fraction = 0.5;  ///< fraction of large disks
    double polydispersity = 0.0;  ///< if > 0: diameters uniform in [1, 1+polydispersity] instead
    std::uint64_t seed = 1;
    /// Packing fraction of the random initial state (compressed by 0.01 until jammed).
    double initial_phi = 0.86;
    /// Relative tolerance on Δφ: the final |Δφ_measured/Δφ − 1| is below this (below large_n;
    /// from large_n on, the aim of the tangent moves, with delta_phi_acceptance the bound).
    double delta_phi_tolerance = 1e-3;
    /// From large_n on, where the tangent moves stop short of delta_phi_tolerance (they alternate
    /// between two networks on either side of the target, or 12 moves), the best state is kept
    /// only if |Δφ_measured/Δφ − 1| ≤ this; otherwise the protocol fails (a numerical error that
    /// names the Δφ reached) rather than return a packing at another Δφ.
    double delta_phi_acceptance = 0.5;
    /// From this N on, φ_J is extrapolated from the branch's tangent at the target (above).
    std::size_t large_n = 5000;
    /// From this N on (and N ≥ large_n), the route starts aimed (above): a pilot packing of
    /// pilot_n disks, then a partial quench moved to the aimed φ.
    std::size_t aimed_start_n = 50000;
    std::size_t pilot_n = 10000;
    MinimizeOptions minimize;
    /// Called with a short stage description and a fraction in [0, 1].
    std::function<void(const std::string&, double)> progress;
};

struct JammingReport {
    std::size_t minimizations = 0;
    std::size_t fire_steps = 0;
    std::size_t newton_steps = 0;
    /// Rearrangements: full minimizations where the followed branch ended at finite pressure
    /// (the compression/decompression steps of Gao et al.).
    std::size_t rearrangements = 0;
    /// Rearrangements that fell back into the basin they left and were kicked out of it by
    /// a random displacement (keyed by the seed, so the packing stays reproducible).
    std::size_t kicks = 0;
    /// Whether the large-N route started aimed (a pilot and a partial quench, see above).
    bool aimed_start = false;
    double seconds = 0;
};

/// Generates a mechanically stable packing at φ_J + Δφ. parameters.phi_j, delta_phi,
/// seed, alpha are set; contacts and rattlers refreshed.
Packing make_jammed_packing(const JammingOptions& options, JammingReport* report = nullptr);

/// A mechanically stable packing at the virial pressure \p pressure (units ε/σ_s², as
/// PackingSummary::pressure) instead of at a Δφ: random positions at options.initial_phi
/// quenched by FIRE at fixed box, then relaxed with the box free (FIRE on the enthalpy
/// U + P·A, MinimizeOptions::target_pressure; 4e5 steps at most) and balanced by Newton at
/// the box it reached. Near onset, where FIRE under the barostat may not settle, the Δφ
/// protocol (make_jammed_packing) runs instead at the Δφ a typical slope of p^(1/α) gives.
/// Either way continuation moves along the packing's branch (dP/dφ by linear response on its
/// network) then put the pressure at P to 1e-8 relative. parameters.phi_j and delta_phi come
/// from the tangent of p^(1/α) on the final network, as in make_jammed_packing's large-N
/// route; options.delta_phi is not used. Throws jamvib::Error (input) for a pressure outside
/// (0, 1], and (numerical) where the branch cannot be brought to P.
Packing make_packing_at_pressure(const JammingOptions& options, double pressure, JammingReport* report = nullptr);

/// A mechanically stable packing by an infinite-rate quench: random positions (the same
/// random state as make_jammed_packing for these options) at packing fraction \p phi,
/// minimized once with \p minimize. Δφ is not controlled (phi_j and delta_phi are NaN); the
/// quick way to a large MS packing for benchmarks and solver tests.
Packing quenched_packing(const JammingOptions& options, double phi, const MinimizeOptions& minimize = {});

/// Re-minimizes a copy of \p packing with \p law at the same φ (the paper's linear and
/// Hertz packings share their network). \p network_identical tells whether the contact
/// network between non-rattlers is unchanged.
Packing reminimize_with_law(const Packing& packing, const PairLaw& law, bool* network_identical,
                            const MinimizeOptions& options = {});

/// True if \p a and \p b have the same contacts between non-rattlers and the same rattlers.
bool same_network(const Packing& a, const Packing& b);

/// The fraction of contacts between non-rattlers (each packing's own rattlers) present in
/// exactly one of \p a and \p b: |A △ B| / |A ∪ B|, 0 for identical contact sets, 1 for
/// disjoint ones (0 if both have none). Rattler changes enter only through the contacts they
/// add or remove. Requires packings of the same size.
double network_difference(const Packing& a, const Packing& b);

}  // namespace jamvib
