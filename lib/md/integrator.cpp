// Velocity-Verlet NVE integration of displacements from an MS packing with a force kernel
// specialised at compile time on exponent, sidedness and mass weighting (STYLE rule 4).
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define JAMVIB_MD_AVX512 1
#endif

#include "core/neighbor_scan.hpp"
#include "core/thread_policy.hpp"
#include "core/thread_team.hpp"
#include "jamvib/error.hpp"
#include "jamvib/md.hpp"
#include "jamvib/neighbors.hpp"

namespace jamvib {

namespace {

enum class Exponent { linear, hertz, general };

/// One interacting pair as the hot loop sees it: the reference separation d⁰ = ξ⁰_i − ξ⁰_j
/// (with its periodic image), its length r0 and overlap δ0 = 1 − r0/σ (both from the
/// extended-precision positions), and the law's constants; 56 bytes.
struct MdPair {
    std::uint32_t i, j;
    double dx0, dy0;
    double inv_sigma;  // 1/σ_ij
    double coef;       // ε/σ_ij: |F| = coef · |δ|^α
    double r0, delta0;
};

/// Reference data of a pair used off the hot path (energies, contacts).
struct PairReference {
    double r0;      // |d⁰|
    double delta0;  // 1 − r0/σ
    bool nonrattler;
};

/// Force magnitude divided by r for one pair: the only place the law enters. \p d⁰·Δu and
/// |Δu|² give the overlap as δ = δ0 − (r − r0)/σ with r − r0 = (2 d⁰·Δu + |Δu|²)/(r + r0):
/// no cancellation, so the perturbation force keeps its relative precision when
/// |Δu| ≪ |d⁰| (forming 1 − r/σ from r = |d⁰ + Δu| would leave it only ~1e-16/|Δu|, and
/// that non-conservative rounding showed as an energy drift of 3e-7 per 1e6 steps at E/N = 1e-16).
template <Exponent E, Sides S>
inline double force_over_r(double r2, double d0_dot_u, double u2, const MdPair& p, double alpha) noexcept {
    const double inv_r = 1.0 / std::sqrt(r2);
    const double r = r2 * inv_r;
    const double dr = (2.0 * d0_dot_u + u2) / (r + p.r0);
    double delta = p.delta0 - dr * p.inv_sigma;
    if constexpr (S == Sides::single) delta = std::max(delta, 0.0);
    if constexpr (E == Exponent::linear) {
        // F/r = coef δ/r: no pow.
        return p.coef * delta * inv_r;
    } else {
        double mag;
        if constexpr (E == Exponent::hertz) {
            mag = delta * std::sqrt(std::abs(delta));
        } else {
            mag = std::copysign(std::pow(std::abs(delta), alpha), delta);
        }
        return p.coef * mag * inv_r;
    }
}

/// The hot loop's pairs as structure of arrays, so the arithmetic of a block vectorizes.
struct PairArrays {
    std::vector<std::uint32_t> i, j;
    std::vector<double> dx0, dy0, inv_sigma, coef, r0, delta0;
    [[nodiscard]] std::size_t size() const noexcept { return i.size(); }
    void clear() {
        i.clear(), j.clear(), dx0.clear(), dy0.clear(), inv_sigma.clear(), coef.clear(), r0.clear(), delta0.clear();
    }
    void reserve(std::size_t m) {
        i.reserve(m), j.reserve(m), dx0.reserve(m), dy0.reserve(m), inv_sigma.reserve(m), coef.reserve(m),
            r0.reserve(m), delta0.reserve(m);
    }
    void push_back(const MdPair& p) {
        i.push_back(p.i), j.push_back(p.j), dx0.push_back(p.dx0), dy0.push_back(p.dy0);
        inv_sigma.push_back(p.inv_sigma), coef.push_back(p.coef), r0.push_back(p.r0), delta0.push_back(p.delta0);
    }
    [[nodiscard]] MdPair operator[](std::size_t k) const {
        return {i[k], j[k], dx0[k], dy0[k], inv_sigma[k], coef[k], r0[k], delta0[k]};
    }
};

/// The pairs \p order[0..) of \p pairs, in that order.
PairArrays gather_pairs(const PairArrays& pairs, const std::vector<std::size_t>& order) {
    PairArrays out;
    const std::size_t m = order.size();
    out.i.resize(m), out.j.resize(m), out.dx0.resize(m), out.dy0.resize(m);
    out.inv_sigma.resize(m), out.coef.resize(m), out.r0.resize(m), out.delta0.resize(m);
    for (std::size_t a = 0; a < m; ++a) {
        const std::size_t k = order[a];
        out.i[a] = pairs.i[k], out.j[a] = pairs.j[k], out.dx0[a] = pairs.dx0[k], out.dy0[a] = pairs.dy0[k];
        out.inv_sigma[a] = pairs.inv_sigma[k], out.coef[a] = pairs.coef[k], out.r0[a] = pairs.r0[k];
        out.delta0[a] = pairs.delta0[k];
    }
    return out;
}

/// Reorders pairs round-robin over their first disk in ascending disk order (every disk's
/// first pair, then every disk's second, ...), so consecutive pairs rarely share a disk and
/// the force scatter's read-modify-writes do not wait on each other through store
/// forwarding, while the first disks of a vector of pairs are neighbours in memory (the
/// Verlet list comes in cell order, which scatters them).
void interleave_pairs(PairArrays& pairs, std::vector<PairReference>& refs) {
    const std::size_t np = pairs.size();
    if (np < 2) return;
    std::uint32_t max_i = 0;
    for (std::uint32_t i : pairs.i) max_i = std::max(max_i, i);
    // Counting sorts (a rebuild of the Verlet list runs this): by first disk, by second
    // within a first disk (insertion sort: a disk has few pairs), then by the rank of a pair
    // among its first disk's; all stable, so pairs of one (i, j) keep their order.
    const std::size_t n = std::size_t(max_i) + 1;
    std::vector<std::size_t> start(n + 1, 0);
    for (std::uint32_t i : pairs.i) ++start[std::size_t(i) + 1];
    for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
    std::vector<std::size_t> by_first(np);
    {
        std::vector<std::size_t> fill(start.begin(), start.end() - 1);
        for (std::size_t k = 0; k < np; ++k) by_first[fill[pairs.i[k]]++] = k;
    }
    std::size_t most = 0;
    for (std::size_t i = 0; i < n; ++i) {
        const std::size_t b = start[i], e = start[i + 1];
        most = std::max(most, e - b);
        for (std::size_t a = b + 1; a < e; ++a) {
            const std::size_t k = by_first[a];
            std::size_t c = a;
            for (; c > b && pairs.j[by_first[c - 1]] > pairs.j[k]; --c) by_first[c] = by_first[c - 1];
            by_first[c] = k;
        }
    }
    std::vector<std::size_t> rank_start(most + 1, 0);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t r = 0; r < start[i + 1] - start[i]; ++r) ++rank_start[r + 1];
    for (std::size_t r = 0; r < most; ++r) rank_start[r + 1] += rank_start[r];
    std::vector<std::size_t> order(np);
    for (std::size_t a = 0; a < np; ++a) {
        const std::size_t k = by_first[a];
        order[rank_start[a - start[pairs.i[k]]]++] = k;
    }
    pairs = gather_pairs(pairs, order);
    std::vector<PairReference> sorted_refs(np);
    for (std::size_t a = 0; a < np; ++a) sorted_refs[a] = refs[order[a]];
    refs = std::move(sorted_refs);
}

/// The pairs of the AVX-512 force pass grouped by an owner disk: group g has 8 lanes, lane
/// q owning disk owner[8g + q], and slots first[g] .. first[g + 1]; entry 8·slot + q is the
/// slot's pair of that owner, seen from it (d⁰ from the other disk to the owner). Lanes
/// with fewer pairs than the group's slots are padded with pairs of zero force (other = owner,
/// coef 0, d⁰ = (1, 0), δ0 = −1).
struct PairGroups {
    std::vector<std::uint32_t> owner;  // [8 G]
    std::vector<std::size_t> first;    // [G + 1]
    std::vector<std::uint32_t> other;  // [8 slots], and the pairs' constants:
    std::vector<double> dx0, dy0, inv_sigma, coef, r0, delta0;
    [[nodiscard]] std::size_t groups() const noexcept { return first.empty() ? 0 : first.size() - 1; }
};

/// Groups the pairs [0, count) of \p pairs. Each pair goes to the disk of the two that owns
/// fewer pairs so far (so the owners' loads are even), the owners sorted by their number of
/// pairs, most first, so that the lanes of a group have nearly the same number of slots.
PairGroups make_groups(const PairArrays& pairs, std::size_t count, std::size_t n) {
    PairGroups g;
    std::vector<std::uint32_t> owned(n, 0);
    std::vector<std::int8_t> owned_by_first(count);
    for (std::size_t k = 0; k < count; ++k) {
        const std::uint32_t i = pairs.i[k], j = pairs.j[k];
        const bool by_i = owned[i] <= owned[j];
        owned_by_first[k] = by_i ? 1 : 0;
        ++owned[by_i ? i : j];
    }
    std::vector<std::size_t> start(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) start[i + 1] = start[i] + owned[i];
    std::vector<std::size_t> of_owner(count), fill(start.begin(), start.end() - 1);
    for (std::size_t k = 0; k < count; ++k) of_owner[fill[owned_by_first[k] ? pairs.i[k] : pairs.j[k]]++] = k;
    // The owners by their number of pairs, most first, in disk order within a number (a
    // counting sort).
    std::uint32_t most = 0;
    for (std::uint32_t c : owned) most = std::max(most, c);
    std::vector<std::size_t> slot_start(std::size_t(most) + 2, 0);
    for (std::uint32_t c : owned)
        if (c > 0) ++slot_start[std::size_t(most - c) + 1];
    for (std::size_t c = 0; c + 1 < slot_start.size(); ++c) slot_start[c + 1] += slot_start[c];
    std::vector<std::uint32_t> owners(slot_start.back());
    for (std::size_t i = 0; i < n; ++i)
        if (owned[i] > 0) owners[slot_start[most - owned[i]]++] = std::uint32_t(i);
    g.first.push_back(0);
    for (std::size_t o = 0; o < owners.size(); o += 8) {
        const std::size_t lanes = std::min<std::size_t>(8, owners.size() - o);
        const std::size_t slots = owned[owners[o]];
        for (std::size_t q = 0; q < 8; ++q) g.owner.push_back(owners[o + (q < lanes ? q : 0)]);
        for (std::size_t slot = 0; slot < slots; ++slot) {
            for (std::size_t q = 0; q < 8; ++q) {
                const std::uint32_t i = owners[o + (q < lanes ? q : 0)];
                if (q < lanes && slot < owned[i]) {
                    const std::size_t k = of_owner[start[i] + slot];
                    const double sign = owned_by_first[k] ? 1.0 : -1.0;
                    g.other.push_back(owned_by_first[k] ? pairs.j[k] : pairs.i[k]);
                    g.dx0.push_back(sign * pairs.dx0[k]);
                    g.dy0.push_back(sign * pairs.dy0[k]);
                    g.inv_sigma.push_back(pairs.inv_sigma[k]);
                    g.coef.push_back(pairs.coef[k]);
                    g.r0.push_back(pairs.r0[k]);
                    g.delta0.push_back(pairs.delta0[k]);
                } else {
                    g.other.push_back(i);
                    g.dx0.push_back(1.0);
                    g.dy0.push_back(0.0);
                    g.inv_sigma.push_back(1.0);
                    g.coef.push_back(0.0);
                    g.r0.push_back(1.0);
                    g.delta0.push_back(-1.0);
                }
            }
        }
        g.first.push_back(g.first.back() + slots);
    }
    return g;
}

constexpr std::size_t block_pairs = 256;

/// Disks from which the integrator runs on more than one thread (and from which each further
/// thread needs another half of this; detail::threads_for): a step hands off twice against
/// 10–50 ns per disk of work, and below this two threads were slower in every law measured
/// (jamvib-bench-md --threads 1,2 --threaded-from 1; docs/design.md, "Threads").
constexpr std::size_t md_threaded_from_n = 10000;

/// Phase 1 of the force loop over one block: gather separations and evaluate F/r · d per
/// pair into (fx, fy). No stores to shared data, so the compiler vectorizes it (with
/// gathers on AVX2/AVX-512; one clone per instruction set, chosen at load time).
template <Exponent E, Sides S>
inline void block_forces_generic(const std::uint32_t* __restrict pi, const std::uint32_t* __restrict pj,
                                 const double* __restrict dx0, const double* __restrict dy0,
                                 const double* __restrict inv_sigma, const double* __restrict coef,
                                 const double* __restrict r0, const double* __restrict delta0,
                                 const double* __restrict u, std::size_t count, double alpha, double* __restrict fx,
                                 double* __restrict fy) noexcept {
    for (std::size_t k = 0; k < count; ++k) {
        const std::size_t a = 2 * std::size_t(pi[k]), b = 2 * std::size_t(pj[k]);
        const double ux = u[a] - u[b], uy = u[a + 1] - u[b + 1];
        const double dx = dx0[k] + ux;
        const double dy = dy0[k] + uy;
        const MdPair p{0, 0, 0.0, 0.0, inv_sigma[k], coef[k], r0[k], delta0[k]};
        const double fr = force_over_r<E, S>(dx * dx + dy * dy, dx0[k] * ux + dy0[k] * uy, ux * ux + uy * uy, p, alpha);
        fx[k] = fr * dx;
        fy[k] = fr * dy;
    }
}

#define JAMVIB_MD_CLONES __attribute__((target_clones("arch=icelake-server", "avx2", "default")))
#define JAMVIB_MD_BLOCK(NAME, E, S)                                                                                    \
    JAMVIB_MD_CLONES void NAME(const std::uint32_t* pi, const std::uint32_t* pj, const double* dx0, const double* dy0, \
                               const double* inv_sigma, const double* coef, const double* r0, const double* delta0,    \
                               const double* u, std::size_t count, double alpha, double* fx, double* fy) {             \
        block_forces_generic<E, S>(pi, pj, dx0, dy0, inv_sigma, coef, r0, delta0, u, count, alpha, fx, fy);            \
    }
JAMVIB_MD_BLOCK(block_linear_single, Exponent::linear, Sides::single)
JAMVIB_MD_BLOCK(block_linear_double, Exponent::linear, Sides::double_sided)
JAMVIB_MD_BLOCK(block_hertz_single, Exponent::hertz, Sides::single)
JAMVIB_MD_BLOCK(block_hertz_double, Exponent::hertz, Sides::double_sided)
#undef JAMVIB_MD_BLOCK

template <Exponent E, Sides S>
inline void block_forces(const std::uint32_t* pi, const std::uint32_t* pj, const double* dx0, const double* dy0,
                         const double* inv_sigma, const double* coef, const double* r0, const double* delta0,
                         const double* u, std::size_t count, double alpha, double* fx, double* fy) {
    if constexpr (E == Exponent::linear && S == Sides::single)
        block_linear_single(pi, pj, dx0, dy0, inv_sigma, coef, r0, delta0, u, count, alpha, fx, fy);
    else if constexpr (E == Exponent::linear)
        block_linear_double(pi, pj, dx0, dy0, inv_sigma, coef, r0, delta0, u, count, alpha, fx, fy);
    else if constexpr (E == Exponent::hertz && S == Sides::single)
        block_hertz_single(pi, pj, dx0, dy0, inv_sigma, coef, r0, delta0, u, count, alpha, fx, fy);
    else if constexpr (E == Exponent::hertz)
        block_hertz_double(pi, pj, dx0, dy0, inv_sigma, coef, r0, delta0, u, count, alpha, fx, fy);
    else block_forces_generic<E, S>(pi, pj, dx0, dy0, inv_sigma, coef, r0, delta0, u, count, alpha, fx, fy);
}

#if JAMVIB_MD_AVX512
// GCC 12's avx512fintrin.h initializes masked intrinsics from _mm512_undefined_pd(), which
// -Wmaybe-uninitialized reports at every inlined use; the values are never read.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
/// (x, y) of the 8 disks \p idx[0..count) of the interleaved array \p a as x and y lanes:
/// one 128-bit load per disk instead of two 8-lane gathers, then one transpose (6 inserts,
/// 2 permutes). Lanes from \p count on are 0.
__attribute__((target("avx512f"), always_inline)) inline void load_xy8(const double* a, const std::uint32_t* idx,
                                                                       std::size_t count, __m512d& x,
                                                                       __m512d& y) noexcept {
    __m128d d[8];
    for (std::size_t q = 0; q < 8; ++q) d[q] = q < count ? _mm_loadu_pd(a + 2 * std::size_t(idx[q])) : _mm_setzero_pd();
    const __m512d lo =
        _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_insertf128_pd(_mm256_castpd128_pd256(d[0]), d[1], 1)),
                           _mm256_insertf128_pd(_mm256_castpd128_pd256(d[2]), d[3], 1), 1);
    const __m512d hi =
        _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_insertf128_pd(_mm256_castpd128_pd256(d[4]), d[5], 1)),
                           _mm256_insertf128_pd(_mm256_castpd128_pd256(d[6]), d[7], 1), 1);
    x = _mm512_permutex2var_pd(lo, _mm512_set_epi64(14, 12, 10, 8, 6, 4, 2, 0), hi);
    y = _mm512_permutex2var_pd(lo, _mm512_set_epi64(15, 13, 11, 9, 7, 5, 3, 1), hi);
}

