#include "jamvib/minimize.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/neighbors.hpp"
#include "minimize/fire.hpp"
#include "minimize/newton.hpp"
#include "minimize/rounding_search.hpp"

namespace jamvib {

namespace {

/// Reach of the local rattler relaxation beyond contact, in small diameters: a rattler sits in
/// a cage of the core and moves by less than the cage's gap; one that moves farther than
/// this is relaxed again with the whole packing.
constexpr double rattler_reach = 0.5;
/// From this many disks on, the rattlers' relaxation has a larger FIRE budget (minimize()
/// says why).
constexpr std::size_t many_rattlers_from = 50000;

// FIRE on the rattlers (movable) with the core held, on the sub-packing of the rattlers and
// the disks within rattler_reach of contact with one: the pair loop is that of the
// sub-packing, not the packing's, whose cost would grow with N for a few percent of the
// disks, several times per minimization. If a rattler moves farther than the
// reach (a disk outside the sub-packing might have come into contact), the relaxation is
// repeated from the start on the whole packing. Returns FIRE's steps.
std::size_t relax_rattlers_locally(Packing& packing, const PairLaw& law, const std::vector<std::int8_t>& rattlers,
                                   double target, const MinimizeOptions& options) {
    const std::size_t n = packing.size();
    const double small = *std::min_element(packing.diameter.begin(), packing.diameter.end());
    const double reach = rattler_reach * small;
    std::vector<std::int64_t> local(n, -1);
    std::vector<std::uint32_t> members;
    auto add = [&](std::uint32_t i) {
        if (local[i] < 0) {
            local[i] = std::int64_t(members.size());
            members.push_back(i);
        }
    };
    for (std::size_t i = 0; i < n; ++i)
        if (rattlers[i]) add(std::uint32_t(i));
    for (const Pair& q : find_pairs(packing, packing.position.data(), reach)) {
        if (rattlers[q.i]) add(q.j);
        if (rattlers[q.j]) add(q.i);
    }
    auto whole = [&]() { return detail::fire(packing, law, rattlers, target, false, options).steps; };
    if (2 * members.size() > n) return whole();  // (no gain: most disks are within reach)
    const std::size_t m = members.size();
    Packing sub;
    sub.box = packing.box;
    sub.position.resize(2 * m);
    sub.diameter.resize(m);
    sub.mass.resize(m);
    sub.species.resize(m);
    sub.fixed.assign(m, 0);
    sub.rattler.resize(m);
    std::vector<std::int8_t> movable(m);
    for (std::size_t k = 0; k < m; ++k) {
        const std::size_t i = members[k];
        sub.position[2 * k] = packing.position[2 * i];
        sub.position[2 * k + 1] = packing.position[2 * i + 1];
        sub.diameter[k] = packing.diameter[i];
        sub.mass[k] = packing.mass[i];
        sub.species[k] = packing.species[i];
        sub.rattler[k] = packing.rattler[i];
        movable[k] = rattlers[i];
    }
    for (const Contact& c : packing.contacts)
        if (local[std::size_t(c[0])] >= 0 && local[std::size_t(c[1])] >= 0)
            sub.contacts.push_back({local[std::size_t(c[0])], local[std::size_t(c[1])]});
    const std::size_t steps = detail::fire(sub, law, movable, target, false, options).steps;
    double moved = 0.0;
    for (std::size_t k = 0; k < m; ++k)
        moved = std::max(moved, std::hypot(sub.position[2 * k] - packing.position[2 * members[k]],
                                           sub.position[2 * k + 1] - packing.position[2 * members[k] + 1]));
    if (!(moved < reach)) return steps + whole();
    for (std::size_t k = 0; k < m; ++k)
        if (movable[k]) {
            packing.position[2 * members[k]] = sub.position[2 * k];
            packing.position[2 * members[k] + 1] = sub.position[2 * k + 1];
        }
    return steps;
}

}  // namespace

MinimizeResult minimize(Packing& packing, const PairLaw& law, const MinimizeOptions& opt) {
    law.validate();
    packing.validate("minimize");
    JAMVIB_VERIFY(std::isfinite(opt.target_pressure) && opt.target_pressure >= 0.0,
                  "minimize: target pressure must be finite and >= 0, got " + format_number(opt.target_pressure));
    JAMVIB_VERIFY(opt.target_pressure == 0.0 || !(opt.use_newton && opt.newton_only),
                  "minimize: a target pressure relaxes the box by FIRE, which newton_only skips");
    const std::size_t n = packing.size();
    MinimizeResult result;
    std::vector<std::int8_t> movable(n);
    for (std::size_t i = 0; i < n; ++i) movable[i] = packing.fixed[i] ? 0 : 1;
    auto finish_unjammed = [&]() {
        result.unjammed = true;
        if (law.sides == Sides::single) refresh_network(packing);
        const PackingSummary s = summarize(packing, law);
        result.energy = s.energy;
        result.relative_residual = s.max_force_residual;
        result.max_force = s.max_force;
        return result;
    };
    if (!(opt.use_newton && opt.newton_only)) {
        const double first_target =
            opt.use_newton ? std::max(opt.newton_handover, opt.relative_force_tolerance) : opt.relative_force_tolerance;
        if (opt.target_pressure > 0.0) packing.position_low.clear();  // (the box moves: low parts stale)
        const detail::FireOutcome fo =
            detail::fire(packing, law, movable, first_target, false, opt, opt.target_pressure);
        result.fire_steps += fo.steps;
        if (fo.unjammed) return finish_unjammed();
    }
    if (law.sides == Sides::single) refresh_network(packing);
    const double floor = detail::rounding_floor(packing, law);
    if (opt.use_newton) {
        // Newton works on the rigid core with the rattlers held; the rattlers are then relaxed
        // alone (the core held): with fewer than 3 contacts a rattler has no stable overlapped
        // state, so this removes every force it exerts on the core. A rattler that cannot get
        // free has 3 contacts and joins the core at the next round. Repeat until the network
        // and the rattlers are stable.
        auto relax_rattlers = [&]() {
            std::vector<std::int8_t> rattlers_only(n);
            bool any = false;
            for (std::size_t i = 0; i < n; ++i) {
                rattlers_only[i] = packing.rattler[i] && !packing.fixed[i];
                any = any || rattlers_only[i];
            }
            // Without a core there is nothing to relax the rattlers against (unjammed).
            if (!any || packing.mobile_nonrattler_count() == 0) return;
            MinimizeOptions ro = opt;
            ro.unjammed_energy_per_particle = 0;
            // (a rattler pinched at the floor would use any budget). Large packings get 20×
            // more: among ~8e4 rattlers some escape their squeeze between core disks slowly,
            // and until they do their contact forces stay on the core: a budget of 5000 steps
            // left the core's residual of a large quench above the jammed test's, so the
            // protocol compressed and quenched again. On the rattlers' sub-packing a step is
            // cheap, and FIRE stops at the target well within this budget.
            ro.max_fire_steps = n >= many_rattlers_from ? 100000 : 5000;
            // Done when the rattlers' forces vanish, or reach 1e-3 of the tolerance or the floor:
            // their contact forces act on the core, whose balance must reach the floor too.
            const PackingSummary now = summarize(packing, law);
            const double at_floor = now.mean_contact_force > 0 ? floor / now.mean_contact_force : 0.0;
            result.fire_steps += relax_rattlers_locally(packing, law, rattlers_only,
                                                        std::max(1e-3 * opt.relative_force_tolerance, at_floor), ro);
            if (law.sides == Sides::single) refresh_network(packing);
        };
        for (int round = 0; round < 8; ++round) {
            // (a continuation step starts balanced but for the step itself: Newton first)
            if (round > 0 || !opt.newton_only) relax_rattlers();
            const auto before_contacts = packing.contacts;
            const auto before_rattlers = packing.rattler;
            const double entering_residual = summarize(packing, law).max_force_residual;
            const detail::CoreNewtonResult nr =
                detail::newton_core(packing, law, opt.relative_force_tolerance, floor, opt.max_newton_steps,
                                    opt.floor_attempts, opt.newton_only && law.sides == Sides::single);
            result.newton_steps += nr.iterations;
            result.rigid = nr.rigid;
            if (nr.empty_core) {
                if (opt.newton_only) return finish_unjammed();
                result.rigid = false;
            }
            if (packing.contacts == before_contacts && packing.rattler == before_rattlers && nr.converged) break;
            if (!nr.converged && opt.newton_only) break;  // the caller decides (continuation step too long)
            if (!nr.converged && round % 2 == 1) {
                // Newton stalls where the core is floppy or a contact keeps opening and
                // closing: let FIRE settle which contacts survive, 100× tighter than before
                // Newton or after it, whichever was better (a stalled Newton can leave the
                // residual far above where it started: measured at N = 1e5 near onset, 6e-4
                // on entry and 1e-2…40 after, so a target relative to the end let FIRE stop
                // at once and Newton stall again, eight rounds of ~40 s), then polish again.
                const PackingSummary now = summarize(packing, law);
                const double at_floor = now.mean_contact_force > 0 ? floor / now.mean_contact_force : 0.0;
                const double before = std::min(entering_residual, now.max_force_residual);
                const double tighter = std::max({opt.relative_force_tolerance, 1e-2 * before, at_floor});
                MinimizeOptions fo = opt;
                fo.max_fire_steps = std::min<std::size_t>(opt.max_fire_steps, 200000);
                const detail::FireOutcome fallback = detail::fire(packing, law, movable, tighter, false, fo);
                result.fire_steps += fallback.steps;
                if (law.sides == Sides::single) refresh_network(packing);
                if (fallback.unjammed) return finish_unjammed();  // relaxes to zero energy: below jamming
            }
        }
        relax_rattlers();
    }
    packing.wrap_positions();
    PackingSummary s = summarize(packing, law);
    // The search over roundings runs on the wrapped positions (wrapping after it would round
    // the shifted coordinates anew and could undo its moves), and is kept only where
    // summarize()'s own pair loop agrees that it lowered the largest net force.
    if (opt.use_newton && opt.rounding_search_moves > 0 && packing.position_low.empty() && s.max_force > 0.0
        && s.max_force <= 100.0 * floor) {
        const std::vector<double> kept = packing.position;
        detail::search_rounding(packing, law, opt.rounding_search_moves);
        const PackingSummary searched = summarize(packing, law);
        if (searched.max_force <= s.max_force) s = searched;
        else packing.position = kept;
    }
    result.energy = s.energy;
    result.relative_residual = s.max_force_residual;
    result.max_force = s.max_force;
    result.converged = s.max_force_residual < opt.relative_force_tolerance || s.max_force <= floor;
    return result;
}

}  // namespace jamvib
