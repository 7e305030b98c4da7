#include "jamvib/jamming.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"

namespace jamvib {

namespace {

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

void set_phi(Packing& p, double phi) { p.scale(std::sqrt(p.packing_fraction() / phi)); }

// p^(1/α): linear in φ − φ_J on one contact network near onset.
double linearized_pressure(const Packing& p, const PairLaw& law) {
    const double pressure = summarize(p, law).pressure;
    return pressure > 0 ? std::pow(pressure, 1.0 / law.alpha) : 0.0;
}

}  // namespace

Packing make_jammed_packing(const JammingOptions& o, JammingReport* report) {
    const auto start = std::chrono::steady_clock::now();
    JAMVIB_VERIFY(o.n >= 4, "pack: N must be at least 4, got " + std::to_string(o.n));
    JAMVIB_VERIFY(o.n <= 50'000'000, "pack: N must be at most 5e7, got " + std::to_string(o.n));
    JAMVIB_VERIFY(std::isfinite(o.delta_phi) && o.delta_phi >= 1e-10 && o.delta_phi <= 0.2,
                  "pack: --delta-phi must be in [1e-10, 0.2], got " + std::to_string(o.delta_phi));
    JAMVIB_VERIFY(std::isfinite(o.diameter_ratio) && o.diameter_ratio >= 1.0 && o.diameter_ratio <= 10.0,
                  "pack: --ratio must be in [1, 10], got " + std::to_string(o.diameter_ratio));
    JAMVIB_VERIFY(o.large_fraction >= 0.0 && o.large_fraction <= 1.0, "pack: large fraction must be in [0, 1]");
    JAMVIB_VERIFY(o.polydispersity >= 0.0 && o.polydispersity <= 1.0, "pack: polydispersity must be in [0, 1]");
    const PairLaw law{o.alpha, Sides::single, 1.0};
    law.validate();

    JammingReport rep;
    auto run = [&](Packing& p, const MinimizeOptions& mo) {
        const MinimizeResult r = minimize(p, law, mo);
        ++rep.minimizations;
        rep.fire_steps += r.fire_steps;
        rep.newton_steps += r.newton_steps;
        return r;
    };
    auto say = [&](const std::string& what, double fraction) {
        if (o.progress) o.progress(what, fraction);
    };

    // Stage 1: compress from a random, dilute state in steps of 0.01 until jammed.
    double phi = 0.80;
    Packing p = random_packing(o, phi);
    MinimizeOptions coarse = o.minimize;
    coarse.use_newton = false;
    coarse.relative_force_tolerance = 1e-5;
    coarse.unjammed_energy_per_particle = 1e-22;
    double phi_unjammed = 0.0;
    for (int step = 0;; ++step) {
        JAMVIB_VERIFY(step < 200, "pack: no jammed state found below phi = 0.99 (N = " + std::to_string(o.n) + ")");
        say("compressing, phi = " + std::to_string(phi), 0.1);
        const MinimizeResult r = run(p, coarse);
        if (!r.unjammed && r.energy > 1e-22 * double(o.n)) break;
        phi_unjammed = phi;
        phi = std::min(phi + 0.01, 0.99);
        set_phi(p, phi);
    }

    // Stage 2: decompress toward φ_J + Δφ. On one branch g = p^(1/α) ≈ s (φ − φ_J), so a
    // secant through the last two jammed states locates φ_J; the distance to onset is cut by
    // at most 20× per step so that the network can follow, and unjammed states bracket φ_J.
    MinimizeOptions fine = o.minimize;
    Packing jammed = p;
    run(jammed, fine);  // polish the first jammed state
    double phi_a = jammed.packing_fraction(), g_a = linearized_pressure(jammed, law);
    double phi_b = 0.0, g_b = 0.0;
    bool have_b = false;
    double phi_lo = phi_unjammed;
    double phi_j_est = 0.5 * (phi_lo + phi_a);
    double measured = phi_a - phi_j_est;
    for (int iteration = 0;; ++iteration) {
        if (iteration >= 200)
            numerical_error("pack: jamming protocol did not converge to delta_phi = " + std::to_string(o.delta_phi)
                            + " (seed " + std::to_string(o.seed) + ")");
        if (have_b && phi_a != phi_b && g_a != g_b) {
            const double s = (g_a - g_b) / (phi_a - phi_b);
            if (s > 0) phi_j_est = std::max(phi_lo, phi_a - g_a / s);
        }
        measured = phi_a - phi_j_est;
        if (have_b && std::abs(measured / o.delta_phi - 1.0) < o.delta_phi_tolerance) break;
        const double distance = phi_a - phi_j_est;
        double target = phi_j_est + std::max(o.delta_phi, distance / 20.0);
        if (target <= phi_lo) target = 0.5 * (phi_lo + phi_a);
        if (have_b && std::abs(target - phi_a) < 1e-15) target = phi_a * (1 - 1e-14);  // force a distinct point
        say("decompressing, phi - phi_J ~ " + std::to_string(std::max(distance, 0.0)),
            0.2 + 0.8 * std::clamp(std::log(0.02 / std::max(distance, o.delta_phi)) / std::log(0.02 / o.delta_phi), 0.0, 1.0));
        Packing trial = jammed;
        set_phi(trial, target);
        MinimizeOptions mo = fine;
        const double d = std::max(target - phi_lo, o.delta_phi);
        mo.unjammed_energy_per_particle = 1e-8 * std::pow(std::min(d, target - phi_j_est > 0 ? target - phi_j_est : d),
                                                          law.alpha + 1.0);
        const MinimizeResult r = run(trial, mo);
        const double g = r.unjammed ? 0.0 : linearized_pressure(trial, law);
        if (r.unjammed || g <= 0.0 || trial.mobile_nonrattler_count() == 0) {
            phi_lo = target;
            phi_j_est = std::max(phi_j_est, phi_lo);
            continue;
        }
        phi_b = phi_a;
        g_b = g_a;
        have_b = true;
        phi_a = target;
        g_a = g;
        jammed = std::move(trial);
    }
    jammed.parameters.phi_j = phi_j_est;
    jammed.parameters.delta_phi = measured;
    jammed.parameters.alpha = o.alpha;
    jammed.parameters.sides = Sides::single;
    jammed.parameters.seed = o.seed;
    jammed.parameters.diameter_ratio = o.diameter_ratio;
    say("done", 1.0);
    rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (report) *report = rep;
    return jammed;
}

bool same_network(const Packing& a, const Packing& b) {
    if (a.size() != b.size() || a.rattler != b.rattler) return false;
    auto core = [](const Packing& p) {
        std::vector<Contact> c;
        for (const Contact& k : p.contacts)
            if (!p.rattler[k[0]] && !p.rattler[k[1]]) c.push_back({std::min(k[0], k[1]), std::max(k[0], k[1])});
        std::sort(c.begin(), c.end());
        return c;
    };
    return core(a) == core(b);
}

Packing reminimize_with_law(const Packing& packing, const PairLaw& law, bool* network_identical,
                            const MinimizeOptions& options) {
    Packing out = packing;
    out.validate("reminimize");
    out.position_low.clear();
    minimize(out, law, options);
    out.parameters.alpha = law.alpha;
    if (network_identical) *network_identical = same_network(packing, out);
    return out;
}

}  // namespace jamvib