/// a[2 idx[q] .. +1] += sign · (x_q, y_q) for the lanes q < count, one after another (two
/// lanes may name the same disk).
template <bool Subtract>
__attribute__((target("avx512f"), always_inline)) inline void scatter_xy8(double* a, const std::uint32_t* idx,
                                                                          std::size_t count, __m512d x,
                                                                          __m512d y) noexcept {
    alignas(64) double out[16];
    // out[0..7] = (x, y) of lanes 0,2,4,6; out[8..15] of lanes 1,3,5,7.
    _mm512_store_pd(out, _mm512_unpacklo_pd(x, y));
    _mm512_store_pd(out + 8, _mm512_unpackhi_pd(x, y));
    for (std::size_t q = 0; q < count; ++q) {
        const __m128d g = _mm_load_pd(out + (q & 1) * 8 + (q >> 1) * 2);
        double* t = a + 2 * std::size_t(idx[q]);
        _mm_storeu_pd(t, Subtract ? _mm_sub_pd(_mm_loadu_pd(t), g) : _mm_add_pd(_mm_loadu_pd(t), g));
    }
}

/// The force F = (F/r)·d on the first disk of 8 pairs from Δu = u_first − u_second and the
/// pairs' constants: the overlap formula of force_over_r, δ = δ0 − (2 d⁰·Δu + |Δu|²)/((r + r0) σ),
/// with correctly rounded square root and divisions (the divider runs beside the FMA pipes,
/// so they cost less than Newton-refined estimates: jamvib-bench-md).
template <Exponent E, Sides S>
__attribute__((target("avx512f"), always_inline)) inline void pair_force8(__m512d ux, __m512d uy, __m512d ax,
                                                                          __m512d ay, __m512d r0, __m512d inv_sigma,
                                                                          __m512d delta0, __m512d coef, __m512d& fx,
                                                                          __m512d& fy) noexcept {
    static_assert(E == Exponent::linear || E == Exponent::hertz);
    const __m512d dx = _mm512_add_pd(ax, ux), dy = _mm512_add_pd(ay, uy);
    const __m512d r2 = _mm512_fmadd_pd(dx, dx, _mm512_mul_pd(dy, dy));
    // r² − r0² = 2 d⁰·Δu + |Δu|² = Δu·(d + d⁰), formed without cancellation.
    const __m512d w = _mm512_fmadd_pd(ux, _mm512_add_pd(dx, ax), _mm512_mul_pd(uy, _mm512_add_pd(dy, ay)));
    const __m512d r = _mm512_sqrt_pd(r2);
    const __m512d inv_r = _mm512_div_pd(_mm512_set1_pd(1.0), r);
    const __m512d dr = _mm512_div_pd(w, _mm512_add_pd(r, r0));
    __m512d delta = _mm512_fnmadd_pd(dr, inv_sigma, delta0);
    if constexpr (S == Sides::single) delta = _mm512_max_pd(delta, _mm512_setzero_pd());
    __m512d mag = delta;
    if constexpr (E == Exponent::hertz) mag = _mm512_mul_pd(delta, _mm512_sqrt_pd(_mm512_abs_pd(delta)));
    const __m512d fr = _mm512_mul_pd(_mm512_mul_pd(coef, mag), inv_r);
    fx = _mm512_mul_pd(fr, dx);
    fy = _mm512_mul_pd(fr, dy);
}

