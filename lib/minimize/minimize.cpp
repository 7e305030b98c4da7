#include "jamvib/minimize.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/hessian.hpp"
#include "jamvib/neighbors.hpp"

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

// The force level below which no double-precision position can go: each coordinate is
// off the true minimum by up to ulp(L)/2, which a contact of stiffness k turns into a force
// error k·ulp(L); the errors of a disk's few contacts partly cancel, and Newton reaches
// about k_max ulp(L) in practice, which is the level used here (absolute).
double rounding_floor(const Packing& p, const PairLaw& law) {
    double k_max = 0.0;
    const double lx = p.box.edges[0], ly = p.box.edges[1];
    for (const Pair& q : find_pairs(p, p.position.data(), 0.0)) {
        const double dx = p.position[2 * q.i] - p.position[2 * q.j] + q.sx * lx;
        const double dy = p.position[2 * q.i + 1] - p.position[2 * q.j + 1] + q.sy * ly;
        k_max = std::max(k_max, evaluate_pair(law, std::sqrt(dx * dx + dy * dy), p.sigma(q.i, q.j)).stiffness);
    }
    double extent = std::max(lx, ly);
    for (double v : p.position) extent = std::max(extent, std::abs(v));
    const double ulp = std::nextafter(extent, 2 * extent) - extent;
    return k_max * ulp;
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

// One Newton solve over the mobile non-rattlers. The translations of a periodic box are
// removed by holding one reference disk: Σ_i F_i = 0 exactly, so its balance follows.
struct NewtonOutcome {
    std::size_t steps = 0;
    bool converged = false;
};

NewtonOutcome newton(Packing& p, const PairLaw& law, double target_relative, double floor, const MinimizeOptions& opt) {
    const std::size_t n = p.size();
    NewtonOutcome out;
    bool any_fixed = false;
    for (std::int8_t f : p.fixed) any_fixed = any_fixed || f;
    std::vector<std::int64_t> dof(2 * n, -1);
    std::int64_t ndof = 0;
    bool reference_dropped = !p.box.periodic || any_fixed;
    for (std::size_t i = 0; i < n; ++i) {
        if (p.fixed[i] || p.rattler[i]) continue;
        if (!reference_dropped) {
            reference_dropped = true;
            continue;
        }
        dof[2 * i] = ndof++;
        dof[2 * i + 1] = ndof++;
    }
    if (ndof == 0) return out;
    ForceField field(p, law, 0.2);
    std::vector<double> f(2 * n), trial(2 * n), ftrial(2 * n);
    ForceEvaluation ev = field.compute(p.position.data(), f.data());
    auto norm2 = [&](const std::vector<double>& force) {
        double s = 0.0;
        for (std::size_t k = 0; k < 2 * n; ++k)
            if (!p.fixed[k / 2] && !p.rattler[k / 2]) s += force[k] * force[k];
        return s;
    };
    double merit = norm2(f);
    Residual start = residual_of(p, f, ev, true);
    double best_relative = start.relative();
    // Relative target, or the absolute rounding floor expressed relative to ⟨|F|⟩.
    if (start.mean_force > 0) target_relative = std::max(target_relative, floor / start.mean_force);
    int stalls = 0;
    double shift = 0.0;
    Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> solver;
    for (std::size_t it = 0; it < opt.max_newton_steps; ++it) {
        if (best_relative < target_relative) {
            out.converged = true;
            break;
        }
        HessianOptions ho;
        ho.mass_weighted = false;
        ho.skip_rattlers = true;
        std::vector<Eigen::Triplet<double>> t;
        for (const Triplet& e : hessian_triplets(p, law, ho)) {
            const std::int64_t r = dof[e.row], c = dof[e.col];
            if (r >= 0 && c >= 0 && r >= c) t.emplace_back(int(r), int(c), e.value);
        }
        Eigen::SparseMatrix<double> h(static_cast<Eigen::Index>(ndof), static_cast<Eigen::Index>(ndof));
        h.setFromTriplets(t.begin(), t.end());
        double diag_max = 0.0;
        for (int k = 0; k < h.outerSize(); ++k) diag_max = std::max(diag_max, h.coeff(k, k));
        Eigen::VectorXd rhs(ndof);
        for (std::size_t k = 0; k < 2 * n; ++k)
            if (dof[k] >= 0) rhs[dof[k]] = f[k];
        // Levenberg–Marquardt safeguard: shift the spectrum if the factorization is not
        // positive definite (saddle, floppy mode, contact change); shift decays on success.
        Eigen::VectorXd step;
        bool solved = false;
        for (int attempt = 0; attempt < 12 && !solved; ++attempt) {
            Eigen::SparseMatrix<double> hs = h;
            if (shift > 0) {
                for (int k = 0; k < hs.outerSize(); ++k) hs.coeffRef(k, k) += shift * diag_max;
            }
            solver.compute(hs);
            if (solver.info() == Eigen::Success && (solver.vectorD().array() > 0).all()) {
                step = solver.solve(rhs);
                solved = step.allFinite();
            }
            if (!solved) shift = shift == 0.0 ? 1e-12 : shift * 100.0;
        }
        if (!solved) break;
        // Line search on ‖F‖²: near the rounding floor energy differences carry no information.
        double lambda = 1.0;
        bool accepted = false;
        ForceEvaluation evt;
        for (int ls = 0; ls < 8; ++ls) {
            trial = p.position;
            for (std::size_t k = 0; k < 2 * n; ++k)
                if (dof[k] >= 0) trial[k] += lambda * step[dof[k]];
            evt = field.compute(trial.data(), ftrial.data());
            const double m = norm2(ftrial);
            if (m < merit) {
                accepted = true;
                merit = m;
                break;
            }
            lambda *= 0.25;
        }
        ++out.steps;
        if (std::getenv("JAMVIB_DEBUG_NEWTON"))
            std::fprintf(stderr, "newton it %zu accepted %d lambda %.3g shift %.3g merit %.3e best %.3e\n", it,
                         int(accepted), lambda, shift, merit, best_relative);
        if (!accepted) break;  // at the rounding floor
        p.position.swap(trial);
        f.swap(ftrial);
        ev = evt;
        shift = shift > 0 ? shift * 0.01 : 0.0;
        if (shift < 1e-14) shift = 0.0;
        const double rel = residual_of(p, f, ev, true).relative();
        if (rel < 0.5 * best_relative) stalls = 0;
        else if (++stalls >= 8) {
            best_relative = std::min(best_relative, rel);
            break;
        }
        best_relative = std::min(best_relative, rel);
    }
    out.converged = out.converged || best_relative < target_relative;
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
    {
        ForceField field(packing, law);
        const double first_target = opt.use_newton ? std::max(opt.newton_handover, opt.relative_force_tolerance)
                                                   : opt.relative_force_tolerance;
        const FireOutcome fo = fire(packing, field, movable, first_target, false, opt);
        result.fire_steps += fo.steps;
        if (fo.unjammed) {
            result.unjammed = true;
            refresh_network(packing);
            const PackingSummary s = summarize(packing, law);
            result.energy = s.energy;
            result.relative_residual = s.max_force_residual;
            return result;
        }
    }
    if (law.sides == Sides::single) refresh_network(packing);
    const double floor = rounding_floor(packing, law);
    if (opt.use_newton) {
        // Rattlers are not part of the Newton system, so a Newton step can push a disk of the
        // network into a rattler; relaxing the rattlers alone (everything else held) after
        // every Newton solve removes such overlaps: with fewer than 3 contacts a rattler has
        // no stable overlapped state. Repeat until the network and the rattlers are stable.
        auto relax_rattlers = [&]() {
            std::vector<std::int8_t> rattlers_only(n);
            bool any = false;
            for (std::size_t i = 0; i < n; ++i) {
                rattlers_only[i] = packing.rattler[i] && !packing.fixed[i];
                any = any || rattlers_only[i];
            }
            if (!any) return;
            ForceField field(packing, law);
            MinimizeOptions ro = opt;
            ro.unjammed_energy_per_particle = 0;
            ro.max_fire_steps = 20000;
            // Done when the rattlers' forces vanish, or reach 1e-3 of the tolerance or the floor.
            const PackingSummary now = summarize(packing, law);
            const double at_floor = now.mean_contact_force > 0 ? floor / now.mean_contact_force : 0.0;
            result.fire_steps +=
                fire(packing, field, rattlers_only, std::max(1e-3 * opt.relative_force_tolerance, at_floor), false, ro).steps;
        };
        bool converged = false;
        for (int round = 0; round < 8; ++round) {
            relax_rattlers();
            const auto before_contacts = packing.contacts;
            const auto before_rattlers = packing.rattler;
            const NewtonOutcome no = newton(packing, law, opt.relative_force_tolerance, floor, opt);
            result.newton_steps += no.steps;
            if (law.sides == Sides::single) refresh_network(packing);
            converged = no.converged;
            if (packing.contacts == before_contacts && packing.rattler == before_rattlers && no.converged) break;
            if (!no.converged && round % 2 == 1) {
                // Newton stalls where a contact is about to open or close (V'' jumps there for
                // α ≤ 1, or vanishes for α > 1): let FIRE settle which contacts survive, 100×
                // tighter than before, then polish again.
                ForceField field(packing, law);
                const PackingSummary now = summarize(packing, law);
                const double at_floor = now.mean_contact_force > 0 ? floor / now.mean_contact_force : 0.0;
                const double tighter = std::max({opt.relative_force_tolerance, 1e-2 * now.max_force_residual, at_floor});
                MinimizeOptions fo = opt;
                fo.max_fire_steps = std::min<std::size_t>(opt.max_fire_steps, 200000);
                const FireOutcome fallback = fire(packing, field, movable, tighter, false, fo);
                result.fire_steps += fallback.steps;
                if (law.sides == Sides::single) refresh_network(packing);
                if (fallback.unjammed) {  // the state relaxes to zero energy: below jamming
                    result.unjammed = true;
                    const PackingSummary u = summarize(packing, law);
                    result.energy = u.energy;
                    result.relative_residual = u.max_force_residual;
                    return result;
                }
            }
        }
        (void)converged;
        relax_rattlers();
        if (law.sides == Sides::single) refresh_network(packing);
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
