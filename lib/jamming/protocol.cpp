// The steps every jamming route shares: minimizations, the jammed test, one continuation
// step (predictor and corrector), the tangent's distance from onset and the final polish.
#include "jamming/protocol.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "core/logging.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "minimize/newton.hpp"

namespace jamvib::detail {

Packing random_packing(const JammingOptions& o, double phi) {
    Packing p;
    const std::size_t n = o.n;
    p.diameter.resize(n);
    p.species.resize(n);
    std::mt19937_64 rng(o.seed);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const std::size_t n_large = std::size_t(std::llround(o.large_fraction * double(n)));
    for (std::size_t i = 0; i < n; ++i) {
        if (o.polydispersity > 0.0) {
            p.diameter[i] = 1.0 + o.polydispersity * uni(rng);
            p.species[i] = 0;
        } else {
            const bool large = i >= n - n_large;
            p.diameter[i] = large ? o.diameter_ratio : 1.0;
            p.species[i] = large ? 1 : 0;
        }
    }
    double covered = 0.0;
    for (double d : p.diameter) covered += d * d * std::numbers::pi / 4.0;
    const double l = std::sqrt(covered / phi);
    p.box.edges = {l, l};
    p.box.periodic = true;
    p.position.resize(2 * n);
    for (double& x : p.position) x = l * uni(rng);
    p.mass.assign(n, 1.0);
    p.fixed.assign(n, 0);
    p.rattler.assign(n, 0);
    p.parameters.alpha = o.alpha;
    p.parameters.seed = o.seed;
    p.parameters.diameter_ratio = o.diameter_ratio;
    return p;
}

PairLaw validated_law(const JammingOptions& o) {
    JAMVIB_VERIFY(o.n >= 4, "pack: N must be at least 4, got " + std::to_string(o.n));
    JAMVIB_VERIFY(o.n <= 50'000'000, "pack: N must be at most 5e7, got " + std::to_string(o.n));
    JAMVIB_VERIFY(o.pilot_n >= 4, "pack: the pilot packing needs at least 4 disks, got " + std::to_string(o.pilot_n));
    JAMVIB_VERIFY(std::isfinite(o.diameter_ratio) && o.diameter_ratio >= 1.0 && o.diameter_ratio <= 10.0,
                  "pack: --ratio must be in [1, 10], got " + format_number(o.diameter_ratio));
    JAMVIB_VERIFY(o.large_fraction >= 0.0 && o.large_fraction <= 1.0, "pack: large fraction must be in [0, 1]");
    JAMVIB_VERIFY(o.polydispersity >= 0.0 && o.polydispersity <= 1.0, "pack: polydispersity must be in [0, 1]");
    JAMVIB_VERIFY(std::isfinite(o.initial_phi) && o.initial_phi >= 0.1 && o.initial_phi < 0.99,
                  "pack: initial phi must be in [0.1, 0.99), got " + format_number(o.initial_phi));
    JAMVIB_VERIFY(
        std::isfinite(o.delta_phi_tolerance) && o.delta_phi_tolerance > 0.0,
        "pack: the delta_phi tolerance must be a positive number, got " + format_number(o.delta_phi_tolerance));
    JAMVIB_VERIFY(
        std::isfinite(o.delta_phi_acceptance) && o.delta_phi_acceptance > 0.0,
        "pack: the delta_phi acceptance must be a positive number, got " + format_number(o.delta_phi_acceptance));
    const PairLaw law{o.alpha, Sides::single, 1.0};
    law.validate();
    return law;
}

void set_phi(Packing& p, double phi) { p.scale(std::sqrt(p.packing_fraction() / phi)); }

double linearized_pressure(const Packing& p, const PairLaw& law) {
    const double pressure = summarize(p, law).pressure;
    return pressure > 0 ? std::pow(pressure, 1.0 / law.alpha) : 0.0;
}

// Every state but the last is intermediate: Newton stops at the first step that does not
// halve a residual at the rounding floor (each further step only picks another rounding),
// nor does the search over the roundings at the floor run. The final polish (\p last)
// searches the floor.
MinimizeResult Protocol::run(Packing& p, MinimizeOptions mo, bool last) {
    if (!last) {
        mo.floor_attempts = 1;
        mo.rounding_search_moves = 0;
    }
    // Large packings hand over to Newton from FIRE at 1e-6 instead of the minimizer's 1e-4:
    // at 1e-4 some region of a large packing is still rearranging, its Hessian is not
    // positive definite and the shifted Newton steps make no progress before FIRE takes over
    // again; the quench reaches the same minimum (docs/design.md, "The jamming protocol's
    // large-N route", `jamvib-bench-pack --case 100000:1e-2:1:3`).
    if (o.n >= large_core_n) mo.newton_handover = std::min(mo.newton_handover, large_core_handover);
    const auto start = std::chrono::steady_clock::now();
    const MinimizeResult r = minimize(p, law, mo);
    JAMVIB_LOG_DEBUG("jamming", "  minimize: fire %zu newton %zu in %.2f s", r.fire_steps, r.newton_steps,
                     std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    ++rep.minimizations;
    rep.fire_steps += r.fire_steps;
    rep.newton_steps += r.newton_steps;
    return r;
}

void Protocol::say(const std::string& what, double fraction) const {
    if (o.progress) o.progress(what, fraction);
}

// Jammed: a rigid core (positive definite Hessian), balanced to 1e-9 of ⟨|F|⟩ or to within
// 100× the rounding floor (near onset ⟨|F|⟩ ∝ Δφ^α is so small that 1e-9 of it lies below
// what double positions resolve). Newton converges quadratically, so a balanced state is at
// the floor in practice.
bool Protocol::is_jammed(const Packing& q, const MinimizeResult& m) const {
    if (m.unjammed || !m.rigid || q.mobile_nonrattler_count() == 0 || !(m.relative_residual > 0))
        return !m.unjammed && m.rigid && m.relative_residual == 0 && q.mobile_nonrattler_count() > 0;
    const double mean_force = m.max_force / m.relative_residual;
    return m.max_force <= std::max(1e-9 * mean_force, 100.0 * detail::rounding_floor(q, law));
}

// One decompression (or compression) step of the continuation: the state is scaled affinely
// to phi_target and relaxed by Newton alone (it starts next to its minimum). Returns
// g = p^(1/α) if it is jammed there (balanced, rigid core, positive pressure), else 0 (the
// step crossed the branch's onset or was too long for Newton).
double Protocol::step_to(Packing& q, double phi_target, bool allow_fire, std::size_t fire_budget) {
    const Packing start = q;
    predict(q, phi_target);
    return correct(q, start, phi_target, allow_fire, fire_budget);
}

// Predictor of a move to phi_target: the equilibrium of the state's own contact network at
// the new φ (the double-sided law on that network: contacts that the affine scaling opened
// still pull, so Newton follows the branch smoothly). Returns whether Newton balanced the
// network; q holds its last iterate either way.
bool Protocol::predict(Packing& q, double phi_target) {
    set_phi(q, phi_target);
    PairLaw network_law = law;
    network_law.sides = Sides::double_sided;
    const detail::CoreNewtonResult nr =
        detail::newton_core(q, network_law, o.minimize.relative_force_tolerance, detail::rounding_floor(q, law),
                            o.minimize.max_newton_steps);
    rep.newton_steps += nr.iterations;
    return nr.converged;
}

// Corrector after predict(): single-sided Newton lets the contacts left in tension open.
// Where the caller allows it (probes, compressions), a state Newton cannot balance is
// minimized again from \p start (scaled to phi_target) by FIRE + Newton. Returns g as
// step_to().
double Protocol::correct(Packing& q, const Packing& start, double phi_target, bool allow_fire,
                         std::size_t fire_budget) {
    MinimizeOptions mo = o.minimize;
    mo.newton_only = true;
    MinimizeResult r = run(q, mo);
    auto jammed = [&](const MinimizeResult& m) { return is_jammed(q, m); };
    bool ok = jammed(r);
    bool fire_used = false;
    if (!ok && allow_fire) {
        q = start;
        set_phi(q, phi_target);
        MinimizeOptions full = o.minimize;
        full.newton_handover = 1e-2;
        full.max_fire_steps = fire_budget;  // to the basin only: Newton does the rest
        full.unjammed_energy_per_particle =
            1e-6 * std::pow(std::abs(start.packing_fraction() - phi_target), law.alpha + 1.0);
        r = run(q, full);
        ok = jammed(r);
        fire_used = true;
    }
    const double g = ok ? linearized_pressure(q, law) : 0.0;
    JAMVIB_LOG_DEBUG("jamming", "  step to %.15f: jammed %d g %.6e newton %zu fire %zu res %.2e%s", phi_target, int(ok),
                     g, r.newton_steps, r.fire_steps, r.relative_residual, fire_used ? " (FIRE)" : "");
    return g;
}

// φ − φ_J of state a by the tangent of g = p^(1/α) on its own contact network: by linear
// response (detail::network_pressure_slope: the core relaxed under an affine compression,
// one factorization of its Hessian, far cheaper than the Newton steps of the differences
// below: docs/design.md, "Newton, tangent and rounding search"). Where the core Hessian does
// not factorize, by differences: the same network (double-sided law on a's contacts, so none
// opens) equilibrated at φ ± h, h = 1 % of the distance by a typical slope, and the centred
// difference (on one network g is smooth but, for α ≠ 1, not linear, so a one-sided
// difference over 1 % is not accurate enough). Where the network buckles under the
// compression to φ + h (Newton slides down a negative curvature of the stressed Hessian),
// the decompressed side alone gives the slope to the same order,
// (3 g(φ) − 4 g(φ − h) + g(φ − 2h)) / 2h. Linear response, no rearrangement. Returns 0 where
// the network cannot be balanced (or has no pressure).
double Protocol::tangent_distance(const Packing& a) const {
    const double g_a = linearized_pressure(a, law);
    if (!(g_a > 0.0)) return 0.0;
    PairLaw network_law = law;
    network_law.sides = Sides::double_sided;
    // The tangent itself, by linear response: g/g' = α P / (dP/dφ).
    const double response = detail::network_pressure_slope(a, network_law);
    if (std::isfinite(response) && response > 0.0) return law.alpha * std::pow(g_a, law.alpha) / response;
    // Not rigid by the factorization (a floppy mode at the floor's level): differences.
    const double h = 1e-2 * g_a / typical_slope;
    // g on a's network balanced at φ_a + dphi, or NaN where Newton cannot balance it.
    auto g_at = [&](double dphi) {
        Packing b = a;
        set_phi(b, a.packing_fraction() + dphi);
        const detail::CoreNewtonResult nr =
            detail::newton_core(b, network_law, o.minimize.relative_force_tolerance, detail::rounding_floor(b, law),
                                o.minimize.max_newton_steps);
        rep.newton_steps += nr.iterations;
        if (!nr.converged) return std::numeric_limits<double>::quiet_NaN();
        const double p_b = summarize(b, network_law).pressure;
        return p_b > 0.0 ? std::pow(p_b, 1.0 / law.alpha) : 0.0;
    };
    const double g_below = g_at(-h);
    if (std::isnan(g_below)) return 0.0;
    const double g_above = g_at(h);
    double slope = 0.0;
    if (!std::isnan(g_above)) {
        slope = (g_above - g_below) / (2.0 * h);
    } else {
        const double g_below2 = g_at(-2.0 * h);
        if (std::isnan(g_below2)) return 0.0;
        slope = (3.0 * g_a - 4.0 * g_below + g_below2) / (2.0 * h);
        JAMVIB_LOG_DEBUG("jamming", "tangent: compressed side buckled, one-sided slope %.6e", slope);
    }
    return slope > 0.0 ? g_a / slope : 0.0;
}

// The end of both protocols: the final polish (the best rounding Newton finds at the floor),
// the packing's parameters, and the report (seconds since \p start).
void Protocol::finish(Packing& p, double phi_j, double delta_phi, std::chrono::steady_clock::time_point start,
                      JammingReport* report) {
    MinimizeOptions polish = o.minimize;
    polish.newton_only = true;
    run(p, polish, true);
    p.parameters.phi_j = phi_j;
    p.parameters.delta_phi = delta_phi;
    p.parameters.alpha = o.alpha;
    p.parameters.sides = Sides::single;
    p.parameters.seed = o.seed;
    p.parameters.diameter_ratio = o.diameter_ratio;
    p.wrap_positions();
    say("done", 1.0);
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (report) *report = rep;
}

}  // namespace jamvib::detail
