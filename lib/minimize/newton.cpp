#include "minimize/newton.hpp"

#include <Eigen/Sparse>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "core/logging.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/hessian.hpp"
#include "jamvib/neighbors.hpp"
#include "linalg/sparse_cholesky.hpp"

namespace jamvib::detail {

namespace {

struct CoreEvaluation {
    double energy = 0;
    double force_sum = 0;  // Σ |F_ij| over interacting core pairs
    std::size_t interacting = 0;
};

// Energy and forces from the pairs between core disks (neither a rattler): the core's own
// problem, which the rattlers do not enter while they are held.
class CoreForces {
public:
    CoreForces(const Packing& p, const PairLaw& law) : p_(p), law_(law), list_(0.2) {
        if (law.sides == Sides::double_sided) network_ = network_pairs(p, p.position.data());
    }
    CoreEvaluation operator()(const std::vector<double>& x, std::vector<double>& f) {
        const std::vector<Pair>* pairs = &network_;
        if (law_.sides == Sides::single) {
            list_.update(p_, x.data());
            pairs = &list_.pairs();
        }
        std::fill(f.begin(), f.end(), 0.0);
        CoreEvaluation e;
        const double lx = p_.box.edges[0], ly = p_.box.edges[1];
        for (const Pair& q : *pairs) {
            if (p_.rattler[q.i] || p_.rattler[q.j]) continue;
            const double dx = x[2 * q.i] - x[2 * q.j] + q.sx * lx;
            const double dy = x[2 * q.i + 1] - x[2 * q.j + 1] + q.sy * ly;
            const double r = std::sqrt(dx * dx + dy * dy);
            const PairTerms t = evaluate_pair(law_, r, p_.sigma(q.i, q.j));
            if (t.force == 0.0 && t.energy == 0.0) continue;
            e.energy += t.energy;
            e.force_sum += std::abs(t.force);
            ++e.interacting;
            const double fx = t.force * dx / r, fy = t.force * dy / r;
            f[2 * q.i] += fx;
            f[2 * q.i + 1] += fy;
            f[2 * q.j] -= fx;
            f[2 * q.j + 1] -= fy;
        }
        return e;
    }

private:
    const Packing& p_;
    PairLaw law_;
    NeighborList list_;
    std::vector<Pair> network_;
};

// Degrees of freedom of the core: mobile non-rattlers, one reference disk held in a periodic
// box without fixed disks (Σ_i F_i = 0 exactly, so its balance follows from the others').
// dof[2i + d] is the unknown of disk i's coordinate d, or −1; returns the count and the
// number of core disks.
std::int64_t core_dofs(const Packing& p, std::vector<std::int64_t>& dof, std::size_t& core) {
    bool any_fixed = false;
    for (std::int8_t v : p.fixed) any_fixed = any_fixed || v;
    dof.assign(2 * p.size(), -1);
    std::int64_t ndof = 0;
    bool reference_held = !p.box.periodic || any_fixed;
    core = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (p.fixed[i] || p.rattler[i]) continue;
        ++core;
        if (!reference_held) {
            reference_held = true;
            continue;
        }
        dof[2 * i] = ndof++;
        dof[2 * i + 1] = ndof++;
    }
    return ndof;
}

// The lower triangle of the core Hessian (tension term included: the exact second
// derivative), with an explicit diagonal so that a shift never changes the pattern.
Eigen::SparseMatrix<double> core_hessian(const Packing& p, const PairLaw& law, const std::vector<std::int64_t>& dof,
                                         std::int64_t ndof) {
    HessianOptions ho;
    ho.mass_weighted = false;
    ho.skip_rattlers = true;
    std::vector<Eigen::Triplet<double>> t;
    const std::vector<PairBlock> blocks = hessian_pair_blocks(p, law, ho);
    t.reserve(12 * blocks.size() + std::size_t(ndof));
    for (const PairBlock& b : blocks) {
        const double k[2][2] = {{b.xx, b.xy}, {b.xy, b.yy}};
        for (int a = 0; a < 2; ++a)
            for (int c = 0; c < 2; ++c) {
                const std::int64_t ia = dof[2 * b.i + a], ic = dof[2 * b.i + c];
                const std::int64_t ja = dof[2 * b.j + a], jc = dof[2 * b.j + c];
                if (ia >= 0 && ic >= 0 && ia >= ic) t.emplace_back(int(ia), int(ic), k[a][c]);
                if (ja >= 0 && jc >= 0 && ja >= jc) t.emplace_back(int(ja), int(jc), k[a][c]);
                if (ia >= 0 && jc >= 0 && ia >= jc) t.emplace_back(int(ia), int(jc), -k[a][c]);
                if (ja >= 0 && ic >= 0 && ja >= ic) t.emplace_back(int(ja), int(ic), -k[a][c]);
            }
    }
    for (std::int64_t k = 0; k < ndof; ++k) t.emplace_back(int(k), int(k), 0.0);
    Eigen::SparseMatrix<double> h(static_cast<Eigen::Index>(ndof), static_cast<Eigen::Index>(ndof));
    h.setFromTriplets(t.begin(), t.end());
    h.makeCompressed();
    return h;
}

}  // namespace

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

