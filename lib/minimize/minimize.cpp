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
#include "minimize/newton.hpp"

namespace jamvib {

namespace {

struct Residual {
    double max_force = 0;
    double mean_force = 0;
    [[nodiscard]] double relative() const { return mean_force > 0 ? max_force / mean_force : 0.0; }
};

// max |F_i| over mobile particles (skipping rattlers, or only those with mask[i]) and
// ⟨|F_ij|⟩ over interacting pairs.
Residual residual_of(const Packing& p, const std::vector<double>& force, const ForceEvaluation& ev, bool skip_rattlers,
                     const std::vector<std::int8_t>* mask = nullptr) {
    Residual r;
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (p.fixed[i] || (skip_rattlers && p.rattler[i]) || (mask && !(*mask)[i])) continue;
        r.max_force = std::max(r.max_force, std::hypot(force[2 * i], force[2 * i + 1]));
    }
    r.mean_force = ev.interacting ? ev.force_sum / double(ev.interacting) : 0.0;
    return r;
}

// FIRE 2.0 (Guénolé et al., Comput. Mater. Sci. 175, 109584, 2020) with semi-implicit Euler
// and the half-step correction on uphill moves. \p movable selects particles that move.
struct FireOutcome {
    std::size_t steps = 0;
    bool unjammed = false;
    bool converged = false;
};

FireOutcome fire(Packing& p, ForceField& field, const std::vector<std::int8_t>& movable, double target_relative,
                 bool skip_rattlers_in_check, const MinimizeOptions& opt) {
    const std::size_t n = p.size();
    std::vector<double>& x = p.position;
    std::vector<double> v(2 * n, 0.0), f(2 * n, 0.0);
    ForceEvaluation ev = field.compute(x.data(), f.data());
    // Time step from the stiffest current contact, k = α ε/σ² |δ|^(α−1) (for α > 1 the
    // contacts soften as δ → 0, so a fixed step would crawl near onset; for α < 1 they
    // stiffen and a fixed step would be unstable). Without contacts, the linear stiffness.
    double lightest = 1e300;
    for (double m : p.mass) lightest = std::min(lightest, m);
    const PairLaw& law = field.law();
    double k_max = 0.0;
    for (const Pair& q : field.pairs()) {
        const double dx = x[2 * q.i] - x[2 * q.j] + q.sx * p.box.edges[0];
        const double dy = x[2 * q.i + 1] - x[2 * q.j + 1] + q.sy * p.box.edges[1];
        const double sigma = p.sigma(q.i, q.j);
        k_max = std::max(k_max, evaluate_pair(law, std::sqrt(dx * dx + dy * dy), sigma).stiffness);
    }
    double smallest = 1e300;
    for (double d : p.diameter) smallest = std::min(smallest, d);
    const double k_linear = law.epsilon * std::max(1.0, law.alpha) / (smallest * smallest);
    if (!(k_max > 0.0) || !std::isfinite(k_max)) k_max = k_linear;
    k_max = std::clamp(k_max, 1e-12 * k_linear, 1e6 * k_linear);
    const double dt0 = opt.fire_dt * std::sqrt(lightest / k_max);
    const double dt_max = 10.0 * dt0, dt_min = 0.02 * dt0;
    const double f_inc = 1.1, f_dec = 0.5, a_start = 0.25, f_a = 0.99;
    const std::size_t n_delay = 20;
    double dt = dt0, a = a_start;
    std::size_t n_pos = 0;
    FireOutcome out;
    for (std::size_t step = 0; step < opt.max_fire_steps; ++step) {
        if (step % 16 == 0) {
            const Residual r = residual_of(p, f, ev, skip_rattlers_in_check, &movable);
            if (r.relative() < target_relative || r.max_force == 0.0) {
                out.converged = true;
                break;
            }
            if (opt.unjammed_energy_per_particle > 0 && ev.energy < opt.unjammed_energy_per_particle * double(n)) {
                out.unjammed = true;
                break;
            }
            if (opt.progress && step % 4096 == 0) opt.progress(step, ev.energy, r.relative());
        }
        double power = 0.0, vv = 0.0, ff = 0.0;
        for (std::size_t k = 0; k < 2 * n; ++k) {
            if (!movable[k / 2]) continue;
            power += f[k] * v[k];
        }
        if (power > 0.0) {
            if (++n_pos > n_delay) {
                dt = std::min(dt * f_inc, dt_max);
                a *= f_a;
            }
        } else {
            n_pos = 0;
            if (step > n_delay) dt = std::max(dt * f_dec, dt_min);
            a = a_start;
            for (std::size_t k = 0; k < 2 * n; ++k) {
                if (!movable[k / 2]) continue;
                x[k] -= 0.5 * dt * v[k];
                v[k] = 0.0;
            }
        }
        for (std::size_t k = 0; k < 2 * n; ++k) {
            if (!movable[k / 2]) continue;
            v[k] += dt * f[k] / p.mass[k / 2];
            vv += v[k] * v[k];
            ff += f[k] * f[k];
        }
        const double mix = ff > 0 ? a * std::sqrt(vv / ff) : 0.0;
        for (std::size_t k = 0; k < 2 * n; ++k) {
            if (!movable[k / 2]) continue;
            v[k] = (1.0 - a) * v[k] + mix * f[k];
            x[k] += dt * v[k];
        }
        ev = field.compute(x.data(), f.data());
        out.steps = step + 1;
    }
    return out;
}

}  // namespace

