// Mixed-precision Newton refinement (issue 5, item 3): residuals in double-double, solves
// in double. The Newton matrix only has to be accurate to a relative ε_K for each step to
// shrink the residual by ~ε_K (iterative refinement), so the double Hessian at the rounded
// positions suffices; what must be exact is the residual, i.e. the separations and overlaps.
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <vector>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/neighbors.hpp"
#include "jamvib/precision.hpp"

namespace jamvib {

namespace {

/// One interacting pair with its periodic image.
struct ImagePair {
    std::uint32_t i, j;
    int sx, sy;
};

/// Candidate pairs: for single-sided laws all pairs within σ_ij + extra at the hi positions
/// (the double-double overlap decides), for double-sided laws the reference network with
/// the minimum image.
std::vector<ImagePair> candidate_pairs(const Packing& p, const PairLaw& law) {
    std::vector<ImagePair> out;
    if (law.sides == Sides::single) {
        // 1e-6 is far above the hi/lo discrepancy (≤ ulp(L) ~ 1e-15), so no overlapping pair is missed.
        for (const Pair& q : find_pairs(p, p.position.data(), 1e-6)) out.push_back({q.i, q.j, q.sx, q.sy});
        return out;
    }
    const double lx = p.box.edges[0], ly = p.box.edges[1];
    for (const Contact& c : p.contacts) {
        const auto i = std::uint32_t(std::min(c[0], c[1])), j = std::uint32_t(std::max(c[0], c[1]));
        int sx = 0, sy = 0;
        if (p.box.periodic) {
            sx = -int(std::nearbyint((p.position[2 * i] - p.position[2 * j]) / lx));
            sy = -int(std::nearbyint((p.position[2 * i + 1] - p.position[2 * j + 1]) / ly));
        }
        out.push_back({i, j, sx, sy});
    }
    return out;
}

/// |δ|^α in double-double: exact operations for α = 1 and 3/2; otherwise pow() of the high
/// part with a first-order correction for the low part (relative error ~1e-16, set by pow).
DoubleDouble power_alpha(const DoubleDouble& a, double alpha) {
    if (alpha == 1.0) return a;
    if (alpha == 1.5) return a * dd_sqrt(a);
    if (alpha == 2.0) return a * a;
    const double p = std::pow(a.hi, alpha);
    return DoubleDouble(p) * (DoubleDouble(1.0) + DoubleDouble(alpha * a.lo / a.hi));
}

struct PairForce {
    bool interacting = false;
    DoubleDouble fx, fy;     // force on i (on j: the negative)
    DoubleDouble magnitude;  // |F_ij|
    DoubleDouble energy;
    double stiffness = 0;   // V''(r)
    double tension = 0;     // V'(r)/r = −F/r
    double nx = 0, ny = 0;  // unit separation
};

PairForce pair_force(const Packing& p, const PairLaw& law, const ImagePair& q) {
    PairForce out;
    DoubleDouble d[2];
    for (int c = 0; c < 2; ++c) {
        const int s = c == 0 ? q.sx : q.sy;
        d[c] = position_dd(p, 2 * q.i + c) - position_dd(p, 2 * q.j + c);
        if (s != 0) d[c] += two_product(double(s), p.box.edges[c]);
    }
    const DoubleDouble r = dd_sqrt(d[0] * d[0] + d[1] * d[1]);
    DoubleDouble sigma = two_sum(p.diameter[q.i], p.diameter[q.j]);
    sigma = DoubleDouble(0.5 * sigma.hi, 0.5 * sigma.lo);  // halving is exact
    const DoubleDouble delta = DoubleDouble(1.0) - r / sigma;
    if (law.sides == Sides::single && !(delta.hi > 0.0)) return out;
    if (!(r.hi > 0.0)) return out;
    const DoubleDouble a = dd_abs(delta);
    const DoubleDouble aa = power_alpha(a, law.alpha);
    DoubleDouble f = DoubleDouble(law.epsilon) / sigma * aa;  // −dV/dr, ≥ 0 here
    out.magnitude = f;
    out.energy = DoubleDouble(law.epsilon / (law.alpha + 1.0)) * aa * a;
    if (delta.hi < 0.0) f = -f;  // double-sided: attractive when stretched
    const DoubleDouble scale = f / r;
    out.fx = scale * d[0];
    out.fy = scale * d[1];
    out.interacting = true;
    // The Newton matrix from the same double-double geometry, rounded: for α > 1 the
    // stiffness α ε/σ² |δ|^(α−1) of a barely touching contact depends on δ's last digits,
    // which the rounded positions do not carry (a Hessian from them stalls the refinement).
    const double sigma_d = sigma.to_double();
    const double a_d = a.to_double();
    out.stiffness =
        law.epsilon * law.alpha / (sigma_d * sigma_d) * (law.alpha == 1.0 ? 1.0 : std::pow(a_d, law.alpha - 1.0));
    out.tension = -scale.to_double();
    out.nx = (d[0] / r).to_double();
    out.ny = (d[1] / r).to_double();
    return out;
}

bool flag(const std::vector<std::int8_t>& v, std::size_t i) { return v.size() > i && v[i]; }

/// A 2×2 Newton block k = V'' n̂n̂ᵀ + (V'/r)(I − n̂n̂ᵀ) of pair (i, j) (hessian.hpp's PairBlock).
struct Block {
    std::uint32_t i, j;
    double xx, xy, yy;
};

struct Evaluation {
    ExtendedResidual residual;
    std::vector<Block> blocks;         // pairs between non-rattlers
    std::vector<double> force;         // [2N] rounded Σ_j F_ij
    std::vector<Contact> overlapping;  // pairs with δ > 0 in double-double (sorted)
};

Evaluation evaluate(const Packing& p, const PairLaw& law) {
    const std::size_t n = p.size();
    std::vector<DoubleDouble> f(2 * n);
    Evaluation ev;
    DoubleDouble energy, sum;
    for (const ImagePair& q : candidate_pairs(p, law)) {
        const PairForce pf = pair_force(p, law, q);
        if (!pf.interacting) continue;
        f[2 * q.i] += pf.fx;
        f[2 * q.i + 1] += pf.fy;
        f[2 * q.j] -= pf.fx;
        f[2 * q.j + 1] -= pf.fy;
        energy += pf.energy;
        ev.overlapping.push_back({q.i, q.j});
        if (!flag(p.rattler, q.i) && !flag(p.rattler, q.j)) {
            const double c = pf.stiffness - pf.tension;
            ev.blocks.push_back(
                {q.i, q.j, pf.tension + c * pf.nx * pf.nx, c * pf.nx * pf.ny, pf.tension + c * pf.ny * pf.ny});
            sum += pf.magnitude;
            ++ev.residual.contacts;
        }
    }
    std::sort(ev.overlapping.begin(), ev.overlapping.end());
    ev.overlapping.erase(std::unique(ev.overlapping.begin(), ev.overlapping.end()), ev.overlapping.end());
    ev.force.resize(2 * n);
    for (std::size_t i = 0; i < n; ++i) {
        ev.force[2 * i] = f[2 * i].to_double();
        ev.force[2 * i + 1] = f[2 * i + 1].to_double();
        if (flag(p.rattler, i) || flag(p.fixed, i)) continue;
        // |ΣF| from the rounded components: each is within 1 ulp of its exact value.
        ev.residual.max_force = std::max(ev.residual.max_force, std::hypot(ev.force[2 * i], ev.force[2 * i + 1]));
    }
    ev.residual.energy = energy.to_double();
    ev.residual.mean_contact_force = ev.residual.contacts ? sum.to_double() / double(ev.residual.contacts) : 0.0;
    ev.residual.relative =
        ev.residual.mean_contact_force > 0 ? ev.residual.max_force / ev.residual.mean_contact_force : 0.0;
    return ev;
}

/// Stores hi + lo normalized (|lo| ≤ ulp(hi)/2).
void store(Packing& p, const std::vector<DoubleDouble>& x) {
    p.position_low.resize(x.size());
    for (std::size_t k = 0; k < x.size(); ++k) {
        const DoubleDouble s = quick_two_sum(x[k].hi, x[k].lo);
        p.position[k] = s.hi;
        p.position_low[k] = s.lo;
    }
}

/// Rattlers are not part of the Newton system, but a rattler that still overlaps a network
/// disk by a rounding-level δ (1e-13 is typical after a double minimization) pushes on it
/// with |F| ~ δ^α, which for α = 3/2 near onset is ~1e-7 ⟨F⟩. A rattler with fewer than 3
/// contacts is balanced only with zero force, so each one is moved (in double-double) to
/// r = σ_ij along the line of each overlap, a few Gauss–Seidel sweeps; the moves are of the
/// size of the overlaps (≪ 1e-9 σ) and leave the network untouched.
void relax_rattler_overlaps(const Packing& p, const PairLaw& law, std::vector<DoubleDouble>& x) {
    bool any = false;
    for (std::size_t i = 0; i < p.size(); ++i) any = any || (flag(p.rattler, i) && !flag(p.fixed, i));
    if (!any) return;
    std::vector<ImagePair> pairs;
    for (const ImagePair& q : candidate_pairs(p, law))
        if (flag(p.rattler, q.i) || flag(p.rattler, q.j)) pairs.push_back(q);
    for (int sweep = 0; sweep < 50; ++sweep) {
        bool moved = false;
        for (const ImagePair& q : pairs) {
            DoubleDouble d[2];
            for (int c = 0; c < 2; ++c) {
                const int s = c == 0 ? q.sx : q.sy;
                d[c] = x[2 * q.i + c] - x[2 * q.j + c];
                if (s != 0) d[c] += two_product(double(s), p.box.edges[c]);
            }
            const DoubleDouble r = dd_sqrt(d[0] * d[0] + d[1] * d[1]);
            DoubleDouble sigma = two_sum(p.diameter[q.i], p.diameter[q.j]);
            sigma = DoubleDouble(0.5 * sigma.hi, 0.5 * sigma.lo);
            const DoubleDouble gap = sigma - r;  // > 0: overlap
            if (!(r.hi > 0.0)) continue;
            if (law.sides == Sides::single && !(gap.hi > 0.0)) continue;
            if (gap.hi == 0.0) continue;
            const bool move_i = flag(p.rattler, q.i) && !flag(p.fixed, q.i);
            const bool move_j = flag(p.rattler, q.j) && !flag(p.fixed, q.j);
            if (!move_i && !move_j) continue;
            const double share = move_i && move_j ? 0.5 : 1.0;
            for (int c = 0; c < 2; ++c) {
                const DoubleDouble shift = gap * d[c] / r * DoubleDouble(share);
                if (move_i) x[2 * q.i + c] += shift;
                if (move_j) x[2 * q.j + c] -= shift;
            }
            moved = true;
        }
        if (!moved) break;
    }
}

}  // namespace

ExtendedResidual extended_residual(const Packing& packing, const PairLaw& law) {
    law.validate();
    return evaluate(packing, law).residual;
}

ExtendedReport refine_extended(Packing& packing, const PairLaw& law, const ExtendedOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    law.validate();
    packing.validate("refine_extended");
    JAMVIB_VERIFY(options.relative_force_tolerance > 0 && std::isfinite(options.relative_force_tolerance),
                  "refine_extended: relative_force_tolerance must be positive, got "
                      + format_number(options.relative_force_tolerance));
    const std::size_t n = packing.size();
    if (packing.position_low.size() != 2 * n) packing.position_low.assign(2 * n, 0.0);
    ExtendedReport report;

    std::vector<DoubleDouble> x(2 * n);
    for (std::size_t k = 0; k < 2 * n; ++k) x[k] = position_dd(packing, k);
    report.initial_relative = extended_residual(packing, law).relative;
    relax_rattler_overlaps(packing, law, x);
    store(packing, x);

    Evaluation ev = evaluate(packing, law);
    const std::vector<Contact> initial_overlaps = ev.overlapping;
    report.history.push_back(ev.residual.relative);
    int slow = 0;
    for (std::size_t it = 0; it < options.max_iterations; ++it) {
        if (ev.residual.relative <= options.relative_force_tolerance) break;
        // Degrees of freedom: mobile non-rattlers; one reference disk held in a periodic box
        // without fixed disks (Σ_i F_i = 0, so its balance follows from the others').
        bool any_fixed = false;
        for (std::size_t i = 0; i < n; ++i) any_fixed = any_fixed || flag(packing.fixed, i);
        std::vector<int> dof(2 * n, -1);
        int m = 0;
        bool reference_held = !packing.box.periodic || any_fixed;
        for (std::size_t i = 0; i < n; ++i) {
            if (flag(packing.fixed, i) || flag(packing.rattler, i)) continue;
            if (!reference_held) {
                reference_held = true;
                continue;
            }
            dof[2 * i] = m++;
            dof[2 * i + 1] = m++;
        }
        if (m == 0) break;
        std::vector<Eigen::Triplet<double>> t;
        auto add = [&](std::size_t row, std::size_t col, double v) {
            const int r = dof[row], c = dof[col];
            if (r >= 0 && c >= 0 && r >= c) t.emplace_back(r, c, v);
        };
        for (const Block& b : ev.blocks) {
            const double k[2][2] = {{b.xx, b.xy}, {b.xy, b.yy}};
            for (int u = 0; u < 2; ++u)
                for (int w = 0; w < 2; ++w) {
                    add(2 * b.i + u, 2 * b.i + w, k[u][w]);
                    add(2 * b.j + u, 2 * b.j + w, k[u][w]);
                    add(2 * b.i + u, 2 * b.j + w, -k[u][w]);
                    add(2 * b.j + u, 2 * b.i + w, -k[u][w]);
                }
        }
        Eigen::SparseMatrix<double> h(m, m);
        h.setFromTriplets(t.begin(), t.end());
        Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower, Eigen::AMDOrdering<int>> solver;
        solver.compute(h);
        if (solver.info() != Eigen::Success) break;
        Eigen::VectorXd rhs(m);
        for (std::size_t k = 0; k < 2 * n; ++k)
            if (dof[k] >= 0) rhs[dof[k]] = ev.force[k];
        const Eigen::VectorXd step = solver.solve(rhs);
        if (!step.allFinite()) break;
        // Accept the full step if it lowers the residual, else backtrack (a contact can
        // open or close within the step for single-sided laws).
        bool accepted = false;
        double lambda = 1.0;
        std::vector<DoubleDouble> trial(2 * n);
        Packing candidate = packing;
        Evaluation evt;
        for (int ls = 0; ls < 6; ++ls) {
            for (std::size_t k = 0; k < 2 * n; ++k)
                trial[k] = dof[k] >= 0 ? x[k] + DoubleDouble(lambda * step[dof[k]]) : x[k];
            store(candidate, trial);
            evt = evaluate(candidate, law);
            accepted = evt.residual.max_force < ev.residual.max_force;
            if (accepted) break;
            lambda *= 0.25;
        }
        ++report.iterations;
        if (!accepted) break;
        for (std::size_t k = 0; k < 2 * n; ++k)
            if (dof[k] >= 0)
                report.max_displacement = std::max(report.max_displacement, std::abs(lambda * step[dof[k]]));
        const double before = ev.residual.relative;
        x.swap(trial);
        packing.position.swap(candidate.position);
        packing.position_low.swap(candidate.position_low);
        ev = std::move(evt);
        report.history.push_back(ev.residual.relative);
        // Stop when two successive steps each gain less than a factor 2: the floor of
        // double-double (or of pow() for general α) is reached.
        if (ev.residual.relative > 0.5 * before) {
            if (++slow >= 2) break;
        } else {
            slow = 0;
        }
    }
    if (law.sides == Sides::single) {
        report.network_changed = ev.overlapping != initial_overlaps;
        packing.contacts = ev.overlapping;
        packing.rattler = find_rattlers(packing, packing.contacts);
        // Rattler changes alter the residual's definition; report it with the final flags.
        ev = evaluate(packing, law);
    }
    report.final_relative = ev.residual.relative;
    report.converged = report.final_relative <= options.relative_force_tolerance;
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return report;
}

}  // namespace jamvib