namespace {

// One run of newton_core(): the iterate's bookkeeping (the best state near the rounding
// floor, the stall counters, the Levenberg–Marquardt shift) and one method per phase of an
// iteration.
class CoreNewton {
public:
    CoreNewton(Packing& p, const PairLaw& law, double target_relative, double floor_force, std::size_t max_iterations,
               std::size_t floor_attempts, bool stop_when_unstable)
        : p_(p),
          law_(law),
          target_relative_(target_relative),
          floor_force_(floor_force),
          max_iterations_(max_iterations),
          floor_attempts_(floor_attempts),
          stop_when_unstable_(stop_when_unstable),
          n_(p.size()),
          f_(2 * n_),
          trial_(2 * n_),
          ftrial_(2 * n_) {}

    CoreNewtonResult run() {
        for (std::size_t it = 0;; ++it) {
            auto t0 = Clock::now();
            if (law_.sides == Sides::single) refresh_network(p_);
            std::size_t core = 0;
            const std::int64_t ndof = core_dofs(p_, dof_, core);
            if (ndof == 0) {
                out_.empty_core = core == 0;
                out_.converged = !out_.empty_core;
                return out_;
            }
            CoreForces forces(p_, law_);
            const CoreEvaluation ev = forces(p_.position, f_);
            const double max_force = max_core_force(f_);
            t_forces_ = since(t0);
            const double mean_force = ev.interacting ? ev.force_sum / double(ev.interacting) : 0.0;
            out_.relative_residual = mean_force > 0 ? max_force / mean_force : 0.0;
            out_.energy = ev.energy;
            keep_best(max_force, ev);
            const bool at_floor =
                max_force <= floor_force_ || (!best_position_.empty() && attempts_ >= floor_attempts_);
            const bool converged = at_floor || out_.relative_residual < target_relative_;
            if (converged && at_floor && max_force > floor_force_) restore_best();
            if (converged && out_.iterations > 0) {  // rigidity from the factorization one step back
                out_.converged = true;
                return out_;
            }
            if (!converged && it >= max_iterations_) return out_;
            if (!converged && stalled(max_force)) return out_;

            Eigen::VectorXd step;
            const bool solved = solve_step(ndof, step);
            t0 = Clock::now();
            if (!solved) return out_;
            // A continuation step whose Hessian has a real negative direction (a shift far
            // above rounding) is past the end of its branch: the shifted steps slide down that
            // direction, and the caller's FIRE minimization follows in any case.
            if (stop_when_unstable_ && shift_ >= 1e-4 && !converged) return out_;
            if (converged) {  // balanced on entry: factorized only to tell whether the core is rigid
                out_.converged = true;
                return out_;
            }
            double lambda = 1.0;
            const bool accepted = line_search(forces, ev, max_force, step, lambda);
            ++out_.iterations;
            t_search_ = since(t0);
            JAMVIB_LOG_DEBUG("newton",
                             "core newton %zu: dof %lld rel %.3e lambda %.3g shift %.2g accepted %d"
                             " (s: forces %.2f hessian %.2f analysis %.2f%s factor %.2f search %.2f)",
                             it, static_cast<long long>(ndof), out_.relative_residual, lambda, shift_, int(accepted),
                             t_forces_, t_hessian_, t_analyze_,
                             same_pattern_               ? ""
                             : solver_.ordering_reused() ? " reused"
                                                         : " fresh",
                             t_factor_, t_search_);
            if (!accepted) {  // at the rounding floor, or no descent
                if (!best_position_.empty()) {
                    restore_best();
                    out_.converged = true;
                }
                return out_;
            }
            p_.position.swap(trial_);
            last_lambda_ = lambda;
            shift_ = shift_ > 1e-12 ? shift_ * 0.01 : 0.0;
        }
    }

private:
    using Matrix = Eigen::SparseMatrix<double>;
    using Clock = std::chrono::steady_clock;
    static double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