/// The flat pair loop, 8 pairs per iteration (the single-sided list's pairs beyond the
/// groups): Δu gathered per pair, (F_x, F_y) scattered into both disks. The tail uses masked
/// loads and Δu = 0; its lanes are computed but never scattered.
template <Exponent E, Sides S>
__attribute__((target("avx512f"))) void pair_forces_avx512(const std::uint32_t* pi, const std::uint32_t* pj,
                                                           const double* dx0, const double* dy0,
                                                           const double* inv_sigma, const double* coef,
                                                           const double* r0, const double* delta0, std::size_t np,
                                                           const double* u, double* f) noexcept {
    for (std::size_t k = 0; k < np; k += 8) {
        const std::size_t count = std::min<std::size_t>(8, np - k);
        const __mmask8 m = __mmask8((1u << count) - 1u);
        __m512d uix, uiy, ujx, ujy, fx, fy;
        load_xy8(u, pi + k, count, uix, uiy);
        load_xy8(u, pj + k, count, ujx, ujy);
        pair_force8<E, S>(_mm512_sub_pd(uix, ujx), _mm512_sub_pd(uiy, ujy), _mm512_maskz_loadu_pd(m, dx0 + k),
                          _mm512_maskz_loadu_pd(m, dy0 + k), _mm512_maskz_loadu_pd(m, r0 + k),
                          _mm512_maskz_loadu_pd(m, inv_sigma + k), _mm512_maskz_loadu_pd(m, delta0 + k),
                          _mm512_maskz_loadu_pd(m, coef + k), fx, fy);
        scatter_xy8<false>(f, pi + k, count, fx, fy);
        scatter_xy8<true>(f, pj + k, count, fx, fy);
    }
}

