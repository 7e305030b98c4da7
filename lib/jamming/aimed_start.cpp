// The start of the large-N route from aimed_start_n: a pilot packing measures the tangent's
// slope and drift, and the large packing, partially quenched, is moved straight to the φ they
// aim at (docs/design.md, "The jamming protocol's large-N route").
#include <algorithm>
#include <cmath>

#include "core/logging.hpp"
#include "jamming/protocol.hpp"
#include "jamvib/error.hpp"

namespace jamvib::detail {

// A pilot packing of o.pilot_n disks with the same options (its own random state), quenched
// at initial_phi to the floor, its tangent taken, moved once to φ_J + Δφ by a full
// minimization and its tangent taken again. Both numbers are intensive, so the pilot's stand
// for the large packing's. Returns false where the pilot is not jammed at either φ, or where
// Δφ is within 10 % of the pilot's distance or below aimed_start_fraction of it.
bool Protocol::pilot(PilotAim& aim) {
    JammingOptions po = o;
    po.n = o.pilot_n;
    po.progress = nullptr;
    JammingReport pilot_report;
    Protocol pp{po, law, pilot_report};
    auto count = [&]() {
        rep.minimizations += pilot_report.minimizations;
        rep.fire_steps += pilot_report.fire_steps;
        rep.newton_steps += pilot_report.newton_steps;
    };
    MinimizeOptions mo = po.minimize;
    mo.unjammed_energy_per_particle = quench_unjammed_energy_per_particle;
    Packing q = random_packing(po, po.initial_phi);
    MinimizeResult r = pp.run(q, mo);
    const double d0 = pp.is_jammed(q, r) ? pp.tangent_distance(q) : 0.0;
    if (!(d0 > 0.0)) {
        count();
        return false;
    }
    aim.slope = linearized_pressure(q, law) / d0;
    // A target too near the quench's distance for κ to be measured, or nearer onset than the
    // aim can safely reach (see aimed_start): the caller keeps the quench route.
    if (std::abs(d0 - o.delta_phi) < 0.1 * d0 || o.delta_phi < aimed_start_fraction * d0) {
        count();
        return false;
    }
    set_phi(q, q.packing_fraction() - d0 + o.delta_phi);
    r = pp.run(q, mo);
    const double d1 = pp.is_jammed(q, r) ? pp.tangent_distance(q) : 0.0;
    count();
    if (!(d1 > 0.0)) return false;
    aim.kappa = std::clamp((d1 - o.delta_phi) / (d0 - o.delta_phi), 0.0, 0.5);
    JAMVIB_LOG_DEBUG("jamming", "pilot N %zu: distance %.6e then %.6e, slope %.6e kappa %.4f", o.pilot_n, d0, d1,
                     aim.slope, aim.kappa);
    return true;
}

// Instead of a quench at initial_phi to the floor (most of whose FIRE steps are its slow
// tail) followed by a full minimization at the tangent's φ_J + Δφ, the quench stops after
// partial_quench_steps FIRE steps and its pressure, with the pilot's slope, estimates
// φ − φ_J; the state is moved to φ = initial_phi − (distance − Δφ) / (1 − κ) (the tangent's
// onset moves by κ per unit of φ along the move, as the pilot's did) and minimized fully
// there; tangent_route() then corrects the rest, from a first state nearer Δφ than the
// quench route's first move. Returns false (nothing but the pilot spent, or the partial
// quench too) where pilot() does, or the aimed state is not jammed: the caller takes
// first_jammed(). (Δφ must be well above the aim's error, a few % of the distance from onset
// at the quench, for the aimed state to be jammed: aimed_start_fraction.)
bool Protocol::aimed_start(Packing& p) {
    say("pilot packing, N = " + std::to_string(o.pilot_n), 0.05);
    PilotAim aim;
    if (!pilot(aim)) return false;
    say("quenching at phi = " + format_number(o.initial_phi), 0.1);
    p = random_packing(o, o.initial_phi);
    MinimizeOptions partial = o.minimize;
    partial.use_newton = false;
    partial.max_fire_steps = std::min(partial.max_fire_steps, partial_quench_steps);
    partial.relative_force_tolerance = std::max(partial.relative_force_tolerance, partial.newton_handover);
    partial.unjammed_energy_per_particle = quench_unjammed_energy_per_particle;
    const MinimizeResult r = run(p, partial);
    const double g = r.unjammed ? 0.0 : linearized_pressure(p, law);
    if (!(g > 0.0)) return false;
    const double distance = g / aim.slope;
    const double phi = o.initial_phi - (distance - o.delta_phi) / (1.0 - aim.kappa);
    JAMVIB_LOG_DEBUG("jamming", "aimed start: partial quench fire %zu, distance %.6e, to phi %.15f", r.fire_steps,
                     distance, phi);
    if (!(phi > 0.1 && phi < 0.99)) return false;
    set_phi(p, phi);
    say("minimizing at phi = " + format_number(phi), 0.2);
    MinimizeOptions mo = o.minimize;
    mo.unjammed_energy_per_particle = quench_unjammed_energy_per_particle;
    MinimizeResult m = run(p, mo);
    if (!is_jammed(p, m) && !m.unjammed) m = run(p, mo);  // (Newton gave up: FIRE settles it first)
    rep.aimed_start = is_jammed(p, m);
    return rep.aimed_start;
}

}  // namespace jamvib::detail
