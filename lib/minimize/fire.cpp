#include "minimize/fire.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <limits>

#include "core/logging.hpp"
#include "core/neighbor_scan.hpp"
#include "core/thread_policy.hpp"
#include "core/thread_team.hpp"
#include "jamvib/error.hpp"
#include "jamvib/forces.hpp"
#include "jamvib/neighbors.hpp"

namespace jamvib::detail {

namespace {

enum class Exponent { linear, hertz, general };

/// Verlet skin of the FIRE list (length units): rebuilt when a disk moved half of it. The
/// skin adapts between these bounds to the steps between rebuilds (FireForces::moved).
constexpr double fire_skin = 0.1, max_fire_skin = 0.4;
/// Pairs per block of the force loop: the block's (F_x, F_y) stay in L1 between the two phases.
constexpr std::size_t block_pairs = 256;
/// Convergence, energy and progress are checked every this many steps.
constexpr std::size_t check_interval = 16;

/// New index → old index: the disks in row-major order of cells about one large diameter
/// wide (a counting sort, O(N)).
std::vector<std::uint32_t> spatial_order(const Packing& p) {
    const std::size_t n = p.size();
    double lo[2] = {0.0, 0.0}, len[2] = {p.box.edges[0], p.box.edges[1]};
    if (!p.box.periodic && n > 0) {
        double hi[2] = {p.position[0], p.position[1]};
        lo[0] = hi[0];
        lo[1] = hi[1];
        for (std::size_t i = 0; i < n; ++i)
            for (int d = 0; d < 2; ++d) {
                lo[d] = std::min(lo[d], p.position[2 * i + d]);
                hi[d] = std::max(hi[d], p.position[2 * i + d]);
            }
        for (int d = 0; d < 2; ++d) len[d] = std::max(hi[d] - lo[d], 1e-300);
    }
    const double width = *std::max_element(p.diameter.begin(), p.diameter.end());
    // At most ~√N cells per side, so the cell array stays O(N) for sparse open systems.
    const double side_cap = std::sqrt(double(n)) + 1.0;
    std::size_t nc[2];
    for (int d = 0; d < 2; ++d) nc[d] = std::size_t(std::clamp(std::floor(len[d] / width), 1.0, side_cap));
    std::vector<std::uint32_t> key(n), start(nc[0] * nc[1] + 1, 0), order(n);
    for (std::size_t i = 0; i < n; ++i) {
        std::size_t c[2];
        for (int d = 0; d < 2; ++d) {
            double s = (p.position[2 * i + d] - lo[d]) / len[d];
            if (p.box.periodic) s -= std::floor(s);
            c[d] = std::min(nc[d] - 1, std::size_t(std::max(0.0, s * double(nc[d]))));
        }
        key[i] = std::uint32_t(c[1] * nc[0] + c[0]);
        ++start[key[i] + 1];
    }
    for (std::size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
    for (std::size_t i = 0; i < n; ++i) order[start[key[i]]++] = std::uint32_t(i);
    return order;
}

/// Per-pair force of one block into (fx, fy), and with Stats its energy, virial F·r and
/// force magnitude: no stores to shared data, so the loop vectorizes (gathers on AVX2 and
/// AVX-512). The single-sided cut is a max(δ, 0), not a branch.
template <Exponent E, Sides S, bool Stats>
[[gnu::always_inline]] inline void pair_block(const std::uint32_t* __restrict pi, const std::uint32_t* __restrict pj,
                                              const std::int16_t* __restrict sx, const std::int16_t* __restrict sy,
                                              const double* __restrict x, const double* __restrict diameter, double lx,
                                              double ly, double alpha, double epsilon, std::size_t count,
                                              double* __restrict fx, double* __restrict fy, double* __restrict energy,
                                              double* __restrict virial, double* __restrict magnitude) noexcept {
    for (std::size_t k = 0; k < count; ++k) {
        // (signed 32-bit indices: the form GCC turns into vgatherdpd)
        const std::int32_t a = std::int32_t(pi[k]), b = std::int32_t(pj[k]);
        const double dx = x[2 * a] - x[2 * b] + double(sx[k]) * lx;
        const double dy = x[2 * a + 1] - x[2 * b + 1] + double(sy[k]) * ly;
        const double inv_sigma = 2.0 / (diameter[a] + diameter[b]);
        const double r = std::sqrt(dx * dx + dy * dy);
        double delta = 1.0 - r * inv_sigma;
        if constexpr (S == Sides::single) delta = delta > 0.0 ? delta : 0.0;
        double m;  // |δ|^α with the sign of δ
        if constexpr (E == Exponent::linear) {
            m = delta;
        } else if constexpr (E == Exponent::hertz) {
            m = delta * std::sqrt(std::abs(delta));
        } else {
            m = std::copysign(std::pow(std::abs(delta), alpha), delta);
        }
        const double f = epsilon * inv_sigma * m;  // −dV/dr
        const double fr = f / r;
        fx[k] = fr * dx;
        fy[k] = fr * dy;
        if constexpr (Stats) {
            energy[k] = epsilon / (alpha + 1.0) * m * delta;
            virial[k] = f * r;
            magnitude[k] = std::abs(f);
        }
    }
}

struct PairArrays {
    std::vector<std::uint32_t> i, j;
    std::vector<std::int16_t> sx, sy;
};

/// The whole force evaluation: blocks of pair_block, each followed by its scatter.
// (always inlined: the clones of the wrappers below must contain the loops themselves)
template <Exponent E, Sides S, bool Stats>
[[gnu::always_inline]] inline ForceEvaluation evaluate(const PairArrays& pairs, const double* x, const double* diameter,
                                                       double lx, double ly, double alpha, double epsilon,
                                                       double* f) noexcept {
    alignas(64) double fx[block_pairs], fy[block_pairs], en[block_pairs], w[block_pairs], mag[block_pairs];
    ForceEvaluation ev;
    const std::size_t np = pairs.i.size();
    for (std::size_t k0 = 0; k0 < np; k0 += block_pairs) {
        const std::size_t count = std::min(block_pairs, np - k0);
        const std::uint32_t* pi = pairs.i.data() + k0;
        const std::uint32_t* pj = pairs.j.data() + k0;
        pair_block<E, S, Stats>(pi, pj, pairs.sx.data() + k0, pairs.sy.data() + k0, x, diameter, lx, ly, alpha, epsilon,
                                count, fx, fy, en, w, mag);
        for (std::size_t k = 0; k < count; ++k) {
            const std::size_t a = 2 * std::size_t(pi[k]), b = 2 * std::size_t(pj[k]);
            f[a] += fx[k];
            f[a + 1] += fy[k];
            f[b] -= fx[k];
            f[b + 1] -= fy[k];
        }
        if constexpr (Stats) {
            for (std::size_t k = 0; k < count; ++k) {
                ev.energy += en[k];
                ev.virial += w[k];
                ev.force_sum += mag[k];
                ev.interacting += mag[k] != 0.0 ? 1u : 0u;
            }
        }
    }
    return ev;
}

// One clone per instruction set, chosen when the library is loaded.
#define JAMVIB_FIRE_CLONES __attribute__((target_clones("arch=icelake-server", "avx2", "default")))
#define JAMVIB_FIRE_EVALUATE(NAME, E, S, STATS)                                                               \
    JAMVIB_FIRE_CLONES ForceEvaluation NAME(const PairArrays& pairs, const double* x, const double* diameter, \
                                            double lx, double ly, double alpha, double epsilon, double* f) {  \
        return evaluate<E, S, STATS>(pairs, x, diameter, lx, ly, alpha, epsilon, f);                          \
    }
JAMVIB_FIRE_EVALUATE(linear_single, Exponent::linear, Sides::single, false)
JAMVIB_FIRE_EVALUATE(linear_single_stats, Exponent::linear, Sides::single, true)
JAMVIB_FIRE_EVALUATE(linear_double, Exponent::linear, Sides::double_sided, false)
JAMVIB_FIRE_EVALUATE(linear_double_stats, Exponent::linear, Sides::double_sided, true)
JAMVIB_FIRE_EVALUATE(hertz_single, Exponent::hertz, Sides::single, false)
JAMVIB_FIRE_EVALUATE(hertz_single_stats, Exponent::hertz, Sides::single, true)
JAMVIB_FIRE_EVALUATE(hertz_double, Exponent::hertz, Sides::double_sided, false)
JAMVIB_FIRE_EVALUATE(hertz_double_stats, Exponent::hertz, Sides::double_sided, true)
#undef JAMVIB_FIRE_EVALUATE

// The vector work of one FIRE step over the disks [b, e) of one thread's part, in two passes
// (sums; kick, mixing and drift with F zeroed), so that a step streams the arrays fewer times
// (docs/design.md, "FIRE"). Free functions on restrict pointers, cloned per instruction set:
// as lambdas over std::vectors they compile to scalar loops (the data pointers reloaded at
// every element). General: fixed disks, masses other than 1 or disks left out of the
// convergence check; otherwise none of the mask, 1/m and check arrays is read.

/// What one step needs from the forces of the last evaluation: F·v, |v|², Σ F·v/m, Σ |F/m|²,
/// |F|², max |v_k| over components and the largest squared force of a checked disk.
struct StepSums {
    double power = 0, vv = 0, fv_m = 0, ff_m2 = 0, ff = 0, v_max = 0, f2_max = 0;
};

/// The sums of StepSums over [b, e); with General, the forces on fixed degrees of freedom
/// are zeroed first (mask).
template <bool General>
[[gnu::always_inline]] inline StepSums step_sums(double* __restrict f, const double* __restrict v,
                                                 const double* __restrict mask, const double* __restrict inverse_mass,
                                                 const double* __restrict checked, std::size_t b,
                                                 std::size_t e) noexcept {
    double power = 0, vv = 0, fv_m = 0, ff_m2 = 0, ff = 0, v_max = 0, f2_max = 0;
#pragma omp simd reduction(+ : power, vv, fv_m, ff_m2, ff) reduction(max : v_max, f2_max)
    for (std::size_t i = b; i < e; ++i) {
        double fx = f[2 * i], fy = f[2 * i + 1];
        if constexpr (General) {
            fx *= mask[2 * i];
            fy *= mask[2 * i + 1];
            f[2 * i] = fx;
            f[2 * i + 1] = fy;
        }
        const double vx = v[2 * i], vy = v[2 * i + 1];
        const double fv = fx * vx + fy * vy, f2 = fx * fx + fy * fy;
        power += fv;
        vv += vx * vx + vy * vy;
        ff += f2;
        v_max = std::max(v_max, std::max(std::abs(vx), std::abs(vy)));
        if constexpr (General) {
            const double mx = inverse_mass[2 * i], my = inverse_mass[2 * i + 1];
            fv_m += fx * vx * mx + fy * vy * my;
            ff_m2 += fx * fx * mx * mx + fy * fy * my * my;
            f2_max = std::max(f2_max, checked[i] * f2);
        } else {
            fv_m += fv;
            ff_m2 += f2;
            f2_max = std::max(f2_max, f2);
        }
    }
    return {power, vv, fv_m, ff_m2, ff, v_max, f2_max};
}

/// The update of one step over [b, e): the kick v' = carry·v + dt F/m (carry 0 after an uphill
/// step, whose velocities are dropped), FIRE's mixing v'' = keep·v' + mix F, and the drift
/// x ← s_after (s_before (x − back·v) + dt v'') (back = dt/2: the uphill half step back; s: the
/// barostat's affine scalings before and after the drift, 1 without it); F is zeroed for the
/// next evaluation. Returns max |v''_k| over components.
template <bool General>
[[gnu::always_inline]] inline double step_update(double* __restrict x, double* __restrict v, double* __restrict f,
                                                 const double* __restrict inverse_mass, double carry, double keep,
                                                 double mix, double dt, double back, double s_before, double s_after,
                                                 std::size_t b, std::size_t e) noexcept {
    double v_max = 0.0;
#pragma omp simd reduction(max : v_max)
    for (std::size_t k = 2 * b; k < 2 * e; ++k) {
        const double im = General ? inverse_mass[k] : 1.0;
        const double kicked = carry * v[k] + dt * f[k] * im;
        const double mixed = keep * kicked + mix * f[k];
        x[k] = s_after * (s_before * (x[k] - back * v[k]) + dt * mixed);
        v[k] = mixed;
        f[k] = 0.0;
        v_max = std::max(v_max, std::abs(mixed));
    }
    return v_max;
}

JAMVIB_FIRE_CLONES StepSums step_sums_uniform(double* f, const double* v, std::size_t b, std::size_t e) noexcept {
    return step_sums<false>(f, v, nullptr, nullptr, nullptr, b, e);
}
JAMVIB_FIRE_CLONES StepSums step_sums_general(double* f, const double* v, const double* mask,
                                              const double* inverse_mass, const double* checked, std::size_t b,
                                              std::size_t e) noexcept {
    return step_sums<true>(f, v, mask, inverse_mass, checked, b, e);
}
JAMVIB_FIRE_CLONES double step_update_uniform(double* x, double* v, double* f, double carry, double keep, double mix,
                                              double dt, double back, double s_before, double s_after, std::size_t b,
                                              std::size_t e) noexcept {
    return step_update<false>(x, v, f, nullptr, carry, keep, mix, dt, back, s_before, s_after, b, e);
}
JAMVIB_FIRE_CLONES double step_update_general(double* x, double* v, double* f, const double* inverse_mass, double carry,
                                              double keep, double mix, double dt, double back, double s_before,
                                              double s_after, std::size_t b, std::size_t e) noexcept {
    return step_update<true>(x, v, f, inverse_mass, carry, keep, mix, dt, back, s_before, s_after, b, e);
}
#undef JAMVIB_FIRE_CLONES

/// Forces of the renumbered packing \p q with its own Verlet list (single-sided) or its
/// reference network (double-sided). The disks are cut into the team's T contiguous parts
/// (ThreadTeam::range) and the pairs kept in T + 1 sets: set t has both disks in part t, set
/// T the few that cross (the disks are in row-major cell order, so only the rows of cells at
/// the part boundaries cross); sets 0 … T − 1 write disjoint force ranges and run on the T
/// threads, the crossing pairs after them.
class FireForces {
public:
    FireForces(const Packing& q, const PairLaw& law, ThreadTeam& team)
        : q_(q),
          law_(law),
          team_(team),
          part_of_(q.size()),
          sets_(team.size() + 1),
          sigma_max_(q.diameter.empty() ? 0.0 : *std::max_element(q.diameter.begin(), q.diameter.end())) {
        for (unsigned t = 0; t < team.size(); ++t) {
            const auto [b, e] = team.range(q.size(), t);
            std::fill(part_of_.begin() + std::ptrdiff_t(b), part_of_.begin() + std::ptrdiff_t(e), t);
        }
    }

    /// The index of the crossing set.
    [[nodiscard]] unsigned crossing() const noexcept { return team_.size(); }

    void build(const double* x) {
        const std::vector<Pair> pairs =
            law_.sides == Sides::single ? find_pairs(q_, x, skin_, team_) : network_pairs(q_, x);
        for (PairArrays& set : sets_) {  // (capacity kept: a rebuild reuses the last one's memory)
            set.i.clear();
            set.j.clear();
            set.sx.clear();
            set.sy.clear();
        }
        for (const Pair& pr : pairs) {
            const unsigned set = part_of_[pr.i] == part_of_[pr.j] ? part_of_[pr.i] : crossing();
            sets_[set].i.push_back(pr.i);
            sets_[set].j.push_back(pr.j);
            sets_[set].sx.push_back(pr.sx);
            sets_[set].sy.push_back(pr.sy);
        }
        reference_.assign(x, x + 2 * q_.size());
        steps_since_build_ = 0;
        moved_bound_ = 0.0;
        scale_ = 1.0;
        scale_step_ = 1.0;
    }

    [[nodiscard]] double skin() const noexcept { return skin_; }

    /// The box and every position were scaled by \p s (the barostat's affine step).
    void scaled(double s) {
        scale_ *= s;
        scale_step_ *= s;
    }

    /// The positions changed by at most \p step_bound per disk since the last call, besides
    /// the affine scalings reported by scaled(): rebuild the list once the accumulated bound,
    /// and then the true largest displacement from the scaled build positions, exceed what
    /// the skin allows. With x = S·X + u (X at the build, S the scaling since), a pair outside
    /// the list was farther than σ + skin at the build and is still beyond σ while
    /// 2 max|u| < S·skin − (1 − S)⁺σ_max. O(1) per step until the bound is reached. Returns
    /// whether the list was rebuilt.
    ///
    /// A rebuild costs as much as ~10 force evaluations, so
    /// where the list lasts fewer than 20 steps (the first thousands of steps of a quench from
    /// random positions: every ~5 steps at the minimum skin) the next one gets a 1.5× larger
    /// skin, up to max_fire_skin, and where it lasts more than 200, a 1.5× smaller one, down
    /// to fire_skin. The pairs, and so the forces, do not depend on the skin.
    bool moved(double step_bound, const double* x) {
        if (law_.sides != Sides::single) return false;
        ++steps_since_build_;
        moved_bound_ = moved_bound_ * std::max(scale_step_, 1.0) + step_bound;
        scale_step_ = 1.0;
        const double allowance = 0.5 * (std::min(scale_, 1.0) * skin_ - std::max(0.0, 1.0 - scale_) * sigma_max_);
        if (moved_bound_ <= allowance) return false;
        double largest = 0.0;
        for (std::size_t i = 0; i < q_.size(); ++i) {
            const double dx = x[2 * i] - scale_ * reference_[2 * i], dy = x[2 * i + 1] - scale_ * reference_[2 * i + 1];
            largest = std::max(largest, dx * dx + dy * dy);
        }
        largest = std::sqrt(largest);
        if (largest > allowance) {
            if (steps_since_build_ < 20) skin_ = std::min(1.5 * skin_, max_fire_skin);
            else if (steps_since_build_ > 200) skin_ = std::max(skin_ / 1.5, fire_skin);
            build(x);
            return true;
        }
        moved_bound_ = largest;
        return false;
    }

    /// Adds the forces of pair set \p set at x to f; energy, virial and pair statistics
    /// only if \p stats.
    ForceEvaluation add(unsigned set, const double* x, double* f, bool stats) const {
        const PairArrays& pr = sets_[set];
        const double* d = q_.diameter.data();
        const double lx = q_.box.edges[0], ly = q_.box.edges[1], a = law_.alpha, e = law_.epsilon;
        const bool single = law_.sides == Sides::single;
        if (a == 1.0) {
            if (single)
                return stats ? linear_single_stats(pr, x, d, lx, ly, a, e, f)
                             : linear_single(pr, x, d, lx, ly, a, e, f);
            return stats ? linear_double_stats(pr, x, d, lx, ly, a, e, f) : linear_double(pr, x, d, lx, ly, a, e, f);
        }
        if (a == 1.5) {
            if (single)
                return stats ? hertz_single_stats(pr, x, d, lx, ly, a, e, f) : hertz_single(pr, x, d, lx, ly, a, e, f);
            return stats ? hertz_double_stats(pr, x, d, lx, ly, a, e, f) : hertz_double(pr, x, d, lx, ly, a, e, f);
        }
        // General α: pow() per pair, statistics always (they cost little next to it).
        if (single) return evaluate<Exponent::general, Sides::single, true>(pr, x, d, lx, ly, a, e, f);
        return evaluate<Exponent::general, Sides::double_sided, true>(pr, x, d, lx, ly, a, e, f);
    }

    /// Pair set \p set's part of curvature_bound(): adds each pair's b/√(m_i m_j) + b/m_i to
    /// the rows of its two disks in \p row ([N], which sets 0 … T − 1 touch in disjoint parts).
    void add_curvature_rows(unsigned set, const double* x, const double* inverse_mass, double* row) const {
        const PairArrays& pr = sets_[set];
        for (std::size_t k = 0; k < pr.i.size(); ++k) {
            const std::size_t a = pr.i[k], b = pr.j[k];
            const double dx = x[2 * a] - x[2 * b] + pr.sx[k] * q_.box.edges[0];
            const double dy = x[2 * a + 1] - x[2 * b + 1] + pr.sy[k] * q_.box.edges[1];
            const double r = std::sqrt(dx * dx + dy * dy);
            if (!(r < q_.sigma(a, b)) && law_.sides == Sides::single) continue;  // (no force, no stiffness)
            const PairTerms t = evaluate_pair(law_, r, q_.sigma(a, b));
            const double norm = std::max(std::abs(t.stiffness), r > 0.0 ? std::abs(t.force) / r : 0.0);
            if (!(norm > 0.0)) continue;
            const double ia = inverse_mass[2 * a], ib = inverse_mass[2 * b], cross = std::sqrt(ia * ib);
            row[a] += norm * (ia + cross);
            row[b] += norm * (ib + cross);
        }
    }

    /// An upper bound on the largest eigenvalue of the mass-weighted Hessian M^(-1/2) H M^(-1/2)
    /// at x, by Gershgorin's theorem on its 2 × 2 blocks: every pair block V″ n̂n̂ᵀ + (V′/r)(I − n̂n̂ᵀ)
    /// has 2-norm b = max(|V″|, |V′/r|), and it enters row i once off the diagonal (b/√(m_i m_j))
    /// and once in the diagonal block (b/m_i). 0 without interacting pairs. Sets 0 … T − 1 on
    /// the team (at every rebuild: ~1/6 of an N = 1e6 quench's first thousands of steps on
    /// one thread), the crossing pairs after them.
    [[nodiscard]] double curvature_bound(const double* x, const std::vector<double>& inverse_mass) {
        row_.assign(q_.size(), 0.0);
        auto part = [&](unsigned t) { add_curvature_rows(t, x, inverse_mass.data(), row_.data()); };
        team_.run(part);
        add_curvature_rows(crossing(), x, inverse_mass.data(), row_.data());
        return *std::max_element(row_.begin(), row_.end());
    }

private:
    const Packing& q_;
    PairLaw law_;
    ThreadTeam& team_;
    std::vector<unsigned> part_of_;  ///< disk → its part
    std::vector<PairArrays> sets_;
    double sigma_max_;
    std::vector<double> reference_;
    std::vector<double> row_;  ///< curvature_bound()'s Gershgorin row sums
    double skin_ = fire_skin;
    std::size_t steps_since_build_ = 0;
    double moved_bound_ = 0.0;
    double scale_ = 1.0;       ///< affine scaling since the build
    double scale_step_ = 1.0;  ///< affine scaling since the last moved()
};

/// Disks from which FIRE runs on more than one thread (and from which each further thread
/// needs another half of this; detail::threads_for): below ~1e4 disks a step takes < 100 µs
/// and the four hand-offs per step (~1 µs each) start to count (docs/design.md, "Threads").
constexpr std::size_t threaded_from_n = 20000;

/// The renumbered packing (disks in spatial_order): what the pair search and the network need.
Packing renumbered(const Packing& p, const std::vector<std::uint32_t>& order) {
    const std::size_t n = p.size();
    std::vector<std::uint32_t> rank(n);
    for (std::size_t k = 0; k < n; ++k) rank[order[k]] = std::uint32_t(k);
    Packing q;
    q.box = p.box;
    q.diameter.resize(n);
    q.position.resize(2 * n);
    q.contacts.reserve(p.contacts.size());
    for (const Contact& c : p.contacts) {
        const std::int64_t a = rank[std::size_t(c[0])], b = rank[std::size_t(c[1])];
        q.contacts.push_back({std::min(a, b), std::max(a, b)});
    }
    for (std::size_t k = 0; k < n; ++k) {
        q.diameter[k] = p.diameter[order[k]];
        q.position[2 * k] = p.position[2 * order[k]];
        q.position[2 * k + 1] = p.position[2 * order[k] + 1];
    }
    return q;
}

/// One FIRE 2.0 minimization (fire() below): the renumbered state, its forces, the time
/// step and the barostat, with one method per phase of a step.
class FireRun {
public:
    FireRun(Packing& p, const PairLaw& law, const std::vector<std::int8_t>& movable, bool skip_rattlers_in_check,
            const MinimizeOptions& opt, double target_pressure)
        : p_(p),
          law_(law),
          opt_(opt),
          target_pressure_(target_pressure),
          barostat_(target_pressure > 0.0),
          n_(p.size()),
          mobile_disks_(double(p.mobile_count())),
          order_(spatial_order(p)),
          q_(renumbered(p, order_)),
          // T parts: the disks of the team's ranges; one part below threaded_from_n.
          team_(threads_for(n_, opt.threads, threaded_from_n)),
          parts_(team_.size()),
          forces_(q_, law, team_),
          debug_(log_enabled(LogLevel::debug, "fire")) {
        part_ev_.resize(parts_);
        sums_part_.resize(parts_);
        v_max_part_.assign(parts_, 0.0);
        load_state(movable, skip_rattlers_in_check);
        forces_.build(x_.data());
        ev_ = compute(true);
        choose_time_steps();
        // The barostat (target_pressure > 0): the box edge is one more degree of freedom, its
        // log-strain ε = ln(L/L₀) with mass M = Σ m_i σ_i² (each disk's affine displacement of
        // the order of its diameter, so the box mode has a frequency of the order of the
        // disks'), and FIRE minimizes the enthalpy U + P*·A. Its generalized force is
        // −dH/dε = Σ F_ij r_ij − 2 A P* = 2A (P − P*) (the virial pressure of summarize()).
        // In mass-weighted form (w = √M ε̇, g = −dH/dε / √M) it enters FIRE's power and mixing
        // like one more unit-mass coordinate.
        double box_mass = 0.0;
        if (barostat_)
            for (std::size_t i = 0; i < n_; ++i) box_mass += p.mass[i] * p.diameter[i] * p.diameter[i];
        box_root_mass_ = std::sqrt(box_mass);  // (used only with the barostat)
        box_g_ = box_force(ev_);
        // The two passes of one step (step_sums, step_update) split over the two parts,
        // partial results per part. Uniform: every disk movable, of mass 1 and checked.
        uniform_ = !skip_rattlers_in_check;
        for (std::size_t i = 0; i < n_ && uniform_; ++i) uniform_ = movable[i] && p.mass[i] == 1.0;
        started_ = Clock::now();
    }
    FireRun(const FireRun&) = delete;
    FireRun& operator=(const FireRun&) = delete;

    FireOutcome run(double target_relative) {
        FireOutcome out;
        for (std::size_t step = 0; step < opt_.max_fire_steps; ++step) {
            const StepSums sums = step_sums();
            if (step % check_interval == 0) {
                const Check c = check(step, sums, target_relative);
                if (c == Check::converged) {
                    out.converged = true;
                    break;
                }
                if (c == Check::unjammed) {
                    out.unjammed = true;
                    break;
                }
            }
            advance(step, adapt(step, sums));
            out.steps = step + 1;
        }
        if (debug_) trace(out.steps, last_relative_);
        write_back();
        return out;
    }

private:
    using Clock = std::chrono::steady_clock;
    enum class Check { go_on, converged, unjammed };

    // Per degree of freedom: 1/m and a 0/1 mask of the movable ones (so the updates have no
    // branch); per disk: 1 where the convergence check looks.
    void load_state(const std::vector<std::int8_t>& movable, bool skip_rattlers_in_check) {
        x_.resize(2 * n_);
        v_.assign(2 * n_, 0.0);
        f_.resize(2 * n_);
        inverse_mass_.resize(2 * n_);
        mask_.resize(2 * n_);
        checked_.resize(n_);
        for (std::size_t k = 0; k < n_; ++k) {
            const std::size_t old = order_[k];
            const bool moves = movable[old] != 0;
            const bool looked_at = moves && !(skip_rattlers_in_check && p_.rattler[old]);
            checked_[k] = looked_at ? 1.0 : 0.0;
            for (int d = 0; d < 2; ++d) {
                x_[2 * k + d] = p_.position[2 * old + d];
                mask_[2 * k + d] = moves ? 1.0 : 0.0;
                inverse_mass_[2 * k + d] = moves ? 1.0 / p_.mass[old] : 0.0;
            }
        }
    }

    // Time step: a fraction of the stability limit 2/√λ_max (λ_max bounded from the current
    // pairs), refreshed when the list is rebuilt, since contacts close and open and α ≠ 1
    // stiffnesses change with the overlaps. Without contacts: six linear contacts on the
    // lightest, smallest disk. (FIRE 2.0's dt_max = 10 dt0 ratio.) The bound is loose (dt_max
    // about half the true limit), but a tighter one does not help: FIRE's uphill test reacts
    // to the stiffest modes' oscillation well below the linear stability limit, so quenches
    // restart far more often and converge later (docs/design.md, "FIRE").
    void choose_time_steps() {
        double lightest = 1e300, smallest = 1e300;
        for (double m : p_.mass) lightest = std::min(lightest, m);
        for (double d : p_.diameter) smallest = std::min(smallest, d);
        lambda_free_ = 12.0 * law_.epsilon * std::max(1.0, law_.alpha) / (smallest * smallest * lightest);
        dt_max_ = stable_step();
        dt0_ = 0.1 * dt_max_;
        dt_min_ = 0.02 * dt0_;
        dt_ = dt0_;
        a_ = a_start;
    }
    double stable_step() {
        double lambda = forces_.curvature_bound(x_.data(), inverse_mass_);
        if (!(lambda > 0.0) || !std::isfinite(lambda)) lambda = lambda_free_;
        lambda = std::clamp(lambda, 1e-12 * lambda_free_, 1e6 * lambda_free_);
        return opt_.fire_dt * 2.0 / std::sqrt(lambda);
    }

    // Forces at x added to f (zero: as constructed, then zeroed by each step's update pass),
    // statistics if \p stats: parts 0 and 1 on their threads, then the crossing pairs.
    ForceEvaluation compute(bool stats) {
        want_stats_ = stats;
        auto force_phase = [this](unsigned t) { part_ev_[t] = forces_.add(t, x_.data(), f_.data(), want_stats_); };
        team_.run(force_phase);
        ForceEvaluation ev = forces_.add(forces_.crossing(), x_.data(), f_.data(), stats);
        for (const ForceEvaluation& e : part_ev_) {
            ev.energy += e.energy;
            ev.virial += e.virial;
            ev.force_sum += e.force_sum;
            ev.interacting += e.interacting;
        }
        return ev;
    }

    double box_force(const ForceEvaluation& e) const {
        return barostat_ ? (e.virial - 2.0 * q_.box.area() * target_pressure_) / box_root_mass_ : 0.0;
    }

    // The first pass of a step: its sums over the parts, combined in part order (so a run
    // is reproducible for a given number of threads).
    StepSums step_sums() {
        auto sums_phase = [this](unsigned t) {
            const auto [b, e] = team_.range(n_, t);
            sums_part_[t] = uniform_ ? step_sums_uniform(f_.data(), v_.data(), b, e)
                                     : step_sums_general(f_.data(), v_.data(), mask_.data(), inverse_mass_.data(),
                                                         checked_.data(), b, e);
        };
        team_.run(sums_phase);
        StepSums sums = sums_part_[0];
        for (unsigned t = 1; t < parts_; ++t) {
            sums.power += sums_part_[t].power;
            sums.vv += sums_part_[t].vv;
            sums.fv_m += sums_part_[t].fv_m;
            sums.ff_m2 += sums_part_[t].ff_m2;
            sums.ff += sums_part_[t].ff;
            sums.v_max = std::max(sums.v_max, sums_part_[t].v_max);
            sums.f2_max = std::max(sums.f2_max, sums_part_[t].f2_max);
        }
        return sums;
    }

    // Every check_interval steps: converged (the relative residual, and with the barostat the
    // pressure, within the target), unjammed (the energy per mobile disk below the option's
    // threshold), or go on (with the progress callback every 4096 steps).
    Check check(std::size_t step, const StepSums& sums, double target_relative) {
        const double largest = std::sqrt(sums.f2_max);
        const double mean = ev_.interacting ? ev_.force_sum / double(ev_.interacting) : 0.0;
        const double relative = mean > 0.0 ? largest / mean : 0.0;
        last_relative_ = relative;
        if (debug_ && step % 4096 == 0) trace(step, relative);
        const double pressure = barostat_ ? ev_.virial / (2.0 * q_.box.area()) : 0.0;
        const bool pressure_met =
            !barostat_ || std::abs(pressure - target_pressure_) <= target_relative * target_pressure_;
        if ((relative < target_relative || largest == 0.0) && pressure_met) return Check::converged;
        if (opt_.unjammed_energy_per_particle > 0 && ev_.energy < opt_.unjammed_energy_per_particle * mobile_disks_)
            return Check::unjammed;
        if (opt_.progress && step % 4096 == 0) opt_.progress(step, ev_.energy, relative);
        return Check::go_on;
    }

    // FIRE's adaptation from the power F·v: downhill, the time step grows and the mixing
    // fades after n_delay steps; uphill, half a step back, the velocities dropped (FIRE 2.0's
    // correction). Sets the coefficients of the update pass; returns the bound on any disk's
    // displacement from the half step back.
    double adapt(std::size_t step, const StepSums& sums) {
        double step_bound = 0.0;
        const bool uphill = !(sums.power + box_g_ * box_w_ > 0.0);
        s_before_ = 1.0;
        if (!uphill) {
            if (++n_pos_ > n_delay) {
                dt_ = std::min(dt_ * f_inc, dt_max_);
                a_ *= f_a;
            }
        } else {
            n_pos_ = 0;
            ++restarts_;
            if (step > n_delay) dt_ = std::max(dt_ * f_dec, dt_min_);
            a_ = a_start;
            step_bound += std::sqrt(2.0) * 0.5 * dt_ * sums.v_max;
            if (barostat_) {
                s_before_ = std::exp(-0.5 * dt_ * box_w_ / box_root_mass_);
                box_w_ = 0.0;
            }
        }
        carry_ = uphill ? 0.0 : 1.0;
        back_ = uphill ? 0.5 * dt_ : 0.0;
        // |v'|² of the kicked velocities v' = carry·v + dt F/m, from the sums (no pass of its own).
        const double kicked_vv = std::max(0.0, carry_ * (sums.vv + 2.0 * dt_ * sums.fv_m) + dt_ * dt_ * sums.ff_m2);
        box_w_ += dt_ * box_g_;
        const double vv = kicked_vv + box_w_ * box_w_, ff = sums.ff + box_g_ * box_g_;
        mix_ = ff > 0 ? a_ * std::sqrt(vv / ff) : 0.0;
        keep_ = 1.0 - a_;
        s_after_ = 1.0;
        if (barostat_) {
            box_w_ = (1.0 - a_) * box_w_ + mix_ * box_g_;
            s_after_ = std::exp(dt_ * box_w_ / box_root_mass_);
        }
        return step_bound;
    }

    // The second pass (kick, mixing, drift), the barostat's scaling of the box, the neighbour
    // list (rebuilt, with a new time-step bound, once the disks moved beyond the skin) and
    // the forces at the new positions.
    void advance(std::size_t step, double step_bound) {
        auto update_phase = [this](unsigned t) {
            const auto [b, e] = team_.range(n_, t);
            v_max_part_[t] = uniform_ ? step_update_uniform(x_.data(), v_.data(), f_.data(), carry_, keep_, mix_, dt_,
                                                            back_, s_before_, s_after_, b, e)
                                      : step_update_general(x_.data(), v_.data(), f_.data(), inverse_mass_.data(),
                                                            carry_, keep_, mix_, dt_, back_, s_before_, s_after_, b, e);
        };
        team_.run(update_phase);
        step_bound += std::sqrt(2.0) * dt_ * *std::max_element(v_max_part_.begin(), v_max_part_.end());
        if (barostat_) {
            for (const double scaling : {s_before_, s_after_}) {
                q_.box.edges[0] *= scaling;
                q_.box.edges[1] *= scaling;
                forces_.scaled(scaling);
            }
        }
        const Clock::time_point before_move = debug_ ? Clock::now() : Clock::time_point{};
        if (forces_.moved(step_bound, x_.data())) {
            dt_max_ = stable_step();
            dt_ = std::min(dt_, dt_max_);
            ++rebuilds_;
        }
        if (debug_) rebuild_seconds_ += std::chrono::duration<double>(Clock::now() - before_move).count();
        ev_ = compute(barostat_ || (step + 1) % check_interval == 0);
        box_g_ = box_force(ev_);
    }

    // Log topic "fire": every 4096 steps and at the end, the residual, the time step and the
    // seconds spent in neighbour-list rebuilds (with the time-step bound) against all.
    void trace(std::size_t step, double relative) const {
        JAMVIB_LOG_DEBUG("fire",
                         "fire %zu: N %zu (mobile %.0f) rel %.3e E/N_mobile %.9e dt/dt_max %.3f restarts %zu rebuilds "
                         "%zu (%.2f s, skin %.3f) of %.2f s",
                         step, n_, mobile_disks_, relative, ev_.energy / mobile_disks_, dt_ / dt_max_, restarts_,
                         rebuilds_, rebuild_seconds_, forces_.skin(),
                         std::chrono::duration<double>(Clock::now() - started_).count());
    }

    // The box and the positions back in the packing's own numbering.
    void write_back() {
        p_.box.edges = q_.box.edges;
        for (std::size_t k = 0; k < n_; ++k) {
            p_.position[2 * std::size_t(order_[k])] = x_[2 * k];
            p_.position[2 * std::size_t(order_[k]) + 1] = x_[2 * k + 1];
        }
    }

    // FIRE 2.0's parameters (Guénolé et al.).
    static constexpr double f_inc = 1.1, f_dec = 0.5, a_start = 0.25, f_a = 0.99;
    static constexpr std::size_t n_delay = 20;

    Packing& p_;
    const PairLaw& law_;
    const MinimizeOptions& opt_;
    const double target_pressure_;
    const bool barostat_;
    const std::size_t n_;
    const double mobile_disks_;  ///< the N of the energy per particle
    const std::vector<std::uint32_t> order_;
    Packing q_;
    ThreadTeam team_;
    const unsigned parts_;
    FireForces forces_;
    const bool debug_;
    std::vector<double> x_, v_, f_, inverse_mass_, mask_, checked_;
    bool uniform_ = true;
    std::vector<ForceEvaluation> part_ev_;
    bool want_stats_ = true;
    ForceEvaluation ev_;
    double lambda_free_ = 0.0, dt_max_ = 0.0, dt0_ = 0.0, dt_min_ = 0.0, dt_ = 0.0, a_ = 0.0;
    std::size_t n_pos_ = 0;
    double box_root_mass_ = 0.0, box_w_ = 0.0, box_g_ = 0.0;  ///< √M, √M ε̇ and the box's force
    std::vector<StepSums> sums_part_;
    std::vector<double> v_max_part_;
    double carry_ = 1.0, keep_ = 1.0, mix_ = 0.0, back_ = 0.0, s_before_ = 1.0, s_after_ = 1.0;
    Clock::time_point started_;
    double rebuild_seconds_ = 0.0;
    std::size_t rebuilds_ = 0, restarts_ = 0;
    double last_relative_ = 0.0;
};

}  // namespace

FireOutcome fire(Packing& p, const PairLaw& law, const std::vector<std::int8_t>& movable, double target_relative,
                 bool skip_rattlers_in_check, const MinimizeOptions& opt, double target_pressure) {
    if (p.size() == 0) return {};
    JAMVIB_ASSERT(movable.size() == p.size());
    if (target_pressure > 0.0) {
        JAMVIB_VERIFY(p.box.periodic, "minimize: a target pressure needs a periodic box");
        JAMVIB_VERIFY(std::all_of(movable.begin(), movable.end(), [](std::int8_t m) { return m != 0; }),
                      "minimize: a target pressure needs every disk movable (no fixed disks)");
    }
    FireRun run(p, law, movable, skip_rattlers_in_check, opt, target_pressure);
    return run.run(target_relative);
}

}  // namespace jamvib::detail