/// The grouped pair loop over the groups [g0, g1): lane q of a group takes the pairs of its
/// owner disk one slot after another, so the owner's u is loaded and its force written once
/// per group, and only the other disks' forces are scattered per pair.
template <Exponent E, Sides S>
__attribute__((target("avx512f"))) void group_forces_avx512(const PairGroups& g, std::size_t g0, std::size_t g1,
                                                            const double* u, double* f) noexcept {
    for (std::size_t grp = g0; grp < g1; ++grp) {
        const std::uint32_t* own = g.owner.data() + 8 * grp;
        __m512d uix, uiy;
        load_xy8(u, own, 8, uix, uiy);
        __m512d accx = _mm512_setzero_pd(), accy = _mm512_setzero_pd();
        for (std::size_t slot = g.first[grp]; slot < g.first[grp + 1]; ++slot) {
            const std::size_t e = 8 * slot;
            __m512d ujx, ujy, fx, fy;
            load_xy8(u, g.other.data() + e, 8, ujx, ujy);
            pair_force8<E, S>(_mm512_sub_pd(uix, ujx), _mm512_sub_pd(uiy, ujy), _mm512_loadu_pd(g.dx0.data() + e),
                              _mm512_loadu_pd(g.dy0.data() + e), _mm512_loadu_pd(g.r0.data() + e),
                              _mm512_loadu_pd(g.inv_sigma.data() + e), _mm512_loadu_pd(g.delta0.data() + e),
                              _mm512_loadu_pd(g.coef.data() + e), fx, fy);
            accx = _mm512_add_pd(accx, fx);
            accy = _mm512_add_pd(accy, fy);
            scatter_xy8<true>(f, g.other.data() + e, 8, fx, fy);
        }
        scatter_xy8<false>(f, own, 8, accx, accy);
    }
}

bool cpu_has_avx512() noexcept {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f");
}
#pragma GCC diagnostic pop
#endif

/// Potential of one pair at overlap δ: ε/(α+1) |δ|^(α+1) (single-sided: 0 for δ ≤ 0).
inline double pair_potential(double delta, Sides sides, double alpha, double epsilon) noexcept {
    if (sides == Sides::single && !(delta > 0.0)) return 0.0;
    const double a = std::abs(delta);
    return epsilon / (alpha + 1.0) * (alpha == 1.0 ? a * a : std::pow(a, alpha + 1.0));
}

/// V(δ0 + Δ) − V(δ0) without cancellation when |Δ| ≪ |δ0|.
inline double pair_potential_change(double delta0, double change, Sides sides, double alpha, double epsilon) noexcept {
    const double delta = delta0 + change;
    const bool on0 = sides == Sides::double_sided || delta0 > 0.0;
    const bool on = sides == Sides::double_sided || delta > 0.0;
    if (on0 && on && alpha == 1.0) return epsilon * change * (delta0 + 0.5 * change);
    if (on0 && on && delta0 != 0.0) {
        const double x = change / delta0;
        if (x > -0.5 && x < 0.5) {
            // |δ|^(α+1) − |δ0|^(α+1) = |δ0|^(α+1) ((1+x)^(α+1) − 1)
            return epsilon / (alpha + 1.0) * std::pow(std::abs(delta0), alpha + 1.0)
                   * std::expm1((alpha + 1.0) * std::log1p(x));
        }
    }
    return pair_potential(delta, sides, alpha, epsilon) - pair_potential(delta0, sides, alpha, epsilon);
}

}  // namespace

/// The fused kick and drift of one step over the disks [b, e): v += kick·F/m, u += dt·v,
/// F zeroed for the next force pass. Single-sided runs also return the largest squared
/// displacement |u − u_build|² since the last list build (a max reduction, vectorized by
/// `omp simd`; NaN displacements are ignored, as a comparison with the skin would ignore them).
template <Sides S, bool Weighted>
inline double kick_drift_disks(double* __restrict u, double* __restrict v, double* __restrict f,
                               const double* __restrict inv_mass, const double* __restrict u_build, double kick,
                               double dt, std::size_t b, std::size_t e) noexcept {
    double moved2 = 0.0;
#pragma omp simd reduction(max : moved2)
    for (std::size_t i = b; i < e; ++i) {
        const std::size_t k = 2 * i;
        double vx = v[k], vy = v[k + 1];
        if constexpr (Weighted) {
            vx += kick * f[k] * inv_mass[k];
            vy += kick * f[k + 1] * inv_mass[k + 1];
        } else {
            vx += kick * f[k];
            vy += kick * f[k + 1];
        }
        const double x = u[k] + dt * vx, y = u[k + 1] + dt * vy;
        v[k] = vx;
        v[k + 1] = vy;
        u[k] = x;
        u[k + 1] = y;
        f[k] = 0.0;
        f[k + 1] = 0.0;
        if constexpr (S == Sides::single) {
            const double ax = x - u_build[k], ay = y - u_build[k + 1];
            const double d2 = ax * ax + ay * ay;
            moved2 = d2 > moved2 ? d2 : moved2;
        }
    }
    return moved2;
}