    double max_core_force(const std::vector<double>& force) const {
        double m = 0.0;
        for (std::size_t i = 0; i < n_; ++i)
            if (!p_.fixed[i] && !p_.rattler[i]) m = std::max(m, std::hypot(force[2 * i], force[2 * i + 1]));
        return m;
    }
    double norm2(const std::vector<double>& force) const {
        double s = 0.0;
        for (std::size_t k = 0; k < 2 * n_; ++k)
            if (!p_.fixed[k / 2] && !p_.rattler[k / 2]) s += force[k] * force[k];
        return s;
    }

    // At the rounding floor: each coordinate is off by up to ulp/2, so a disk's few contacts
    // leave a residual of a few k·ulp that no double-precision step can remove; further steps
    // only pick another rounding. Within 100× of the floor estimate the best iterate is kept,
    // and after `floor_attempts` steps that do not halve it, it is the result.
    void keep_best(double max_force, const CoreEvaluation& ev) {
        if (max_force > 100 * floor_force_) return;
        if (max_force < 0.5 * best_max_) attempts_ = 0;
        else ++attempts_;
        if (max_force < best_max_) {
            best_max_ = max_force;
            best_position_ = p_.position;
            best_relative_ = out_.relative_residual;
            best_energy_ = ev.energy;
        }
    }
    void restore_best() {
        if (best_position_.empty()) return;
        p_.position = best_position_;
        out_.relative_residual = best_relative_;
        out_.energy = best_energy_;
        if (law_.sides == Sides::single) refresh_network(p_);
    }

    // No progress: a contact keeps opening and closing (10 tries), or, where the last Hessian
    // needed a shift (not positive definite: the state sits on an unstable direction and is
    // rearranging), 3 tries: there the shifted steps slide down the unstable mode, the energy
    // falls and the residual grows, which FIRE, the caller's fallback, follows far more
    // cheaply. The same 3 tries where the line search accepted only a sliver of the step
    // (λ < 1e-3) away from the floor: the quadratic model does not describe the state, and the
    // residual does not move (docs/design.md, "Newton, tangent and rounding search").
    bool stalled(double max_force) {
        const bool sliver = last_lambda_ < 1e-3 && max_force > 100 * floor_force_;
        if (out_.relative_residual < 0.5 * best_progress_) stalls_ = 0;
        else if (++stalls_ >= (shift_ > 0.0 || sliver ? 3 : 10)) return true;
        best_progress_ = std::min(best_progress_, out_.relative_residual);
        return false;
    }

