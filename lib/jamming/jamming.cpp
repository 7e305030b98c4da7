#include "jamvib/jamming.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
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

namespace {

struct Protocol {
    const JammingOptions& o;
    PairLaw law;
    JammingReport& rep;

    MinimizeResult run(Packing& p, const MinimizeOptions& mo) {
        const MinimizeResult r = minimize(p, law, mo);
        ++rep.minimizations;
        rep.fire_steps += r.fire_steps;
        rep.newton_steps += r.newton_steps;
        return r;
    }
    void say(const std::string& what, double fraction) const {
        if (o.progress) o.progress(what, fraction);
    }
    static bool debug() { return std::getenv("JAMVIB_DEBUG_JAMMING") != nullptr; }

    // Minimizes q at φ = phi_target; returns g = p^(1/α), or 0 if the state is unjammed
    // (its energy per particle fell below 1e-6 d^(α+1), ~1e-5 of a state d above onset).
    double relax(Packing& q, double phi_target, double floor_distance) {
        set_phi(q, phi_target);
        MinimizeOptions mo = o.minimize;
        mo.newton_handover = 1e-1;  // the state starts next to its minimum: Newton early
        mo.unjammed_energy_per_particle = 1e-6 * std::pow(std::max(floor_distance, 1e-12), law.alpha + 1.0);
        // Jammed means force balance reached with positive energy. A state that neither
        // balances nor relaxes to zero within the step budget slides along floppy modes:
        // it is not (yet) jammed and is treated as unjammed.
        mo.max_fire_steps = 50000;
        const MinimizeResult r = run(q, mo);
        // (balanced to 1e-6 of ⟨|F|⟩ is enough to tell; Newton may stall above the floor
        // next to a contact that is about to open, and the final state is polished again)
        const bool jammed = !r.unjammed && (r.converged || r.relative_residual < 1e-6) && q.mobile_nonrattler_count() > 0;
        const double g = jammed ? linearized_pressure(q, law) : 0.0;
        if (debug())
            std::fprintf(stderr, "  relax to %.12f: unjammed %d energy %.3e g %.3e fire %zu newton %zu res %.2e\n",
                         phi_target, int(r.unjammed), r.energy, g, r.fire_steps, r.newton_steps, r.relative_residual);
        return g;
    }

    // Stage 1 (Gao, Blawzdziewicz & O'Hern 2006): compress while unjammed and decompress
    // while jammed, from the current state each time, halving the step at every change of
    // direction, until a jammed state lies within a step of max(Δφ/4, 1e-9) of its own
    // onset. "Jammed": the minimized energy per particle exceeds 1e-4 step^(α+1), about
    // 1e-3 of the energy a distance `step` above onset (V/N ≈ 0.15 d^(α+1)).
    // Returns the jammed state; phi_lo receives the last unjammed φ.
    Packing bracket(Packing p, double phi, double step, double& phi_lo) {
        const double final_step = std::max(0.25 * o.delta_phi, 1e-9);
        bool crossed = false, last_jammed = false;
        Packing last_jammed_state;
        for (int iteration = 0;; ++iteration) {
            JAMVIB_VERIFY(iteration < 400 && phi < 0.99,
                          "pack: no jammed state found below phi = 0.99 (N = " + std::to_string(o.n) + ")");
            set_phi(p, phi);
            MinimizeOptions coarse = o.minimize;
            // FIRE to the basin, Newton to 1e-6: near onset (soft Hertz contacts) FIRE alone
            // would need millions of steps to classify a state as jammed.
            coarse.relative_force_tolerance = 1e-6;
            coarse.newton_handover = 1e-3;
            // The bracket only tells jammed from unjammed by the energy: a state that has not
            // relaxed below the floor within the budget is taken as jammed; stage 2 checks
            // force balance and bisects further where that was wrong.
            coarse.max_fire_steps = 200000;
            coarse.unjammed_energy_per_particle = 1e-4 * std::pow(step, law.alpha + 1.0);
            const MinimizeResult r = run(p, coarse);
            const bool jammed_now = !r.unjammed && r.energy > coarse.unjammed_energy_per_particle * double(o.n);
            if (debug())
                std::fprintf(stderr, "bracket %d phi %.12f step %.3e jammed %d fire %zu energy %.3e\n", iteration, phi, step,
                             int(jammed_now), r.fire_steps, r.energy);
            say("bracketing onset, phi = " + std::to_string(phi),
                0.5 * std::clamp(std::log(1e-2 / step) / std::log(1e-2 / final_step), 0.0, 1.0));
            if (jammed_now) {
                last_jammed_state = p;
                if (crossed && step <= final_step) return last_jammed_state;
            } else {
                phi_lo = phi;
            }
            if (iteration > 0 && jammed_now != last_jammed) {
                crossed = true;
                step *= 0.5;
            }
            last_jammed = jammed_now;
            phi = jammed_now ? phi - step : phi + step;
        }
    }

