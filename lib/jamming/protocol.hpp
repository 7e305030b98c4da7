#pragma once
// Internal: the state and steps the jamming routes share. One file per route:
//   compression.cpp    stage 1, random positions compressed until jammed (Protocol::first_jammed)
//   continuation.cpp   the Δφ route below large_n: decompression along the branch to a secant's
//                      φ_J, the move to φ_J + Δφ, rearrangements (continuation_route)
//   tangent_route.cpp  the Δφ route from large_n: φ_J from the tangent at the target (tangent_route)
//   aimed_start.cpp    its start from aimed_start_n: a pilot packing and a partial quench
//   pressure.cpp       make_packing_at_pressure (relax_to_pressure, match_pressure)
//   protocol.cpp       what they share: minimizations, the jammed test, continuation steps,
//                      the tangent's distance, the final polish
//   jamming.cpp        the public entry points; make_jammed_packing chooses the route.
#include <chrono>
#include <cstdint>
#include <string>

#include "jamvib/jamming.hpp"
#include "jamvib/law.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/packing.hpp"

namespace jamvib::detail {

/// From this many disks on, the protocol's minimizations hand over from FIRE to Newton at
/// large_core_handover (Protocol::run says why).
constexpr std::size_t large_core_n = 50000;
constexpr double large_core_handover = 1e-6;
/// FIRE steps of the aimed start's partial quench at initial_phi (Protocol::aimed_start).
constexpr std::size_t partial_quench_steps = 8192;
/// The aimed start runs only for Δφ at least this fraction of the pilot's distance at the quench.
constexpr double aimed_start_fraction = 0.25;
/// FIRE steps of the barostat in make_packing_at_pressure (Protocol::relax_to_pressure).
constexpr std::size_t fire_budget_at_pressure = 400000;
/// A typical slope dg/dφ of g = p^(1/α) (0.26–0.40 for N = 32…1e4, both laws): the first
/// guess of a distance from onset before a secant or a tangent is known.
constexpr double typical_slope = 0.3;
/// Energy per mobile disk below which a quench is relaxing to zero, i.e. unjammed: a state
/// 1e-4 above onset has ~1e-9 (linear law).
constexpr double quench_unjammed_energy_per_particle = 1e-14;

/// Random positions for \p o at packing fraction \p phi (bidisperse or polydisperse, periodic
/// square box), from the stream of o.seed.
Packing random_packing(const JammingOptions& o, double phi);

/// The options both protocols share, validated (input errors naming the flag); returns their
/// single-sided law.
PairLaw validated_law(const JammingOptions& o);

/// Scales the box and positions affinely to packing fraction \p phi.
void set_phi(Packing& p, double phi);

/// g = p^(1/α): linear in φ − φ_J on one contact network near onset (0 without pressure).
double linearized_pressure(const Packing& p, const PairLaw& law);

/// One run of the protocol: its options, law and report, and the steps every route uses.
struct Protocol {
    const JammingOptions& o;
    PairLaw law;
    JammingReport& rep;
    std::uint64_t kicks_ = 0;   ///< random kicks so far (keys the next kick's stream)
    int returns_in_a_row_ = 0;  ///< consecutive rearrangements back into the network they left

    // protocol.cpp: shared steps.
    MinimizeResult run(Packing& p, MinimizeOptions mo, bool last = false);
    void say(const std::string& what, double fraction) const;
    bool is_jammed(const Packing& q, const MinimizeResult& m) const;
    double step_to(Packing& q, double phi_target, bool allow_fire, std::size_t fire_budget = 20000);
    bool predict(Packing& q, double phi_target);
    double correct(Packing& q, const Packing& start, double phi_target, bool allow_fire, std::size_t fire_budget);
    double tangent_distance(const Packing& a) const;
    void finish(Packing& p, double phi_j, double delta_phi, std::chrono::steady_clock::time_point start,
                JammingReport* report);

    // compression.cpp
    Packing first_jammed(double& phi_lo);

    // continuation.cpp
    void continuation_route(Packing& jammed, double phi_lo, double& phi_j, double& measured);
    void continuation(Packing& a, double phi_lo, double aim, double aim_tolerance, double& phi_j_out,
                      double& measured_out);
    bool move_along(Packing& a, double phi_j, double phi_target);
    void rearrange(Packing& a, double phi_below, double distance);
    void kick(Packing& q, double amplitude, std::uint64_t number) const;

    // tangent_route.cpp
    void tangent_route(Packing& a, double& phi_j_out, double& measured_out);
    bool tangent_move(Packing& a, double phi_target, double distance);

    // aimed_start.cpp
    /// What a pilot packing tells the aimed start: the tangent's slope dg/dφ of g = p^(1/α)
    /// at the quench, and κ, how far the tangent's onset moves per unit of φ when the state
    /// is moved to φ_J + Δφ by a full minimization (the branch's curvature over the move).
    struct PilotAim {
        double slope = 0.0;
        double kappa = 0.0;
    };
    bool pilot(PilotAim& aim);
    bool aimed_start(Packing& p);

    // pressure.cpp
    bool relax_to_pressure(double pressure, Packing& p);
    bool match_pressure(Packing& p, double pressure);
};

}  // namespace jamvib::detail