MinimizeResult minimize(Packing& packing, const PairLaw& law, const MinimizeOptions& opt) {
    law.validate();
    packing.validate("minimize");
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
        ForceField field(packing, law);
        const double first_target = opt.use_newton ? std::max(opt.newton_handover, opt.relative_force_tolerance)
                                                   : opt.relative_force_tolerance;
        const FireOutcome fo = fire(packing, field, movable, first_target, false, opt);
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
            ForceField field(packing, law);
            MinimizeOptions ro = opt;
            ro.unjammed_energy_per_particle = 0;
            ro.max_fire_steps = 5000;  // (a rattler pinched at the floor would use any budget)
            // Done when the rattlers' forces vanish, or reach 1e-3 of the tolerance or the floor:
            // their contact forces act on the core, whose balance must reach the floor too.
            const PackingSummary now = summarize(packing, law);
            const double at_floor = now.mean_contact_force > 0 ? floor / now.mean_contact_force : 0.0;
            result.fire_steps +=
                fire(packing, field, rattlers_only, std::max(1e-3 * opt.relative_force_tolerance, at_floor), false, ro).steps;
            if (law.sides == Sides::single) refresh_network(packing);
        };
        for (int round = 0; round < 8; ++round) {
            // (a continuation step starts balanced but for the step itself: Newton first)
            if (round > 0 || !opt.newton_only) relax_rattlers();
            const auto before_contacts = packing.contacts;
            const auto before_rattlers = packing.rattler;
            const detail::CoreNewtonResult nr =
                detail::newton_core(packing, law, opt.relative_force_tolerance, floor, opt.max_newton_steps,
                                    opt.floor_attempts);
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
                // closing: let FIRE settle which contacts survive, 100× tighter than before,
                // then polish again.
                ForceField field(packing, law);
                const PackingSummary now = summarize(packing, law);
                const double at_floor = now.mean_contact_force > 0 ? floor / now.mean_contact_force : 0.0;
                const double tighter = std::max({opt.relative_force_tolerance, 1e-2 * now.max_force_residual, at_floor});
                MinimizeOptions fo = opt;
                fo.max_fire_steps = std::min<std::size_t>(opt.max_fire_steps, 200000);
                const FireOutcome fallback = fire(packing, field, movable, tighter, false, fo);
                result.fire_steps += fallback.steps;
                if (law.sides == Sides::single) refresh_network(packing);
                if (fallback.unjammed) return finish_unjammed();  // relaxes to zero energy: below jamming
            }
        }
        relax_rattlers();
    }
    packing.wrap_positions();
    const PackingSummary s = summarize(packing, law);
    result.energy = s.energy;
    result.relative_residual = s.max_force_residual;
    result.max_force = s.max_force;
    result.converged = s.max_force_residual < opt.relative_force_tolerance || s.max_force <= floor;
    return result;
}

}  // namespace jamvib