// The disk pass in one clone per instruction set, AVX-512 chosen by feature (an arch= clone
// is chosen by CPU model only).
#define JAMVIB_MD_DISKS(NAME, S, W)                                                                             \
    __attribute__((target_clones("avx512f", "avx2", "default"), optimize("fp-contract=off"))) double NAME(      \
        double* u, double* v, double* f, const double* inv_mass, const double* u_build, double kick, double dt, \
        std::size_t b, std::size_t e) {                                                                         \
        return kick_drift_disks<S, W>(u, v, f, inv_mass, u_build, kick, dt, b, e);                              \
    }
JAMVIB_MD_DISKS(disks_single, Sides::single, false)
JAMVIB_MD_DISKS(disks_single_weighted, Sides::single, true)
JAMVIB_MD_DISKS(disks_double, Sides::double_sided, false)
JAMVIB_MD_DISKS(disks_double_weighted, Sides::double_sided, true)
#undef JAMVIB_MD_DISKS

struct NveIntegrator::Impl {
    const Packing* packing;
    PairLaw law;
    double dt;
    double skin;
    std::size_t n;
    bool weighted;                 // fixed disks or masses ≠ 1
    std::vector<double> x0;        // reference positions (high parts) for list rebuilds
    std::vector<double> u, v, f;   // [2N]
    std::vector<double> inv_mass;  // [2N], 0 for fixed disks (only used if weighted)
    std::vector<double> mass;      // [N]
    std::vector<std::int8_t> mobile;
    PairArrays pairs;  // list (single) or network (double)
    std::vector<PairReference> pair_ref;
    PairArrays network;  // MS contacts between non-rattlers
    std::vector<PairReference> network_ref;
    std::vector<double> u_build;   // u at the last list build
    std::vector<double> list_gap;  // [pairs] single-sided: the order key of build_list (ascending)
    std::size_t active = 0;        // the force pass evaluates the pairs [0, active)
    std::size_t grouped = 0;       // AVX-512: the pairs [0, grouped) are evaluated as `groups`
    PairGroups groups;
    double v0_total = 0;    // Σ V(δ0) over all pairs overlapping at u = 0
    double v0_in_list = 0;  // the part of v0_total carried by the current list
    std::size_t rebuilds = 0;
    std::size_t steps = 0;
    bool synchronous = true;
    bool vector_kernel = false;  // AVX-512 pair kernel (linear and Hertz laws)
    void (*advance_fn)(Impl&, std::size_t) = nullptr;
    // The thread team: part t integrates the disks team->range(n, t) and evaluates the pairs
    // team->range(pairs, t), scattering its forces into f (part 0) or f_part[t − 1]; the
    // partial forces are summed into f in part order by the next pass over the disks, so a
    // run is bit-reproducible for a given team size. (Mutable: the const observers run on it.)
    mutable std::optional<detail::ThreadTeam> team;
    std::vector<std::vector<double>> f_part;  // [T − 1][2N], zero between uses

    // The force buffer of part t.
    double* force_buffer(unsigned t) noexcept { return t == 0 ? f.data() : f_part[t - 1].data(); }

    // f += Σ_t f_part[t] over the disks [b, e), in part order, zeroing the partial buffers.
    void gather_forces(std::size_t b, std::size_t e) noexcept {
        double* __restrict fs = f.data();
        for (std::vector<double>& part : f_part) {
            double* __restrict fp = part.data();
            for (std::size_t k = 2 * b; k < 2 * e; ++k) {
                fs[k] += fp[k];
                fp[k] = 0.0;
            }
        }
    }

    // Σ over parts of a per-range partial sum \p partial(b, e) of the pairs (or disks) [0, count),
    // combined in part order.
    template <class T, class F>
    T reduce(std::size_t count, F&& partial) const {
        const unsigned parts = team->size();
        if (parts == 1) return partial(std::size_t(0), count);
        std::vector<T> sums(parts);
        auto run = [&](unsigned t) {
            const auto [b, e] = team->range(count, t);
            sums[t] = partial(b, e);
        };
        team->run(run);
        T total = sums[0];
        for (unsigned t = 1; t < parts; ++t) total += sums[t];
        return total;
    }

    // Reference separation and constants of pair (i, j) seen through image shift (sx, sy),
    // formed in extended precision from the double-double positions.
    MdPair make_pair(std::uint32_t i, std::uint32_t j, int sx, int sy, PairReference& ref) const {
        const Packing& p = *packing;
        const bool low = p.position_low.size() == 2 * n;
        long double d[2];
        for (int c = 0; c < 2; ++c) {
            long double a = (long double)p.position[2 * i + c] - (long double)p.position[2 * j + c];
            if (low) a += (long double)p.position_low[2 * i + c] - (long double)p.position_low[2 * j + c];
            a += (long double)(c == 0 ? sx : sy) * (long double)p.box.edges[c];
            d[c] = a;
        }
        const long double sigma = 0.5L * ((long double)p.diameter[i] + (long double)p.diameter[j]);
        const long double r0 = std::sqrt(d[0] * d[0] + d[1] * d[1]);
        ref.r0 = double(r0);
        ref.delta0 = double(1.0L - r0 / sigma);
        ref.nonrattler = !packing->is_rattler(i) && !packing->is_rattler(j);
        return {i,
                j,
                double(d[0]),
                double(d[1]),
                double(1.0L / sigma),
                double((long double)law.epsilon / sigma),
                ref.r0,
                ref.delta0};
    }

