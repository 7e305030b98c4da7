// The Δφ route below large_n: quasi-static decompression along the packing's own branch to
// a secant's φ_J, the move along the branch to φ_J + Δφ, and the rearrangements where a
// branch ends (the compression/decompression steps of Gao, Blawzdziewicz & O'Hern).
#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

#include "core/logging.hpp"
#include "jamming/protocol.hpp"
#include "jamvib/error.hpp"

namespace jamvib::detail {

namespace {

// φ_J from a secant within `aim` of onset: Δφ itself up to 1e-5; for larger Δφ a tenth of it
// (at least 1e-5), so that φ_J is located on the network the branch ends with (contacts keep
// opening along the branch); the move along the branch then fixes Δφ.
double secant_aim(double delta_phi) { return delta_phi <= 1e-5 ? delta_phi : std::max(0.1 * delta_phi, 1e-5); }

// The state of one decompression: the current state A on its branch, the secant through it
// and the adaptive step ratio.
struct Decompression {
    Protocol& protocol;
    Packing& a;
    const double aim;
    double phi_a, g_a;
    double slope = 0.0;       ///< dg/dφ of the last secant (0: unknown)
    bool pair_valid = false;  ///< the last secant pairs A with a state ≤ aim below it, same network
    double probe_h;           ///< how far below A the next probe goes
    int probe_failures = 0;
    int failures = 0;
    int rearrangements = 0;
    double ratio = 8.0;  ///< at most this many times closer to onset per step

    // First probe: halfway to onset by the typical slope, or by the last unjammed φ of stage 1
    // if that is closer.
    Decompression(Protocol& p, Packing& state, double phi_lo, double aim_)
        : protocol(p),
          a(state),
          aim(aim_),
          phi_a(state.packing_fraction()),
          g_a(linearized_pressure(state, p.law)),
          probe_h(0.5 * g_a / typical_slope) {
        if (!std::isnan(phi_lo)) probe_h = std::min(probe_h, 0.5 * (phi_a - phi_lo));
    }

    // The branch ends at A: rearrange at phi_below and start over on the new branch from a
    // probe by the typical slope.
    void rearrange_from(double phi_below, double distance) {
        const JammingOptions& o = protocol.o;
        if (++rearrangements >= 50)
            numerical_error("pack: decompression toward delta_phi = " + format_number(o.delta_phi)
                            + " rearranged too often (seed " + std::to_string(o.seed) + ")");
        protocol.rearrange(a, phi_below, distance);
        phi_a = a.packing_fraction();
        g_a = linearized_pressure(a, protocol.law);
        probe_h = 0.5 * g_a / typical_slope;
    }

    // A probe probe_h below A for a secant. Returns false where it failed (the probe is
    // shortened, and after six failures A, at the end of its branch, rearranges).
    bool probe() {
        Packing b = a;
        const double g_b = protocol.step_to(b, phi_a - probe_h, probe_failures >= 2);
        if (!(g_b > 0.0) || !(g_b < g_a)) {
            probe_h *= 0.25;
            if (++probe_failures >= 6) {
                rearrange_from(phi_a - probe_h, g_a / typical_slope);
                probe_failures = 0;
            }
            return false;
        }
        probe_failures = 0;
        slope = (g_a - g_b) / probe_h;
        pair_valid = probe_h <= aim * (1 + 1e-9) && same_network(a, b);
        if (!pair_valid) {  // B is closer to onset (or on the network A ends with): go on from it
            a = std::move(b);
            phi_a -= probe_h;
            g_a = g_b;
        }
        return true;
    }

