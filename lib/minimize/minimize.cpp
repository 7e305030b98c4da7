#include "jamvib/minimize.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <vector>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/hessian.hpp"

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
    double smallest = 1e300;
    for (double d : p.diameter) smallest = std::min(smallest, d);
    // Stiffest contact of a linear spring is ε/σ²·α; time unit √(m σ²/ε).
    double lightest = 1e300;
    for (double m : p.mass) lightest = std::min(lightest, m);
    const double dt0 = opt.fire_dt * smallest * std::sqrt(lightest / field.law().epsilon / std::max(1.0, field.law().alpha));
    const double dt_max = 10.0 * dt0, dt_min = 0.02 * dt0;
    const double f_inc = 1.1, f_dec = 0.5, a_start = 0.25, f_a = 0.99;
    const std::size_t n_delay = 20;
    double dt = dt0, a = a_start;
    std::size_t n_pos = 0;
    FireOutcome out;
    ForceEvaluation ev = field.compute(x.data(), f.data());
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

NewtonOutcome newton(Packing& p, const PairLaw& law, double target_relative, const MinimizeOptions& opt) {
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
    double best_relative = residual_of(p, f, ev, true).relative();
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
        if (!accepted) break;  // at the rounding floor
        p.position.swap(trial);
        f.swap(ftrial);
        ev = evt;
        shift = shift > 0 ? shift * 0.01 : 0.0;
        if (shift < 1e-14) shift = 0.0;
        const double rel = residual_of(p, f, ev, true).relative();
        if (rel < 0.5 * best_relative) stalls = 0;
        else if (++stalls >= 3) {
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
    if (opt.use_newton) {
        for (int round = 0; round < 4; ++round) {
            // Rattlers first: with fewer than 3 contacts they have no stable overlapped state,
            // so relaxing them alone (everything else held) removes their overlaps.
            std::vector<std::int8_t> rattlers_only(n);
            bool any = false;
            for (std::size_t i = 0; i < n; ++i) {
                rattlers_only[i] = packing.rattler[i] && !packing.fixed[i];
                any = any || rattlers_only[i];
            }
            if (any) {
                ForceField field(packing, law);
                MinimizeOptions ro = opt;
                ro.unjammed_energy_per_particle = 0;
                ro.max_fire_steps = 20000;
                // A rattler is done when its own force is at the rounding level of the packing's forces.
                result.fire_steps += fire(packing, field, rattlers_only, 1e-3 * opt.relative_force_tolerance, false, ro).steps;
            }
            const auto before_contacts = packing.contacts;
            const auto before_rattlers = packing.rattler;
            const NewtonOutcome no = newton(packing, law, opt.relative_force_tolerance, opt);
            result.newton_steps += no.steps;
            if (law.sides == Sides::single) refresh_network(packing);
            if (packing.contacts == before_contacts && packing.rattler == before_rattlers) break;
        }
    }
    packing.wrap_positions();
    const PackingSummary s = summarize(packing, law);
    result.energy = s.energy;
    result.relative_residual = s.max_force_residual;
    result.max_force = s.max_force;
    result.converged = s.max_force_residual < opt.relative_force_tolerance;
    return result;
}

}  // namespace jamvib