    // The list of pairs within σ + skin at x0 + u, ordered for the skip of Impl::set_active:
    // the pairs overlapping at the build first (interleaved), then the others by their gap
    // r − σ at the build, ascending, with list_gap holding each pair's key (0 for the first).
    void build_list() {
        std::vector<double> pos(2 * n);
        for (std::size_t k = 0; k < 2 * n; ++k) pos[k] = x0[k] + u[k];
        const std::vector<Pair> found = detail::find_pairs(*packing, pos.data(), skin, *team);
        PairArrays near, far;
        std::vector<PairReference> near_ref, far_ref;
        std::vector<double> far_gap;
        near.reserve(found.size());
        near_ref.reserve(found.size());
        v0_in_list = 0;
        for (const Pair& q : found) {
            if (packing->is_fixed(q.i) && packing->is_fixed(q.j)) continue;
            PairReference ref{};
            const MdPair mp = make_pair(q.i, q.j, q.sx, q.sy, ref);
            v0_in_list += pair_potential(ref.delta0, law.sides, law.alpha, law.epsilon);
            const double dx = mp.dx0 + (u[2 * mp.i] - u[2 * mp.j]), dy = mp.dy0 + (u[2 * mp.i + 1] - u[2 * mp.j + 1]);
            const double gap = std::sqrt(dx * dx + dy * dy) - packing->sigma(mp.i, mp.j);
            if (gap > 0.0) {
                far.push_back(mp);
                far_ref.push_back(ref);
                far_gap.push_back(gap);
            } else {
                near.push_back(mp);
                near_ref.push_back(ref);
            }
        }
        interleave_pairs(near, near_ref);
        std::vector<std::pair<double, std::size_t>> by_gap(far.size());
        for (std::size_t k = 0; k < far.size(); ++k) by_gap[k] = {far_gap[k], k};
        std::sort(by_gap.begin(), by_gap.end());  // (ties by index: the order is deterministic)
        pairs = std::move(near);
        pair_ref = std::move(near_ref);
        list_gap.assign(pairs.size(), 0.0);
        if (vector_kernel) {
            groups = make_groups(pairs, pairs.size(), n);
            grouped = pairs.size();
        }
        pairs.reserve(pairs.size() + far.size());
        pair_ref.reserve(pairs.size() + far.size());
        list_gap.reserve(pairs.size() + far.size());
        for (const auto& [gap, k] : by_gap) {
            pairs.push_back(far[k]);
            pair_ref.push_back(far_ref[k]);
            list_gap.push_back(far_gap[k]);
        }
        u_build = u;
        set_active(0.0);
        ++rebuilds;
    }

    // The pairs the force pass evaluates, from the largest squared displacement \p moved2 of a
    // disk since the last build (single-sided). A pair whose gap at the build exceeds twice
    // that displacement is still apart, so its force is exactly 0 and it is skipped; the
    // margin (1e-9 σ_s, far above the ~1e-16 rounding of r and of the overlap) keeps every
    // pair whose computed overlap could be positive. The list is ordered by that gap, so the
    // evaluated pairs are a prefix: at the small amplitudes of linear response it holds the
    // pairs in contact and few others.
    void set_active(double moved2) noexcept {
        constexpr double margin = 1e-9;
        const double reach = 2.0 * std::sqrt(moved2) + margin;
        active = std::size_t(std::upper_bound(list_gap.begin(), list_gap.end(), reach) - list_gap.begin());
    }

    void build_network() {
        const Packing& p = *packing;
        network.clear();
        network_ref.clear();
        // jamvib::network_pairs gives each listed contact its image (distinct images where a
        // pair touches through two of them, as in N = 4 boxes).
        for (const Pair& q : network_pairs(p, p.position.data())) {
            const std::uint32_t i = q.i, j = q.j;
            if (packing->is_rattler(i) || packing->is_rattler(j) || (packing->is_fixed(i) && packing->is_fixed(j)))
                continue;
            const int sx = q.sx, sy = q.sy;
            PairReference ref{};
            network.push_back(make_pair(i, j, sx, sy, ref));
            network_ref.push_back(ref);
        }
        interleave_pairs(network, network_ref);
    }

    // Forces of the pairs [p0, p1) at the current u added to \p f. With AVX-512 (linear and
    // Hertz laws) one fused vector pass; otherwise per block, auto-vectorized pair
    // arithmetic, then a scalar scatter.
    template <Exponent E, Sides S>
    static void pair_range_forces(const Impl& s, std::size_t p0, std::size_t p1, double* f) noexcept {
        const PairArrays& pr = s.pairs;
        const double* u = s.u.data();
        alignas(64) double fx[block_pairs], fy[block_pairs];
        for (std::size_t b = p0; b < p1; b += block_pairs) {
            const std::size_t count = std::min(block_pairs, p1 - b);
            block_forces<E, S>(pr.i.data() + b, pr.j.data() + b, pr.dx0.data() + b, pr.dy0.data() + b,
                               pr.inv_sigma.data() + b, pr.coef.data() + b, pr.r0.data() + b, pr.delta0.data() + b, u,
                               count, s.law.alpha, fx, fy);
            const std::uint32_t* pi = pr.i.data() + b;
            const std::uint32_t* pj = pr.j.data() + b;
            for (std::size_t k = 0; k < count; ++k) {
                f[2 * pi[k]] += fx[k];
                f[2 * pi[k] + 1] += fy[k];
                f[2 * pj[k]] -= fx[k];
                f[2 * pj[k] + 1] -= fy[k];
            }
        }
    }

    // Forces at the current u: each part's pairs into its own buffer (f and f_part zero on
    // entry); f holds the total only after gather_forces().
    template <Exponent E, Sides S>
    static void forces(Impl& s) noexcept {
#if JAMVIB_MD_AVX512
        if constexpr (E != Exponent::general) {
            if (s.vector_kernel) {
                // Part t: its range of the groups, then its range of the evaluated pairs beyond them.
                auto part = [&s](unsigned t, double* f) {
                    const double* u = s.u.data();
                    const auto [g0, g1] = s.team->range(s.groups.groups(), t);
                    group_forces_avx512<E, S>(s.groups, g0, g1, u, f);
                    const auto [q0, q1] = s.team->range(s.active - s.grouped, t);
                    const std::size_t p0 = s.grouped + q0;
                    const PairArrays& pr = s.pairs;
                    pair_forces_avx512<E, S>(pr.i.data() + p0, pr.j.data() + p0, pr.dx0.data() + p0, pr.dy0.data() + p0,
                                             pr.inv_sigma.data() + p0, pr.coef.data() + p0, pr.r0.data() + p0,
                                             pr.delta0.data() + p0, q1 - q0, u, f);
                };
                if (s.team->size() == 1) part(0, s.f.data());
                else {
                    auto run_part = [&s, &part](unsigned t) { part(t, s.force_buffer(t)); };
                    s.team->run(run_part);
                }
                return;
            }
        }
#endif
        const std::size_t np = s.active;
        if (s.team->size() == 1) {
            pair_range_forces<E, S>(s, 0, np, s.f.data());
            return;
        }
        auto part = [&s, np](unsigned t) {
            const auto [p0, p1] = s.team->range(np, t);
            pair_range_forces<E, S>(s, p0, p1, s.force_buffer(t));
        };
        s.team->run(part);
    }

    // The pass over the disks [b, e) of one step: the kick (the partial forces of the other
    // parts summed into f first), the drift, f zeroed; returns the largest squared
    // displacement of a disk since the last list build (single-sided; 0 double-sided).
    template <Sides S, bool Weighted>
    static double kick_drift(Impl& s, double kick, std::size_t b, std::size_t e) noexcept {
        s.gather_forces(b, e);
        constexpr auto pass = S == Sides::single ? (Weighted ? &disks_single_weighted : &disks_single)
                                                 : (Weighted ? &disks_double_weighted : &disks_double);
        return pass(s.u.data(), s.v.data(), s.f.data(), s.inv_mass.data(), s.u_build.data(), kick, s.dt, b, e);
    }