    // The Newton step: the core Hessian, its symbolic analysis (kept while the pattern holds),
    // and a factorization, shifted (Levenberg–Marquardt) when it is not positive definite (a
    // floppy core, a saddle, or a contact about to change); the shift decays on success.
    // Returns false where no shift up to 1e14 × 1e-12 gave a finite step.
    bool solve_step(std::int64_t ndof, Eigen::VectorXd& step) {
        auto t0 = Clock::now();
        const Matrix h = core_hessian(p_, law_, dof_, ndof);
        t_hessian_ = since(t0);
        t0 = Clock::now();
        same_pattern_ = std::equal(pattern_outer_.begin(), pattern_outer_.end(), h.outerIndexPtr(),
                                   h.outerIndexPtr() + h.outerSize() + 1)
                        && pattern_outer_.size() == std::size_t(h.outerSize() + 1)
                        && pattern_inner_.size() == std::size_t(h.nonZeros())
                        && std::equal(pattern_inner_.begin(), pattern_inner_.end(), h.innerIndexPtr());
        if (!same_pattern_) {
            // (each unknown named by its coordinate, so that the ordering carries over)
            keys_.resize(std::size_t(ndof));
            for (std::size_t k = 0; k < 2 * n_; ++k)
                if (dof_[k] >= 0) keys_[std::size_t(dof_[k])] = std::int64_t(k);
            solver_.analyze(h, keys_);
            pattern_outer_.assign(h.outerIndexPtr(), h.outerIndexPtr() + h.outerSize() + 1);
            pattern_inner_.assign(h.innerIndexPtr(), h.innerIndexPtr() + h.nonZeros());
        }
        t_analyze_ = since(t0);
        t0 = Clock::now();
        double diag_max = 0.0;
        for (Eigen::Index k = 0; k < h.outerSize(); ++k) diag_max = std::max(diag_max, h.coeff(k, k));
        Eigen::VectorXd rhs(ndof);
        for (std::size_t k = 0; k < 2 * n_; ++k)
            if (dof_[k] >= 0) rhs[dof_[k]] = f_[k];
        bool solved = false;
        out_.rigid = false;
        for (int attempt = 0; attempt < 14 && !solved; ++attempt) {
            Matrix hs = h;
            if (shift_ > 0)
                for (Eigen::Index k = 0; k < hs.outerSize(); ++k) hs.coeffRef(k, k) += shift_ * diag_max;
            if (solver_.factorize(hs)) {
                step = solver_.solve(rhs);
                solved = step.allFinite();
                out_.rigid = solved && shift_ == 0.0;
            }
            if (!solved) shift_ = shift_ == 0.0 ? 1e-12 : shift_ * 100.0;
        }
        t_factor_ = since(t0);
        return solved;
    }

    // Backtracking along \p step from the current positions into trial_: Armijo on the energy
    // while the predicted decrease −Fᵀd is resolved by the energy's rounding (~1e-16 |V| per
    // pair sum); below that |F|² decides (near the floor energy differences carry no
    // information). Returns whether a step length was accepted; \p lambda is its length as a
    // fraction of Newton's.
    bool line_search(CoreForces& forces, const CoreEvaluation& ev, double max_force, const Eigen::VectorXd& step,
                     double& lambda) {
        double slope = 0.0;  // dV/dλ at λ = 0 along the step: −Fᵀd < 0 for a positive definite system
        for (std::size_t k = 0; k < 2 * n_; ++k)
            if (dof_[k] >= 0) slope -= f_[k] * step[dof_[k]];
        const double merit = norm2(f_);
        const bool energy_resolves = -slope > 1e-10 * std::abs(ev.energy);
        lambda = 1.0;
        bool accepted = false;
        CoreEvaluation evt;
        for (int ls = 0; ls < 30 && !accepted; ++ls) {
            if (ls > 0) lambda *= 0.5;
            trial_ = p_.position;
            for (std::size_t k = 0; k < 2 * n_; ++k)
                if (dof_[k] >= 0) trial_[k] += lambda * step[dof_[k]];
            evt = forces(trial_, ftrial_);
            accepted = energy_resolves ? evt.energy <= ev.energy + 1e-4 * lambda * slope : norm2(ftrial_) < merit;
        }
        if (!accepted && max_force <= 100 * floor_force_) {
            // Near the floor no step length decreases |F|² reliably: each only picks another
            // rounding. The full step is taken as one more attempt (the best iterate is kept
            // and the attempts are counted in keep_best), so the floor is searched instead of
            // left at the first failed line search.
            trial_ = p_.position;
            for (std::size_t k = 0; k < 2 * n_; ++k)
                if (dof_[k] >= 0) trial_[k] += step[dof_[k]];
            accepted = true;
            lambda = 1.0;
        }
        return accepted;
    }

    Packing& p_;
    const PairLaw& law_;
    const double target_relative_, floor_force_;
    const std::size_t max_iterations_, floor_attempts_;
    const bool stop_when_unstable_;
    const std::size_t n_;
    CoreNewtonResult out_;
    SparseCholesky solver_;
    std::vector<int> pattern_outer_, pattern_inner_;  ///< symbolic analysis is reused while the pattern holds
    bool same_pattern_ = false;
    std::vector<double> f_, trial_, ftrial_;
    std::vector<std::int64_t> dof_, keys_;
    double shift_ = 0.0, best_progress_ = 1e300;
    double best_max_ = 1e300, best_relative_ = 0.0, best_energy_ = 0.0;  ///< best iterate near the floor
    std::vector<double> best_position_;
    std::size_t attempts_ = 0;
    int stalls_ = 0;
    double last_lambda_ = 1.0;  ///< length of the last accepted step, as a fraction of Newton's
    // Seconds per stage of the last step, for the log line.
    double t_forces_ = 0, t_hessian_ = 0, t_analyze_ = 0, t_factor_ = 0, t_search_ = 0;
};

}  // namespace

