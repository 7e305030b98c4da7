// make_packing_at_pressure: a quench, the barostat, and continuation moves to the pressure;
// near onset the Δφ protocol at the Δφ a typical slope gives, then the same moves.
#include <algorithm>
#include <cmath>
#include <limits>

#include "core/logging.hpp"
#include "jamming/protocol.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "minimize/newton.hpp"

namespace jamvib {

namespace detail {

// The first route: a quench at fixed box to FIRE's hand-over residual (from random positions
// the barostat alone needs several times more FIRE steps), then the barostat. Near onset FIRE
// under the barostat can wander without settling (`jamvib pack -n 1024 --pressure 3e-7
// --seed 5`), so it has a budget of fire_budget_at_pressure steps; returns false where the
// result is not jammed, and the caller takes the Δφ protocol instead.
bool Protocol::relax_to_pressure(double pressure, Packing& p) {
    p = random_packing(o, o.initial_phi);
    MinimizeOptions quench = o.minimize;
    quench.use_newton = false;
    quench.relative_force_tolerance = o.minimize.newton_handover;
    say("quenching at phi = " + format_number(o.initial_phi), 0.1);
    run(p, quench);
    MinimizeOptions mo = o.minimize;
    mo.target_pressure = pressure;
    mo.max_fire_steps = std::min(mo.max_fire_steps, fire_budget_at_pressure);
    say("relaxing the box to the pressure", 0.4);
    MinimizeResult r = run(p, mo);
    if (!is_jammed(p, r)) {  // (Newton gave up: FIRE settles it at the box it reached)
        mo.target_pressure = 0.0;
        r = run(p, mo);
    }
    return is_jammed(p, r);
}

// Moves the jammed packing p along its branch to the pressure: δφ = (P* − P) / (dP/dφ), the
// slope by linear response on its network, each move one continuation step (Newton) or,
// where Newton cannot follow, a continuation along the branch (move_along: steps shortened
// where they fail, a full minimization where the branch rearranges). After a move the error
// is the branch's curvature over δφ (FIRE leaves |δP/P| ≲ 1e-4, so ~1e-8 after one move).
// Returns whether |P/P* − 1| ≤ 1e-8.
bool Protocol::match_pressure(Packing& p, double pressure) {
    PairLaw network_law = law;
    network_law.sides = Sides::double_sided;
    for (int move = 0; move < 6; ++move) {
        const double now = summarize(p, law).pressure;
        if (std::abs(now / pressure - 1.0) <= 1e-9) break;
        const double slope = detail::network_pressure_slope(p, network_law);
        JAMVIB_LOG_DEBUG("jamming", "match pressure: P %.9e slope %.6e", now, slope);
        if (!(std::isfinite(slope) && slope > 0.0)) break;
        const double phi = p.packing_fraction();
        const double phi_j = phi - law.alpha * now / slope;  // the tangent's onset, g/g′ = αP/P′
        const double target = phi + (pressure - now) / slope;
        say("moving to the pressure", 0.8);
        Packing c = p;
        // (a Newton step first: move_along stops within 1e-6 of the distance, not of P)
        if (step_to(c, target, false) > 0.0) {
            p = std::move(c);
            continue;
        }
        if (!move_along(p, phi_j, target)) break;
    }
    const double error = std::abs(summarize(p, law).pressure / pressure - 1.0);
    JAMVIB_LOG_DEBUG("jamming", "at pressure: |P/P* - 1| = %.2e", error);
    return error <= 1e-8;
}

}  // namespace detail

Packing make_packing_at_pressure(const JammingOptions& o, double pressure, JammingReport* report) {
    const auto start = std::chrono::steady_clock::now();
    JAMVIB_VERIFY(std::isfinite(pressure) && pressure > 0.0 && pressure <= 1.0,
                  "pack: --pressure must be in (0, 1], got " + format_number(pressure));
    const PairLaw law = detail::validated_law(o);
    JammingReport rep;
    detail::Protocol protocol{o, law, rep};
    Packing p;
    if (!protocol.relax_to_pressure(pressure, p) || !protocol.match_pressure(p, pressure)) {
        // The Δφ protocol at the Δφ that a typical slope of g = p^(1/α) gives, then along the
        // packing's branch to the pressure.
        JammingOptions d = o;
        d.delta_phi = std::clamp(std::pow(pressure, 1.0 / o.alpha) / detail::typical_slope, 1e-10, 0.2);
        JammingReport first;
        p = make_jammed_packing(d, &first);
        rep.minimizations += first.minimizations;
        rep.fire_steps += first.fire_steps;
        rep.newton_steps += first.newton_steps;
        rep.rearrangements += first.rearrangements;
        rep.kicks += first.kicks;
        if (!protocol.match_pressure(p, pressure))
            numerical_error("pack: could not bring the packing to pressure " + format_number(pressure) + " (seed "
                            + std::to_string(o.seed) + ")");
    }
    protocol.say("extrapolating phi_J", 0.9);
    const double distance = protocol.tangent_distance(p);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    protocol.finish(p, distance > 0.0 ? p.packing_fraction() - distance : nan, distance > 0.0 ? distance : nan, start,
                    report);
    return p;
}

}  // namespace jamvib