    // The closing half kick over the disks [b, e), the partial forces summed into f first.
    template <bool Weighted>
    static void closing_kick(Impl& s, std::size_t b, std::size_t e) noexcept {
        s.gather_forces(b, e);
        const double h = 0.5 * s.dt;
        double* v = s.v.data();
        const double* f = s.f.data();
        const double* im = s.inv_mass.data();
        for (std::size_t k = 2 * b; k < 2 * e; ++k) {
            if constexpr (Weighted) v[k] += h * f[k] * im[k];
            else v[k] += h * f[k];
        }
    }

    // `steps` velocity-Verlet steps from a synchronous state (v, f at time t) back to one.
    // The closing half kick of step k and the opening half kick of step k+1 are one full
    // kick fused with the drift, so each step is one pass over the disks and one over pairs
    // (each over the team's parts, a hand-off apart).
    template <Exponent E, Sides S, bool Weighted>
    static void advance_impl(Impl& s, std::size_t steps) {
        const double dt = s.dt, h = 0.5 * dt;
        const unsigned parts = s.team->size();
        const double half_skin2 = 0.25 * s.skin * s.skin;
        std::vector<double> moved_part(parts, 0.0);
        double kick = h;
        auto disk_pass = [&](unsigned t) {
            const auto [b, e] = s.team->range(s.n, t);
            moved_part[t] = kick_drift<S, Weighted>(s, kick, b, e);
        };
        for (std::size_t step = 0; step < steps; ++step) {
            kick = step == 0 ? h : dt;
            double moved2 = 0.0;  // the largest squared displacement since the last build
            if (parts == 1) {
                moved2 = kick_drift<S, Weighted>(s, kick, 0, s.n);
            } else {
                s.team->run(disk_pass);
                for (const double m : moved_part) moved2 = std::max(moved2, m);
            }
            if constexpr (S == Sides::single) {
                if (moved2 > half_skin2) s.build_list();
                else s.set_active(moved2);
            }
            forces<E, S>(s);
        }
        if (steps > 0) {
            if (parts == 1) {
                closing_kick<Weighted>(s, 0, s.n);
            } else {
                auto closing = [&](unsigned t) {
                    const auto [b, e] = s.team->range(s.n, t);
                    closing_kick<Weighted>(s, b, e);
                };
                s.team->run(closing);
            }
        }
        s.steps += steps;
    }

    template <Exponent E>
    void choose_sides(bool w) {
        if (law.sides == Sides::single)
            advance_fn = w ? &advance_impl<E, Sides::single, true> : &advance_impl<E, Sides::single, false>;
        else
            advance_fn = w ? &advance_impl<E, Sides::double_sided, true> : &advance_impl<E, Sides::double_sided, false>;
    }
};

NveIntegrator::NveIntegrator(const Packing& packing, const PairLaw& law, double timestep, double skin,
                             bool portable_kernel, unsigned threads)
    : impl_(std::make_unique<Impl>()) {
    law.validate();
    JAMVIB_VERIFY(std::isfinite(timestep) && timestep > 0,
                  "md: the timestep must be positive, got " + format_number(timestep));
    JAMVIB_VERIFY(std::isfinite(skin) && skin >= 0, "md: the Verlet skin must be >= 0, got " + format_number(skin));
    Impl& s = *impl_;
    s.packing = &packing;
    s.law = law;
    s.dt = timestep;
    s.n = packing.size();
    JAMVIB_VERIFY(s.n >= 1 && packing.position.size() == 2 * s.n, "md: packing has inconsistent positions");
    double dmin = std::numeric_limits<double>::infinity();
    for (double d : packing.diameter) dmin = std::min(dmin, d);
    s.skin = skin > 0 ? skin : 0.1 * dmin;
    s.team.emplace(detail::threads_for(s.n, threads, md_threaded_from_n));
    s.f_part.assign(s.team->size() - 1, std::vector<double>(2 * s.n, 0.0));
    s.x0 = packing.position;
    s.u.assign(2 * s.n, 0.0);
    s.v.assign(2 * s.n, 0.0);
    s.f.assign(2 * s.n, 0.0);
    s.mass.assign(s.n, 1.0);
    s.inv_mass.assign(2 * s.n, 1.0);
    s.mobile.assign(s.n, 1);
    s.weighted = false;
    for (std::size_t i = 0; i < s.n; ++i) {
        const double m = packing.mass.size() == s.n ? packing.mass[i] : 1.0;
        s.mass[i] = m;
        const bool fixed = s.packing->is_fixed(i);
        s.mobile[i] = fixed ? 0 : 1;
        s.inv_mass[2 * i] = s.inv_mass[2 * i + 1] = fixed ? 0.0 : 1.0 / m;
        if (fixed || m != 1.0) s.weighted = true;
    }
#if JAMVIB_MD_AVX512
    s.vector_kernel = !portable_kernel && (law.alpha == 1.0 || law.alpha == 1.5) && cpu_has_avx512();
#else
    (void)portable_kernel;
#endif
    s.build_network();
    if (law.sides == Sides::single) {
        s.build_list();
        s.v0_total = s.v0_in_list;
    } else {
        s.pairs = s.network;
        s.pair_ref = s.network_ref;
        s.active = s.pairs.size();
        if (s.vector_kernel) {
            s.groups = make_groups(s.pairs, s.pairs.size(), s.n);
            s.grouped = s.pairs.size();
        }
    }
    s.rebuilds = 0;
    if (law.alpha == 1.0) s.choose_sides<Exponent::linear>(s.weighted);
    else if (law.alpha == 1.5) s.choose_sides<Exponent::hertz>(s.weighted);
    else s.choose_sides<Exponent::general>(s.weighted);
    reset(s.v);
}

NveIntegrator::~NveIntegrator() = default;
NveIntegrator::NveIntegrator(NveIntegrator&&) noexcept = default;
NveIntegrator& NveIntegrator::operator=(NveIntegrator&&) noexcept = default;

void NveIntegrator::reset(const std::vector<double>& velocity) {
    Impl& s = *impl_;
    JAMVIB_VERIFY(velocity.size() == 2 * s.n, "md: expected " + std::to_string(2 * s.n) + " velocity components, got "
                                                  + std::to_string(velocity.size()));
    const std::vector<double> v = velocity;  // velocity may alias s.v
    std::fill(s.u.begin(), s.u.end(), 0.0);
    if (s.law.sides == Sides::single && s.rebuilds > 0) {
        s.build_list();
        s.rebuilds = 0;
    }
    if (s.law.sides == Sides::single) s.set_active(0.0);  // (u = u_build = 0)
    for (std::size_t i = 0; i < s.n; ++i)
        for (int c = 0; c < 2; ++c) s.v[2 * i + c] = s.mobile[i] ? v[2 * i + c] : 0.0;
    std::fill(s.f.begin(), s.f.end(), 0.0);
    if (s.law.alpha == 1.0) {
        if (s.law.sides == Sides::single) Impl::forces<Exponent::linear, Sides::single>(s);
        else Impl::forces<Exponent::linear, Sides::double_sided>(s);
    } else if (s.law.alpha == 1.5) {
        if (s.law.sides == Sides::single) Impl::forces<Exponent::hertz, Sides::single>(s);
        else Impl::forces<Exponent::hertz, Sides::double_sided>(s);
    } else {
        if (s.law.sides == Sides::single) Impl::forces<Exponent::general, Sides::single>(s);
        else Impl::forces<Exponent::general, Sides::double_sided>(s);
    }
    s.gather_forces(0, s.n);  // (the synchronous state holds the total force)
    s.steps = 0;
}