    // One step toward φ_J + aim, at most `ratio` times closer to onset. The ratio adapts like
    // an ODE step size: halved (in log distance) when Newton fails, grown after a success, up
    // to 8; far from onset many contacts open per step and short steps are needed, near it
    // (fewer than ~1/N² above onset no contact opens) one step reaches the target. Newton
    // alone, the step shortened where it fails: where even short Newton steps fail the branch
    // ends there, and one rearrangement is cheaper than FIRE at the same targets.
    void step(double phi_j, double distance) {
        double target = phi_j + std::max(aim, distance / ratio);
        if (target > phi_a) target = phi_j + aim;  // A is too close: compress
        Packing c = a;
        const double g_c = protocol.step_to(c, target, false);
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
            return;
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
};

}  // namespace

// The route below large_n: decompression to a secant's φ_J, then along the branch to
// φ_J + Δφ; where the branch rearranges before it gets there, rearrange and locate the new
// branch's onset.
void Protocol::continuation_route(Packing& jammed, double phi_lo, double& phi_j, double& measured) {
    const double aim = secant_aim(o.delta_phi);
    for (int branch = 0;; ++branch) {
        continuation(jammed, phi_lo, aim, 0.5, phi_j, measured);
        if (std::abs(measured / o.delta_phi - 1.0) < o.delta_phi_tolerance) return;
        if (move_along(jammed, phi_j, phi_j + o.delta_phi)) {
            measured = jammed.packing_fraction() - phi_j;
            return;
        }
        // The branch rearranged before reaching φ_J + Δφ (it ends at finite pressure, so its
        // extrapolated onset was not its own): rearrange and locate the new branch's onset.
        if (branch >= 20)
            numerical_error("pack: jamming protocol did not converge to delta_phi = " + format_number(o.delta_phi)
                            + " (seed " + std::to_string(o.seed) + ")");
        rearrange(jammed, jammed.packing_fraction() - 0.5 * std::max(measured, o.delta_phi), measured);
        phi_lo = std::numeric_limits<double>::quiet_NaN();
    }
}

// Stage 2: quasi-static decompression along the packing's own branch. On one contact network
// g = p^(1/α) is linear in φ − φ_J, so a secant through two states on the branch gives its
// onset φ_J; each step moves toward φ_J + Δφ, at most 8× closer to onset at a time so that
// Newton starts in its basin and contacts open a few at a time. As contacts open the
// network softens and the secant's φ_J lies above the true one, so the steps stay on the
// jammed side. A step that fails is halved. It stops when the state is within the tolerance
// of φ_J + Δφ by the secant through it and a state Δφ/2 below it on the same network.
void Protocol::continuation(Packing& a, double phi_lo, double aim, double aim_tolerance, double& phi_j_out,
                            double& measured_out) {
    Decompression d(*this, a, phi_lo, aim);
    for (int iteration = 0; iteration < 400; ++iteration) {
        if (!(d.slope > 0.0) && !d.probe()) continue;
        const double distance = d.g_a / d.slope;  // φ_a − φ_J by the secant
        const double phi_j = d.phi_a - distance;
        say("decompressing, phi - phi_J = " + format_number(distance),
            0.2 + 0.8 * std::clamp(std::log(0.02 / std::max(distance, aim)) / std::log(0.02 / aim), 0.0, 1.0));
        JAMVIB_LOG_DEBUG("jamming", "it %d phi_a %.15f g_a %.6e slope %.6e distance %.6e pair %d", iteration, d.phi_a,
                         d.g_a, d.slope, distance, int(d.pair_valid));
        if (distance <= (1.0 + aim_tolerance) * aim) {
            if (d.pair_valid) {
                phi_j_out = phi_j;
                measured_out = distance;
                return;
            }
            d.slope = 0.0;  // verify with a probe halfway to onset
            d.probe_h = 0.5 * std::min(distance, aim);
            continue;
        }
        d.step(phi_j, distance);
    }
    numerical_error("pack: jamming protocol did not converge to delta_phi = " + format_number(o.delta_phi) + " (seed "
                    + std::to_string(o.seed) + ")");
}

// Stage 3: along the branch to φ_J + Δφ, each step at most 8× farther from (or closer to)
// onset, the ratio halved on failure.
bool Protocol::move_along(Packing& a, double phi_j, double phi_target) {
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
// minimization (FIRE + Newton) at phi_below lets it rearrange; while the result is unjammed,
// it is compressed by steps that double from 1/8 of |φ_a − phi_below| and minimized again
// (a first step all the way back to φ_a tends to land in a's own basin, and the continuation
// then repeats the same rearrangement: `jamvib pack -n 128 --delta-phi 1e-5 --seed 127`). A
// jammed result with a's contact network is still accepted twice in a row (the continuation
// often moves on from it where no other jammed state lies near: `-n 32 --delta-phi 1e-7
// --seed 43`); the third such return in a row is a cycle, and the state is kicked by a random
// displacement (keyed by seed and kick) and minimized at phi_below again, at most twice per
// rearrangement. Leaves a jammed, balanced state in a.
void Protocol::rearrange(Packing& a, double phi_below, double distance) {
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
        // FIRE only into the new basin, then Newton (with FIRE fallbacks): a hand-over later
        // than the minimizer's 1e-4 spends FIRE's slow tail, an earlier one starts Newton
        // outside the basin (docs/design.md, "The jamming protocol's large-N route").
        mo.newton_handover = 1e-3;
        const MinimizeResult r = run(q, mo);
        const bool jammed = is_jammed(q, r);
        const bool returned = jammed && same_network(a, q);
        JAMVIB_LOG_DEBUG("jamming", "  rearrange at %.15f: jammed %d returned %d fire %zu newton %zu", phi, int(jammed),
                         int(returned), r.fire_steps, r.newton_steps);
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

// Displaces every disk by a uniform random vector in the square ±amplitude·(small diameter),
// from a stream keyed by the seed and the kick number (so a packing does not depend on where
// it ran).
void Protocol::kick(Packing& q, double amplitude, std::uint64_t number) const {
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

}  // namespace jamvib::detail