CoreNewtonResult newton_core(Packing& p, const PairLaw& law, double target_relative, double floor_force,
                             std::size_t max_iterations, std::size_t floor_attempts, bool stop_when_unstable) {
    return CoreNewton(p, law, target_relative, floor_force, max_iterations, floor_attempts, stop_when_unstable).run();
}

// Linear response of the pressure to an affine compression on the packing's own network
// (at λ = 1, with every position and the box scaled by λ and the core relaxed by δu):
//   equilibrium:  H δu' = −Σ_j V″(r_ij) d_ij   (the pair block K_ij maps d_ij to V″ r n̂),
//   the virial:   dW/dλ = Σ_pairs (f − r V″)(r + n̂_ij · (δu'_i − δu'_j)),  W = Σ r f, f = −V′,
//   P = W/(2A), A ∝ λ², φ ∝ λ⁻²:  dP/dφ = −(dW/dλ / (2A) − 2P) / (2φ).
double network_pressure_slope(const Packing& p, const PairLaw& law) {
    std::vector<std::int64_t> dof;
    std::size_t core = 0;
    const std::int64_t ndof = core_dofs(p, dof, core);
    if (ndof == 0 || !p.box.periodic) return std::numeric_limits<double>::quiet_NaN();
    const std::vector<Pair> pairs = law_pairs(p, law.sides);
    const double lx = p.box.edges[0], ly = p.box.edges[1];
    struct Term {
        std::uint32_t i, j;
        double nx, ny, r, force, stiffness;
    };
    std::vector<Term> terms;
    terms.reserve(pairs.size());
    Eigen::VectorXd rhs = Eigen::VectorXd::Zero(ndof);
    for (const Pair& q : pairs) {
        if (p.rattler[q.i] || p.rattler[q.j]) continue;
        const double dx = p.position[2 * q.i] - p.position[2 * q.j] + q.sx * lx;
        const double dy = p.position[2 * q.i + 1] - p.position[2 * q.j + 1] + q.sy * ly;
        const double r = std::sqrt(dx * dx + dy * dy);
        const PairTerms t = evaluate_pair(law, r, p.sigma(q.i, q.j));
        if (t.force == 0.0 && t.stiffness == 0.0) continue;
        terms.push_back({q.i, q.j, dx / r, dy / r, r, t.force, t.stiffness});
        const double bx = -t.stiffness * dx, by = -t.stiffness * dy;
        if (dof[2 * q.i] >= 0) rhs[dof[2 * q.i]] += bx, rhs[dof[2 * q.i + 1]] += by;
        if (dof[2 * q.j] >= 0) rhs[dof[2 * q.j]] -= bx, rhs[dof[2 * q.j + 1]] -= by;
    }
    SparseCholesky solver;
    const Eigen::SparseMatrix<double> h = core_hessian(p, law, dof, ndof);
    solver.analyze(h);
    if (!solver.factorize(h)) return std::numeric_limits<double>::quiet_NaN();  // not rigid
    const Eigen::VectorXd du = solver.solve(rhs);
    if (!du.allFinite()) return std::numeric_limits<double>::quiet_NaN();
    auto shift = [&](std::uint32_t i, int d) { return dof[2 * i + d] >= 0 ? du[dof[2 * i + d]] : 0.0; };
    double virial = 0.0, virial_rate = 0.0;
    for (const Term& t : terms) {
        const double relative = t.nx * (shift(t.i, 0) - shift(t.j, 0)) + t.ny * (shift(t.i, 1) - shift(t.j, 1));
        virial += t.r * t.force;
        virial_rate += (t.force - t.r * t.stiffness) * (t.r + relative);
    }
    const double area = p.box.area(), pressure = virial / (2.0 * area);
    return -(virial_rate / (2.0 * area) - 2.0 * pressure) / (2.0 * p.packing_fraction());
}

}  // namespace jamvib::detail