void NveIntegrator::advance(std::size_t steps) { impl_->advance_fn(*impl_, steps); }

const std::vector<double>& NveIntegrator::displacement() const noexcept { return impl_->u; }
const std::vector<double>& NveIntegrator::velocity() const noexcept { return impl_->v; }
double NveIntegrator::time() const noexcept { return double(impl_->steps) * impl_->dt; }
std::size_t NveIntegrator::steps_done() const noexcept { return impl_->steps; }
double NveIntegrator::timestep() const noexcept { return impl_->dt; }
std::size_t NveIntegrator::rebuild_count() const noexcept { return impl_->rebuilds; }
std::size_t NveIntegrator::pair_count() const noexcept { return impl_->pairs.size(); }
std::size_t NveIntegrator::reference_contacts() const noexcept { return impl_->network.size(); }
bool NveIntegrator::vector_kernel() const noexcept { return impl_->vector_kernel; }
unsigned NveIntegrator::threads() const noexcept { return impl_->team->size(); }

// The observers below: per-part partial sums over static ranges of the disks or pairs,
// combined in part order (Impl::reduce), so they are reproducible for a given team size.

double NveIntegrator::kinetic_energy() const {
    const Impl& s = *impl_;
    return s.reduce<double>(s.n, [&s](std::size_t b, std::size_t e) {
        double k = 0.0;
        for (std::size_t i = b; i < e; ++i)
            if (s.mobile[i]) k += 0.5 * s.mass[i] * (s.v[2 * i] * s.v[2 * i] + s.v[2 * i + 1] * s.v[2 * i + 1]);
        return k;
    });
}

double NveIntegrator::force_norm2() const {
    const Impl& s = *impl_;
    return s.reduce<double>(s.n, [&s](std::size_t b, std::size_t e) {
        double sum = 0.0;
        for (std::size_t i = b; i < e; ++i)
            if (s.mobile[i]) sum += (s.f[2 * i] * s.f[2 * i] + s.f[2 * i + 1] * s.f[2 * i + 1]) / s.mass[i];
        return sum;
    });
}

double NveIntegrator::excess_potential_energy() const {
    const Impl& s = *impl_;
    const double* u = s.u.data();
    double total = s.reduce<double>(s.pairs.size(), [&s, u](std::size_t b, std::size_t e) {
        double sum = 0.0;
        for (std::size_t k = b; k < e; ++k) {
            const MdPair p = s.pairs[k];
            const PairReference& ref = s.pair_ref[k];
            const double ux = u[2 * p.i] - u[2 * p.j], uy = u[2 * p.i + 1] - u[2 * p.j + 1];
            const double dx = p.dx0 + ux, dy = p.dy0 + uy;
            const double r = std::sqrt(dx * dx + dy * dy);
            // r − r0 = (r² − r0²)/(r + r0) with r² − r0² = 2 d⁰·Δu + Δu²: no cancellation.
            const double dr = (2.0 * (p.dx0 * ux + p.dy0 * uy) + ux * ux + uy * uy) / (r + ref.r0);
            sum += pair_potential_change(ref.delta0, -dr * p.inv_sigma, s.law.sides, s.law.alpha, s.law.epsilon);
        }
        return sum;
    });
    if (s.law.sides == Sides::single) total -= s.v0_total - s.v0_in_list;
    return total;
}

double NveIntegrator::hessian_velocity_form() const {
    const Impl& s = *impl_;
    const double* u = s.u.data();
    const double* v = s.v.data();
    const double alpha = s.law.alpha;
    return s.reduce<double>(s.pairs.size(), [&s, u, v, alpha](std::size_t b, std::size_t e) {
        double sum = 0.0;
        for (std::size_t k = b; k < e; ++k) {
            const MdPair p = s.pairs[k];
            const double ux = u[2 * p.i] - u[2 * p.j], uy = u[2 * p.i + 1] - u[2 * p.j + 1];
            const double dx = p.dx0 + ux, dy = p.dy0 + uy;
            const double r = std::sqrt(dx * dx + dy * dy);
            const double dr = (2.0 * (p.dx0 * ux + p.dy0 * uy) + ux * ux + uy * uy) / (r + p.r0);
            const double delta = p.delta0 - dr * p.inv_sigma;
            if (s.law.sides == Sides::single && !(delta > 0.0)) continue;
            const double a = std::abs(delta);
            const double a_pow = alpha == 1.0 ? 1.0 : std::pow(a, alpha - 1.0);  // |δ|^(α−1)
            // φ'' = (ε α/σ²)|δ|^(α−1) along the bond; φ'/r = −(ε/σ) δ|δ|^(α−1)/r across it.
            const double stiff = p.coef * p.inv_sigma * alpha * a_pow;
            const double tension_over_r = -p.coef * delta * a_pow / r;
            const double wx = v[2 * p.i] - v[2 * p.j], wy = v[2 * p.i + 1] - v[2 * p.j + 1];
            const double wn = (wx * dx + wy * dy) / r;
            const double wt2 = std::max(0.0, wx * wx + wy * wy - wn * wn);
            sum += stiff * wn * wn + tension_over_r * wt2;
        }
        return sum;
    });
}

NveIntegrator::ContactCount NveIntegrator::count_contacts() const {
    const Impl& s = *impl_;
    const double* u = s.u.data();
    auto touching = [u](const MdPair& p) {
        const double dx = p.dx0 + (u[2 * p.i] - u[2 * p.j]), dy = p.dy0 + (u[2 * p.i + 1] - u[2 * p.j + 1]);
        return (dx * dx + dy * dy) * (p.inv_sigma * p.inv_sigma) < 1.0;
    };
    ContactCount c;
    c.of_reference = s.reduce<std::size_t>(s.network.size(), [&](std::size_t b, std::size_t e) {
        std::size_t count = 0;
        for (std::size_t k = b; k < e; ++k) count += touching(s.network[k]) ? 1 : 0;
        return count;
    });
    if (s.law.sides == Sides::double_sided) {
        c.total = c.of_reference;
    } else {
        c.total = s.reduce<std::size_t>(s.pairs.size(), [&](std::size_t b, std::size_t e) {
            std::size_t count = 0;
            for (std::size_t k = b; k < e; ++k)
                if (s.pair_ref[k].nonrattler && touching(s.pairs[k])) ++count;
            return count;
        });
    }
    return c;
}

}  // namespace jamvib