    // Stage 2: on one contact network g = p^(1/α) ≈ s (φ − φ_J). Each iteration probes the
    // jammed state A at φ_a − h (h = half the distance to onset known so far): an unjammed
    // probe tightens the bracket; a jammed one gives the secant slope s and the branch's
    // onset φ_J ≈ φ_a − g_a/s. The next state moves toward φ_J + Δφ, compressing by at most
    // 4× the distance to onset per step so that the network follows. It stops when a probe
    // at h ≤ Δφ confirms |Δφ_measured/Δφ − 1| below the tolerance. Returns false (with the
    // state it reached in `a`) if a compression lost the network, so stage 1 can restart.
    bool refine(Packing& a, double phi_lo, double& phi_j_out, double& measured_out) {
        run(a, o.minimize);  // polish
        double phi_a = a.packing_fraction(), g_a = linearized_pressure(a, law);
        double distance = std::max(phi_a - phi_lo, 1e-12);  // upper bound on φ_a − φ_J
        for (int iteration = 0; iteration < 200; ++iteration) {
            say("refining onset, phi - phi_J < " + std::to_string(distance),
                0.5 + 0.5 * std::clamp(std::log(0.02 / std::max(distance, o.delta_phi)) / std::log(0.02 / o.delta_phi), 0.0, 1.0));
            const double h = 0.5 * distance;
            Packing probe = a;
            const double phi_b = phi_a - h;
            const double g_b = relax(probe, phi_b, 0.5 * h);
            if (g_b <= 0.0) {
                phi_lo = std::max(phi_lo, phi_b);
                distance = phi_a - phi_lo;
                continue;
            }
            const double slope = (g_a - g_b) / h;
            if (debug())
                std::fprintf(stderr, "it %d phi_a %.12f g_a %.4e phi_b %.12f g_b %.4e slope %.4e lo %.12f\n", iteration,
                             phi_a, g_a, phi_b, g_b, slope, phi_lo);
            if (!(slope > 0.0)) {  // the probe left A's branch: continue from the probe
                a = std::move(probe);
                phi_a = phi_b;
                g_a = g_b;
                distance = std::max(phi_a - phi_lo, 1e-12);
                continue;
            }
            const double phi_j = phi_a - g_a / slope;  // the branch's own onset
            const double measured = phi_a - phi_j;
            if (h <= o.delta_phi * (1 + 1e-9) && std::abs(measured / o.delta_phi - 1.0) < o.delta_phi_tolerance) {
                run(a, o.minimize);  // final polish at fixed φ
                phi_j_out = phi_j;
                measured_out = measured;
                return true;
            }
            const double below = std::max(phi_b - phi_j, 1e-10);
            const double target = phi_j + std::min(std::max(o.delta_phi, below / 20.0), 4.0 * below);
            Packing next = probe;
            const double g_t = relax(next, target, 0.5 * (target - phi_j));
            if (g_t <= 0.0) {
                if (target > phi_b) {  // compression lost the network: back to stage 1
                    a = std::move(next);
                    return false;
                }
                phi_lo = std::max(phi_lo, target);
                a = std::move(probe);
                phi_a = phi_b;
                g_a = g_b;
                distance = std::max(phi_a - phi_lo, 1e-12);
                continue;
            }
            a = std::move(next);
            phi_a = target;
            g_a = g_t;
            distance = std::max(std::min(phi_a - phi_lo, std::max(phi_a - phi_j, 0.0) * 1.0000001), 1e-12);
        }
        numerical_error("pack: jamming protocol did not converge to delta_phi = " + std::to_string(o.delta_phi)
                        + " (seed " + std::to_string(o.seed) + ")");
    }
};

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
    Protocol protocol{o, law, rep};

    double phi = 0.80, step = 1e-2;
    Packing state = random_packing(o, phi);
    for (int restart = 0; restart < 16; ++restart) {
        double phi_lo = 0.0;
        Packing jammed = protocol.bracket(std::move(state), phi, step, phi_lo);
        double phi_j = 0, measured = 0;
        if (protocol.refine(jammed, phi_lo, phi_j, measured)) {
            jammed.parameters.phi_j = phi_j;
            jammed.parameters.delta_phi = measured;
            jammed.parameters.alpha = o.alpha;
            jammed.parameters.sides = Sides::single;
            jammed.parameters.seed = o.seed;
            jammed.parameters.diameter_ratio = o.diameter_ratio;
            protocol.say("done", 1.0);
            rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
            if (report) *report = rep;
            return jammed;
        }
        // Restart the bracketing from the state the failed compression reached.
        state = std::move(jammed);
        phi = state.packing_fraction();
        // The state the compression reached is unjammed with its onset above: bracket it
        // again with steps small enough not to overshoot into a new rearrangement.
        step = std::max(0.25 * o.delta_phi, 1e-4);
    }
    numerical_error("pack: jamming protocol did not converge to delta_phi = " + std::to_string(o.delta_phi)
                    + " (seed " + std::to_string(o.seed) + ")");
}

Packing quenched_packing(const JammingOptions& o, double phi, const MinimizeOptions& mo) {
    JAMVIB_VERIFY(o.n >= 2, "quench: N must be at least 2, got " + std::to_string(o.n));
    JAMVIB_VERIFY(std::isfinite(phi) && phi > 0.0 && phi < 1.0, "quench: phi must be in (0, 1), got " + std::to_string(phi));
    Packing p = random_packing(o, phi);
    minimize(p, PairLaw{o.alpha, Sides::single, 1.0}, mo);
    return p;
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
