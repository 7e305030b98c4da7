#include "jamvib/jamming.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "core/logging.hpp"
#include "minimize/newton.hpp"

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

// The options both protocols share, validated; returns their single-sided law.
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
    const PairLaw law{o.alpha, Sides::single, 1.0};
    law.validate();
    return law;
}

void set_phi(Packing& p, double phi) { p.scale(std::sqrt(p.packing_fraction() / phi)); }

// p^(1/α): linear in φ − φ_J on one contact network near onset.
double linearized_pressure(const Packing& p, const PairLaw& law) {
    const double pressure = summarize(p, law).pressure;
    return pressure > 0 ? std::pow(pressure, 1.0 / law.alpha) : 0.0;
}

}  // namespace

namespace {

/// From this many disks on, the protocol's minimizations hand over from FIRE to Newton at
/// large_core_handover (Protocol::run says why).
constexpr std::size_t large_core_n = 50000;
constexpr double large_core_handover = 1e-6;
/// FIRE steps of the aimed start's partial quench at initial_phi (Protocol::aimed_start).
constexpr std::size_t partial_quench_steps = 8192;
/// The aimed start runs only for Δφ at least this fraction of the pilot's distance at the quench.
constexpr double aimed_start_fraction = 0.25;

struct Protocol {
    const JammingOptions& o;
    PairLaw law;
    JammingReport& rep;
    std::uint64_t kicks_ = 0;  ///< random kicks so far (keys the next kick's stream)
    int returns_in_a_row_ = 0;  ///< consecutive rearrangements back into the network they left

    // Every state but the last is intermediate: Newton stops at the first step that does
    // not halve a residual at the rounding floor (each further step only picks another
    // rounding; measured at N = 1e4, Δφ = 1e-3: 8 attempts in each of two rounds were ~1/3
    // of the run's 0.2 s Newton steps), nor does the search over the roundings at the floor
    // run. The final polish (\p last) searches the floor.
    MinimizeResult run(Packing& p, MinimizeOptions mo, bool last = false) {
        if (!last) {
            mo.floor_attempts = 1;
            mo.rounding_search_moves = 0;
        }
        // Large packings hand over to Newton from FIRE at 1e-6 instead of the minimizer's 1e-4:
        // at 1e-4 some region of a large packing is still rearranging, its Hessian is not
        // positive definite and the shifted Newton steps make no progress before FIRE takes
        // over again (N = 1e6: four shifted steps of 20–60 s, then 30 760 more FIRE steps).
        // Measured on the N = 1e5, Δφ = 1e-2 protocol, seeds 1/2/3 (one thread each, two at a
        // time): 382/>660/397 s at 1e-4 (seed 2 stopped after 660 s and five tangent moves,
        // |Δφ/Δφ* − 1| still 2e-3) against 319/257/307 s at 1e-6; the quench reached the same
        // minimum (φ_J equal to 15 digits for seed 1).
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
    void say(const std::string& what, double fraction) const {
        if (o.progress) o.progress(what, fraction);
    }
    /// A typical slope dg/dφ of g = p^(1/α) (measured 0.26–0.40 for N = 32…1e4, both laws).
    static constexpr double typical_slope = 0.3;

    // Jammed: a rigid core (positive definite Hessian), balanced to 1e-9 of ⟨|F|⟩ or to
    // within 100× the rounding floor (near onset ⟨|F|⟩ ∝ Δφ^α is so small that 1e-9 of it
    // lies below what double positions resolve). Newton converges quadratically, so a
    // balanced state is at the floor in practice.
    bool is_jammed(const Packing& q, const MinimizeResult& m) const {
        if (m.unjammed || !m.rigid || q.mobile_nonrattler_count() == 0 || !(m.relative_residual > 0)) return !m.unjammed && m.rigid && m.relative_residual == 0 && q.mobile_nonrattler_count() > 0;
        const double mean_force = m.max_force / m.relative_residual;
        return m.max_force <= std::max(1e-9 * mean_force, 100.0 * detail::rounding_floor(q, law));
    }

    // Stage 1: random positions at φ = initial_phi, minimized (FIRE to the basin, Newton to
    // the floor); while the state relaxes to zero energy (unjammed) or has no rigid core,
    // compress by 0.01 from the current state and minimize again. Returns the first jammed
    // state; phi_lo receives the last unjammed φ (or NaN if the first state was jammed).
    Packing first_jammed(double& phi_lo) {
        double phi = o.initial_phi;
        Packing p = random_packing(o, phi);
        phi_lo = std::numeric_limits<double>::quiet_NaN();
        double handover = o.minimize.newton_handover;
        for (int attempt = 0, retries = 0;; ++attempt) {
            if (phi >= 0.99)
                numerical_error("pack: no jammed state found below phi = 0.99 (N = " + std::to_string(o.n) + ")");
            set_phi(p, phi);
            MinimizeOptions mo = o.minimize;
            // Energy per particle of a state 1e-4 above onset is ~1e-9 (linear law): below
            // 1e-14 the state is relaxing to zero, i.e. unjammed.
            mo.unjammed_energy_per_particle = 1e-14;
            mo.newton_handover = handover;
            const MinimizeResult r = run(p, mo);
            const bool jammed = is_jammed(p, r);
            JAMVIB_LOG_DEBUG("jamming", "compress phi %.6f jammed %d fire %zu newton %zu energy (total) %.3e residual %.3e rigid %d",
                             phi, int(jammed), r.fire_steps, r.newton_steps, r.energy, r.relative_residual, int(r.rigid));
            say("compressing, phi = " + format_number(phi), 0.1);
            if (jammed) return p;
            // Well above zero energy (1e-10 per disk is ~1e-5 above onset) but not balanced:
            // Newton stopped while the state was still rearranging (an N = 1e6 quench at
            // φ = 0.86 ended so at E/N = 6.5e-5, and compressing meant a second full quench).
            // Minimize again where it stands, FIRE first to 1/100 of the residual it reached
            // (the large-N route only: small packings keep Gao et al.'s compression).
            if (o.n >= o.large_n && !r.unjammed && r.energy > 1e-10 * double(o.n) && retries < 2) {
                ++retries;
                handover = std::max(o.minimize.relative_force_tolerance, std::min(1e-2 * r.relative_residual, handover));
                continue;
            }
            retries = 0;
            handover = o.minimize.newton_handover;
            phi_lo = phi;
            phi += 0.01;
        }
    }

    // What a pilot packing tells the aimed start: the tangent's slope dg/dφ of g = p^(1/α) at
    // the quench, and κ, how far the tangent's onset moves per unit of φ when the state is
    // moved to φ_J + Δφ by a full minimization (the branch's curvature over the move).
    struct PilotAim {
        double slope = 0.0;
        double kappa = 0.0;
    };

    // A pilot packing of o.pilot_n disks with the same options (its own random state), quenched
    // at initial_phi to the floor, its tangent taken, moved once to φ_J + Δφ by a full
    // minimization and its tangent taken again. Both numbers are intensive: at N = 1e5 (seeds
    // 1–3) the quench's own slope was 0.3460 / 0.3471 / 0.3467 against the pilots' 0.3478 /
    // 0.3475 / 0.3467. Returns false where the pilot is not jammed at either φ, or where Δφ
    // is within 10 % of the pilot's distance or below aimed_start_fraction of it.
    bool pilot(PilotAim& aim) {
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
        // (energy per particle below 1e-14: relaxing to zero, i.e. unjammed, as first_jammed)
        MinimizeOptions mo = po.minimize;
        mo.unjammed_energy_per_particle = 1e-14;
        Packing q = random_packing(po, po.initial_phi);
        MinimizeResult r = pp.run(q, mo);
        const double d0 = pp.is_jammed(q, r) ? pp.tangent_distance(q) : 0.0;
        if (!(d0 > 0.0)) {
            count();
            return false;
        }
        aim.slope = linearized_pressure(q, law) / d0;
        // A target too near the quench's distance for κ to be measured, or nearer onset than
        // the aim can safely reach (see aimed_start): the caller keeps the quench route.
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

    // The start of the large-N route (N ≥ aimed_start_n and large_n): instead of a quench at
    // initial_phi to the floor (most of whose FIRE steps are its slow tail: at N = 1e6 E/N is
    // within 4 % of its end after 8192 of 123 136 steps) followed by a full minimization at
    // the tangent's φ_J + Δφ, the quench stops after partial_quench_steps FIRE steps and its
    // pressure, with the pilot's slope, estimates φ − φ_J; the state is moved to
    // φ = initial_phi − (distance − Δφ) / (1 − κ) (the tangent's onset moves by κ per unit of
    // φ along the move, as the pilot's did) and minimized fully there; tangent_route() then
    // corrects the rest. Measured on the whole protocol at N = 1e5, Δφ = 1e-2, seeds 1/2/3
    // (two FIRE threads, quiet): 108 / 108 / 152 s against 120 / 177 / 168 s by the quench
    // route; the first aimed minimization lands 0.65 / 1.1 / 2.5 % from Δφ, the quench route's
    // first move 5.3 / 5.2 / 4.8 %. Returns false (nothing but the pilot spent, or the
    // partial quench too) where pilot() does, or the aimed state is not jammed: the caller
    // takes first_jammed(). (Δφ must be well above the aim's error, ~3 % of the distance
    // from onset at the quench, for the aimed state to be jammed: aimed_start_fraction.)
    bool aimed_start(Packing& p) {
        say("pilot packing, N = " + std::to_string(o.pilot_n), 0.05);
        PilotAim aim;
        if (!pilot(aim)) return false;
        say("quenching at phi = " + format_number(o.initial_phi), 0.1);
        p = random_packing(o, o.initial_phi);
        MinimizeOptions partial = o.minimize;
        partial.use_newton = false;
        partial.max_fire_steps = std::min(partial.max_fire_steps, partial_quench_steps);
        partial.relative_force_tolerance = std::max(partial.relative_force_tolerance, partial.newton_handover);
        partial.unjammed_energy_per_particle = 1e-14;  // (as first_jammed's quench)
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
        mo.unjammed_energy_per_particle = 1e-14;
        MinimizeResult m = run(p, mo);
        if (!is_jammed(p, m) && !m.unjammed) m = run(p, mo);  // (Newton gave up: FIRE settles it first)
        rep.aimed_start = is_jammed(p, m);
        return rep.aimed_start;
    }

    // One decompression (or compression) step of the continuation: the state is scaled
    // affinely to phi_target and relaxed by Newton alone (it starts next to its minimum).
    // Returns g = p^(1/α) if it is jammed there (balanced, rigid core, positive pressure),
    // else 0 (the step crossed the branch's onset or was too long for Newton).
    double step_to(Packing& q, double phi_target, bool allow_fire, std::size_t fire_budget = 20000) {
        const Packing start = q;
        predict(q, phi_target);
        return correct(q, start, phi_target, allow_fire, fire_budget);
    }

    // Predictor of a move to phi_target: the equilibrium of the state's own contact network
    // at the new φ (the double-sided law on that network: contacts that the affine scaling
    // opened still pull, so Newton follows the branch smoothly). Returns whether Newton
    // balanced the network; q holds its last iterate either way.
    bool predict(Packing& q, double phi_target) {
        set_phi(q, phi_target);
        PairLaw network_law = law;
        network_law.sides = Sides::double_sided;
        const detail::CoreNewtonResult nr = detail::newton_core(
            q, network_law, o.minimize.relative_force_tolerance, detail::rounding_floor(q, law), o.minimize.max_newton_steps);
        rep.newton_steps += nr.iterations;
        return nr.converged;
    }

    // Corrector after predict(): single-sided Newton lets the contacts left in tension open.
    // Where the caller allows it (probes, compressions), a state Newton cannot balance is
    // minimized again from \p start (scaled to phi_target) by FIRE + Newton. Returns g as
    // step_to().
    double correct(Packing& q, const Packing& start, double phi_target, bool allow_fire, std::size_t fire_budget) {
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
            full.unjammed_energy_per_particle = 1e-6 * std::pow(std::abs(start.packing_fraction() - phi_target), law.alpha + 1.0);
            r = run(q, full);
            ok = jammed(r);
            fire_used = true;
        }
        const double g = ok ? linearized_pressure(q, law) : 0.0;
        JAMVIB_LOG_DEBUG("jamming", "  step to %.15f: jammed %d g %.6e newton %zu fire %zu res %.2e%s", phi_target, int(ok),
                         g, r.newton_steps, r.fire_steps, r.relative_residual, fire_used ? " (FIRE)" : "");
        return g;
    }

    // Stage 3: along the branch to φ_J + Δφ, each step at most 8× farther from (or closer
    // to) onset, the ratio halved on failure.
    bool move_along(Packing& a, double phi_j, double phi_target) {
        double ratio = 8.0;
        const double want = phi_target - phi_j;
        for (int failures = 0, steps = 0; failures < 40 && steps < 200; ++steps) {
            const double phi_a = a.packing_fraction(), have = phi_a - phi_j;
            // (φ is set through the box edge: exact to a few ulp)
            if (std::abs(phi_a - phi_target) <= std::max(1e-3 * o.delta_phi_tolerance * want, 1e-15)) return true;
            const double next = phi_j + std::clamp(want, have / ratio, have * ratio);
            say("moving to phi_J + delta_phi", 0.95);
            Packing c = a;
            // A compression that Newton cannot follow (contacts close and the network
            // rearranges) is minimized fully, as the protocol's final compression would be.
            const std::size_t budget = next > phi_a ? o.minimize.max_fire_steps : 20000;
            if (step_to(c, next, failures >= 3, budget) > 0.0) {
                a = std::move(c);
                ratio = std::min(2.0 * ratio, 8.0);
            } else {
                ratio = 1.0 + 0.5 * (ratio - 1.0);
                if (++failures >= 6 && next > phi_a) {
                    // Short compressions keep failing (a rattler joins the core, or contacts
                    // close faster than Newton follows): place the packing at φ_J + Δφ in one
                    // compression and minimize fully, as the protocol of Gao et al. does.
                    Packing d = a;
                    set_phi(d, phi_target);
                    const MinimizeResult r = run(d, o.minimize);
                    JAMVIB_LOG_DEBUG("jamming", "  direct compression to %.15f: jammed %d fire %zu", phi_target,
                                     int(is_jammed(d, r)), r.fire_steps);
                    if (!is_jammed(d, r)) return false;
                    a = std::move(d);
                    return true;
                }
            }
        }
        return false;  // the branch ends (rearranges) before φ_J + Δφ
    }

    // A branch ended at the state a (\p distance from its onset by the secant): a full
    // minimization (FIRE + Newton) at phi_below lets it rearrange; while the result is
    // unjammed, it is compressed by steps that double from 1/8 of |φ_a − phi_below| and
    // minimized again. A first step all the way back to φ_a tended to land in a's own basin,
    // and the continuation then repeated the same rearrangement (N = 128, Δφ = 1e-5, seed
    // 127 cycled 50 times through one state). A jammed result with a's contact network is
    // still accepted twice in a row (the continuation often moves on from it: N = 32,
    // Δφ = 1e-7, seed 43, where no other jammed state lies near); the third such return in a
    // row is a cycle, and the state is kicked by a random displacement (keyed by seed and
    // kick) and minimized at phi_below again, at most twice per rearrangement.
    // Leaves a jammed, balanced state in a.
    void rearrange(Packing& a, double phi_below, double distance) {
        ++rep.rearrangements;
        const double phi_a = a.packing_fraction();
        const double first_step = std::max(0.125 * std::abs(phi_a - phi_below), 1e-12);
        double phi = phi_below, step = first_step;
        int kicked = 0;
        Packing q = a;
        for (int attempt = 0; attempt < 60; ++attempt) {
            set_phi(q, phi);
            MinimizeOptions mo = o.minimize;
            // Unjammed below 1e-6 of the energy per particle at the distance A had from onset
            // (~0.1 d^(α+1)): a rearranged jammed state lies well above that.
            mo.unjammed_energy_per_particle = 1e-6 * std::pow(std::max(distance, step), law.alpha + 1.0);
            // FIRE only into the new basin, then Newton (with FIRE fallbacks). Measured at
            // N = 1024, Δφ = 1e-6, seeds 1–3: handover at 1e-3 took 24/37/28 s against
            // 40/91/76 s at the minimizer's default 1e-4 (same number of rearrangements);
            // 1e-2 took 116 s for seed 1 (Newton from outside the basin: 50 rearrangements).
            mo.newton_handover = 1e-3;
            const MinimizeResult r = run(q, mo);
            const bool jammed = is_jammed(q, r);
            const bool returned = jammed && same_network(a, q);
            JAMVIB_LOG_DEBUG("jamming", "  rearrange at %.15f: jammed %d returned %d fire %zu newton %zu", phi,
                             int(jammed), int(returned), r.fire_steps, r.newton_steps);
            if (jammed) {
                if (!returned) returns_in_a_row_ = 0;
                if (!returned || ++returns_in_a_row_ < 3 || kicked >= 2) {
                    a = std::move(q);
                    return;
                }
                q = a;
                kick(q, 0.05, ++kicks_);
                ++kicked;
                ++rep.kicks;
                phi = phi_below;
                step = first_step;
                continue;
            }
            phi += step;
            step *= 2.0;
        }
        numerical_error("pack: no jammed state after a rearrangement (seed " + std::to_string(o.seed) + ")");
    }

    // Displaces every disk by a uniform random vector in the square ±amplitude·(small
    // diameter), from a stream keyed by the seed and the kick number (so a packing does not
    // depend on where it ran).
    void kick(Packing& q, double amplitude, std::uint64_t number) const {
        std::mt19937_64 rng(o.seed ^ (0x9e3779b97f4a7c15ULL * (number + 1)));
        std::uniform_real_distribution<double> uni(-amplitude, amplitude);
        const double small = *std::min_element(q.diameter.begin(), q.diameter.end());
        for (std::size_t i = 0; i < q.size(); ++i) {
            if (!q.fixed.empty() && q.fixed[i]) continue;
            q.position[2 * i] += small * uni(rng);
            q.position[2 * i + 1] += small * uni(rng);
        }
        q.position_low.clear();
        q.wrap_positions();
    }

    // φ − φ_J of state a by the tangent of g = p^(1/α) on its own contact network: by linear
    // response (detail::network_pressure_slope: the core relaxed under an affine compression,
    // one factorization of its Hessian; at N = 1e5 the differences below took 67 s of Newton
    // steps against 4 s). Where the core Hessian does not factorize, by differences: the
    // same network (double-sided law on a's contacts, so none opens) equilibrated at φ ± h,
    // h = 1 % of the distance by a typical slope, and the centred difference (on one network
    // g is smooth but, for α ≠ 1, not linear: a one-sided difference over 1 % was off by
    // 3e-3 at α = 1.5). Where the network buckles under the compression to φ + h (a quench
    // of 1e5 disks at φ = 0.86 did: Newton slid down a negative curvature of the stressed
    // Hessian), the decompressed side alone gives the slope to the same order,
    // (3 g(φ) − 4 g(φ − h) + g(φ − 2h)) / 2h. Linear response, no rearrangement. Returns 0
    // where the network cannot be balanced (or has no pressure).
    double tangent_distance(const Packing& a) const {
        const double g_a = linearized_pressure(a, law);
        if (!(g_a > 0.0)) return 0.0;
        PairLaw network_law = law;
        network_law.sides = Sides::double_sided;
        // The tangent itself, by linear response (one factorization; the differences below
        // cost ~20 Newton steps): g/g' = α P / (dP/dφ).
        const double response = detail::network_pressure_slope(a, network_law);
        if (std::isfinite(response) && response > 0.0) return law.alpha * std::pow(g_a, law.alpha) / response;
        // Not rigid by the factorization (a floppy mode at the floor's level): differences.
        const double h = 1e-2 * g_a / typical_slope;
        // g on a's network balanced at φ_a + dphi, or NaN where Newton cannot balance it.
        auto g_at = [&](double dphi) {
            Packing b = a;
            set_phi(b, a.packing_fraction() + dphi);
            const detail::CoreNewtonResult nr = detail::newton_core(b, network_law, o.minimize.relative_force_tolerance,
                                                                    detail::rounding_floor(b, law),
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

    // The end of both protocols: the final polish (the best rounding Newton finds at the
    // floor), the packing's parameters, and the report (seconds since \p start).
    void finish(Packing& p, double phi_j, double delta_phi, std::chrono::steady_clock::time_point start,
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

    // make_packing_at_pressure(), first route: a quench at fixed box to FIRE's hand-over
    // residual (from random positions the barostat alone took 135 040 FIRE steps at N = 1e4
    // to p = 3e-4, after this quench's 12 400 it took 31 536), then the barostat. Near onset
    // FIRE under the barostat can wander without settling (N = 1024, p = 3e-7, seed 5: 2e6
    // steps), so it has a budget of fire_budget_at_pressure steps; returns false where the
    // result is not jammed, and the caller takes the Δφ protocol instead.
    static constexpr std::size_t fire_budget_at_pressure = 400000;
    bool relax_to_pressure(double pressure, Packing& p) {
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

    // Moves the jammed packing p along its branch to the pressure: δφ = (P* − P) / (dP/dφ),
    // the slope by linear response on its network, each move one continuation step (Newton)
    // or, where Newton cannot follow, a continuation along the branch (move_along: steps
    // shortened where they fail, a full minimization where the branch rearranges). After a
    // move the error is the branch's curvature over δφ (FIRE leaves |δP/P| ≲ 1e-4, so ~1e-8
    // after one move). Returns whether |P/P* − 1| ≤ 1e-8.
    bool match_pressure(Packing& p, double pressure) {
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

    // The large-N route (N ≥ JammingOptions::large_n): a branch of 10⁴ disks rearranges
    // every few contact openings, so following it to onset costs a full FIRE minimization
    // near onset per rearrangement (N = 1e4, Δφ = 1e-3 had not arrived after 12 min and
    // 13 rearrangements). Instead φ_J is extrapolated from the tangent of the state's own
    // branch at the target: minimize at φ_J + Δφ by the current estimate, take the tangent
    // there, repeat until the tangent's
    // distance is Δφ within the tolerance. The extrapolation spans only Δφ, so its error is
    // the branch's curvature over Δφ (measured at N = 1e4: the tangent at Δφ = 1e-3 puts φ_J
    // within 7e-6 of the continuation's secant near onset; at Δφ = 1e-2 within ~1e-3).
    void tangent_route(Packing& a, double& phi_j_out, double& measured_out) {
        Packing best = a;
        double best_error = std::numeric_limits<double>::infinity(), best_phi_j = 0, best_distance = 0;
        std::vector<double> signed_errors;
        for (int move = 0; move < 12; ++move) {
            const double distance = tangent_distance(a);
            const double phi_a = a.packing_fraction();
            const double error = distance > 0.0 ? std::abs(distance / o.delta_phi - 1.0) : best_error;
            JAMVIB_LOG_DEBUG("jamming", "tangent %d phi %.15f distance %.6e phi_j %.15f", move, phi_a, distance, phi_a - distance);
            say("extrapolating phi_J, phi - phi_J = " + format_number(distance), 0.3 + 0.05 * move);
            if (distance > 0.0 && error < best_error) {
                best = a;
                best_error = error;
                best_phi_j = phi_a - distance;
                best_distance = distance;
            }
            if (best_error < o.delta_phi_tolerance) break;
            // Two networks that a contact tells apart, each with its own tangent, on either side
            // of the target: the moves alternate between them (measured at N = 1e4, Δφ = 1e-2:
            // errors +1.1e-3 / −1.1e-3 forever). Three alternations: keep the best of them.
            signed_errors.push_back(distance / o.delta_phi - 1.0);
            const std::size_t m = signed_errors.size();
            if (m >= 4 && signed_errors[m - 1] * signed_errors[m - 2] < 0 && signed_errors[m - 2] * signed_errors[m - 3] < 0
                && signed_errors[m - 3] * signed_errors[m - 4] < 0)
                break;
            JAMVIB_VERIFY(distance > 0.0 || move > 0, "pack: no tangent of the pressure at phi = " + format_number(phi_a)
                                                          + " (seed " + std::to_string(o.seed) + ")");
            if (!(distance > 0.0)) break;
            // A short move (within 10 % of the distance, the corrections after the first
            // moves) is a continuation step: Newton alone along a's branch, so the network and
            // its onset stay and the next tangent is off only by the branch's curvature.
            // Longer moves, and short ones that Newton cannot follow, are full minimizations
            // (FIRE + Newton): at N = 1e4 Newton-only steps along the branch fail even 1e-4
            // below φ = 0.86 (a contact somewhere opens or closes at every iteration).
            //
            // After a short move that Newton cannot follow the full minimization starts from
            // the network's predictor where Newton balanced it, not from the affinely scaled
            // state: the network's own non-affine relaxation is most of the way (N = 1e5,
            // Δφ = 1e-3 decompressed by 8e-5, both from the same state: 75 s and 16 304 FIRE
            // steps to the floor, against 184 s and 26 528 steps from the affine state, which
            // still had not converged; FIRE's step counts near onset vary a lot between
            // trajectories, so this is a typical, not a guaranteed, gain).
            // Long moves start from the affine state: from the predictor, a long move of an
            // N = 1e5 run (1.5e-2 → 1e-3) did not converge in 10 min, from the affine state it
            // took about half that.
            const double phi_target = phi_a - distance + o.delta_phi;
            Packing c = a;
            bool predicted = false;
            if (std::abs(phi_target - phi_a) <= 0.1 * distance) {
                predicted = predict(c, phi_target);
                Packing d = c;
                if (correct(d, a, phi_target, false, 0) > 0.0) {
                    a = std::move(d);
                    continue;
                }
            }
            if (!predicted) {
                c = a;
                set_phi(c, phi_target);
            }
            MinimizeResult r = run(c, o.minimize);
            if (!is_jammed(c, r)) r = run(c, o.minimize);  // (Newton gave up: FIRE settles it first)
            if (!is_jammed(c, r)) break;                    // keep the best state so far
            a = std::move(c);
        }
        a = std::move(best);
        phi_j_out = best_phi_j;
        measured_out = best_distance;
    }

    // Stage 2: quasi-static decompression along the packing's own branch. On one contact
    // network g = p^(1/α) is linear in φ − φ_J, so a secant through two states on the branch
    // gives its onset φ_J; each step moves toward φ_J + Δφ, at most 8× closer to onset at a
    // time so that Newton starts in its basin and contacts open one few at a time. As
    // contacts open the network softens and the secant's φ_J lies above the true one, so the
    // steps stay on the jammed side. A step that fails is halved. It stops when the state is
    // within the tolerance of φ_J + Δφ by the secant through it and a state Δφ/2 below it on
    // the same network.
    void continuation(Packing& a, double phi_lo, double aim, double aim_tolerance, double& phi_j_out, double& measured_out) {
        double phi_a = a.packing_fraction(), g_a = linearized_pressure(a, law);
        double slope = 0.0;  // dg/dφ of the last secant (0: unknown)
        bool pair_valid = false;  // the last secant pairs A with a state ≤ Δφ below it, same network
        // First probe: halfway to onset by the typical slope, or by the last unjammed φ of
        // stage 1 if that is closer.
        double probe_h = 0.5 * g_a / typical_slope;
        if (!std::isnan(phi_lo)) probe_h = std::min(probe_h, 0.5 * (phi_a - phi_lo));
        int probe_failures = 0;
        int failures = 0, rearrangements = 0;
        double ratio = 8.0;
        // The branch ends at A: rearrange at phi_below and start over on the new branch from a
        // probe by the typical slope.
        auto rearrange_from = [&](double phi_below, double distance) {
            if (++rearrangements >= 50)
                numerical_error("pack: decompression toward delta_phi = " + format_number(o.delta_phi) +
                                " rearranged too often (seed " + std::to_string(o.seed) + ")");
            rearrange(a, phi_below, distance);
            phi_a = a.packing_fraction();
            g_a = linearized_pressure(a, law);
            probe_h = 0.5 * g_a / typical_slope;
        };
        for (int iteration = 0; iteration < 400; ++iteration) {
            if (!(slope > 0.0)) {  // probe below A for a secant
                Packing b = a;
                const double g_b = step_to(b, phi_a - probe_h, probe_failures >= 2);
                if (!(g_b > 0.0) || !(g_b < g_a)) {
                    probe_h *= 0.25;
                    if (++probe_failures >= 6) {  // A sits at the end of its branch: rearrange
                        rearrange_from(phi_a - probe_h, g_a / typical_slope);
                        probe_failures = 0;
                    }
                    continue;
                }
                probe_failures = 0;
                slope = (g_a - g_b) / probe_h;
                pair_valid = probe_h <= aim * (1 + 1e-9) && same_network(a, b);
                if (!pair_valid) {  // B is closer to onset (or on the network A ends with): go on from it
                    a = std::move(b);
                    phi_a -= probe_h;
                    g_a = g_b;
                }
            }
            const double distance = g_a / slope;  // φ_a − φ_J by the secant
            const double phi_j = phi_a - distance;
            say("decompressing, phi - phi_J = " + format_number(distance),
                0.2 + 0.8 * std::clamp(std::log(0.02 / std::max(distance, aim)) / std::log(0.02 / aim), 0.0, 1.0));
            JAMVIB_LOG_DEBUG("jamming", "it %d phi_a %.15f g_a %.6e slope %.6e distance %.6e pair %d", iteration, phi_a, g_a,
                             slope, distance, int(pair_valid));
            if (distance <= (1.0 + aim_tolerance) * aim) {
                if (pair_valid) {
                    phi_j_out = phi_j;
                    measured_out = distance;
                    return;
                }
                slope = 0.0;  // verify with a probe halfway to onset
                probe_h = 0.5 * std::min(distance, aim);
                continue;
            }
            // Next state: toward φ_J + Δφ, at most `ratio` times closer to onset per step. The
            // ratio adapts like an ODE step size: halved (in log distance) when Newton fails, grown
            // after a success, up to 8; far from onset many contacts open per step and short
            // steps are needed, near it (fewer than ~1/N² above onset no contact opens) one
            // step reaches the target.
            double target = phi_j + std::max(aim, distance / ratio);
            if (target > phi_a) target = phi_j + aim;  // A is too close: compress
            Packing c = a;
            // Newton alone, the step shortened where it fails (measured at N = 1024: where four
            // shortened Newton steps fail, FIRE at the same targets succeeded in 17 of 93 tries
            // for 3.2e6 FIRE steps; the branch ends there, and one rearrangement is cheaper).
            const double g_c = step_to(c, target, false);
            const bool ok = g_c > 0.0 && (target < phi_a ? g_c < g_a : g_c > g_a);
            if (!ok) {
                ratio = std::max(1.0 + 0.5 * (ratio - 1.0), 1.0 + 1e-3);
                if (target > phi_a) ratio = 1.0 + 1e-3;  // (a failed compression: retry from closer)
                if (++failures >= 4) {
                    // Even short steps fail: the branch ends at A (a contact opens and leaves the
                    // network floppy at finite pressure). As in Gao et al.'s protocol the packing
                    // rearranges: minimize fully at the last target; a jammed result is the new
                    // branch, an unjammed one is compressed again in short steps until it jams.
                    rearrange_from(target, distance);
                    slope = 0.0;
                    pair_valid = false;
                    failures = 0;
                    ratio = 8.0;
                }
                continue;
            }
            if (failures == 0) ratio = std::min(2.0 * ratio, 8.0);
            failures = 0;
            const double h = std::abs(phi_a - target);
            slope = std::abs(g_a - g_c) / h;
            pair_valid = h <= aim * (1 + 1e-9) && same_network(a, c);
            a = std::move(c);
            phi_a = target;
            g_a = g_c;
        }
        numerical_error("pack: jamming protocol did not converge to delta_phi = " + format_number(o.delta_phi)
                        + " (seed " + std::to_string(o.seed) + ")");
    }
};

}  // namespace

Packing make_jammed_packing(const JammingOptions& o, JammingReport* report) {
    const auto start = std::chrono::steady_clock::now();
    JAMVIB_VERIFY(std::isfinite(o.delta_phi) && o.delta_phi >= 1e-10 && o.delta_phi <= 0.2,
                  "pack: --delta-phi must be in [1e-10, 0.2], got " + format_number(o.delta_phi));
    const PairLaw law = validated_law(o);
    JammingReport rep;
    Protocol protocol{o, law, rep};

    double phi_lo = 0.0;
    Packing jammed;
    const bool aimed = o.n >= o.aimed_start_n && o.n >= o.large_n && protocol.aimed_start(jammed);
    if (!aimed) jammed = protocol.first_jammed(phi_lo);
    // φ_J from a secant within `aim` of onset: Δφ itself up to 1e-5; for larger Δφ a tenth
    // of it (at least 1e-5), so that φ_J is located on the network the branch ends with
    // (contacts keep opening along the branch); the move along the branch then fixes Δφ.
    const double aim = o.delta_phi <= 1e-5 ? o.delta_phi : std::max(0.1 * o.delta_phi, 1e-5);
    double phi_j = 0, measured = 0;
    if (o.n >= o.large_n) protocol.tangent_route(jammed, phi_j, measured);
    for (int branch = 0; o.n < o.large_n; ++branch) {
        protocol.continuation(jammed, phi_lo, aim, 0.5, phi_j, measured);
        if (std::abs(measured / o.delta_phi - 1.0) < o.delta_phi_tolerance) break;
        if (protocol.move_along(jammed, phi_j, phi_j + o.delta_phi)) {
            measured = jammed.packing_fraction() - phi_j;
            break;
        }
        // The branch rearranged before reaching φ_J + Δφ (it ends at finite pressure, so its
        // extrapolated onset was not its own): rearrange and locate the new branch's onset.
        if (branch >= 20)
            numerical_error("pack: jamming protocol did not converge to delta_phi = " + format_number(o.delta_phi) +
                            " (seed " + std::to_string(o.seed) + ")");
        protocol.rearrange(jammed, jammed.packing_fraction() - 0.5 * std::max(measured, o.delta_phi), measured);
        phi_lo = std::numeric_limits<double>::quiet_NaN();
    }
    protocol.finish(jammed, phi_j, measured, start, report);
    return jammed;
}

Packing make_packing_at_pressure(const JammingOptions& o, double pressure, JammingReport* report) {
    const auto start = std::chrono::steady_clock::now();
    JAMVIB_VERIFY(std::isfinite(pressure) && pressure > 0.0 && pressure <= 1.0,
                  "pack: --pressure must be in (0, 1], got " + format_number(pressure));
    const PairLaw law = validated_law(o);
    JammingReport rep;
    Protocol protocol{o, law, rep};
    Packing p;
    if (!protocol.relax_to_pressure(pressure, p) || !protocol.match_pressure(p, pressure)) {
        // The Δφ protocol at the Δφ that a typical slope of g = p^(1/α) gives, then along the
        // packing's branch to the pressure.
        JammingOptions d = o;
        d.delta_phi = std::clamp(std::pow(pressure, 1.0 / o.alpha) / Protocol::typical_slope, 1e-10, 0.2);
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

Packing quenched_packing(const JammingOptions& o, double phi, const MinimizeOptions& mo) {
    JAMVIB_VERIFY(o.n >= 2, "quench: N must be at least 2, got " + std::to_string(o.n));
    JAMVIB_VERIFY(std::isfinite(phi) && phi > 0.0 && phi < 1.0, "quench: phi must be in (0, 1), got " + format_number(phi));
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
