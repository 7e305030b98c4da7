#pragma once
/// \file precision.hpp
/// Extended precision where double runs out: double-double numbers and a mixed-precision
/// Newton refinement of packings near jamming onset.
///
/// Why: at Δφ = 1e-8 the overlaps are δ ~ 1e-8 while coordinates are ~L ~ 5, so rounding a
/// coordinate to double (ulp(L)/2 ~ 4e-16) changes an overlap by ~4e-16, i.e. its force by a
/// relative ~4e-8. A double-precision minimizer therefore stalls at max|ΣF|/⟨F⟩ ~ 1e-7. With
/// positions stored as unevaluated sums hi + lo (Packing::position + Packing::position_low,
/// ~106 significant bits) and residual forces evaluated in double-double, Newton steps solved
/// in double (iterative refinement) converge to max|ΣF|/⟨F⟩ ~ 1e-15 and below.
#include <cmath>
#include <cstddef>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

/// A double-double number: the unevaluated sum hi + lo with |lo| ≤ ulp(hi)/2 (about 106
/// significant bits). Operations follow the error-free transformations of Knuth (two-sum)
/// and Dekker/Ogita–Rump–Oishi (two-product via std::fma); relative error of +,−,×,÷,√ is a
/// small multiple of 2^-104 ≈ 5e-32. Not IEEE: no signed zeros or directed rounding.
struct DoubleDouble {
    double hi = 0.0;
    double lo = 0.0;

    constexpr DoubleDouble() = default;
    constexpr DoubleDouble(double h) : hi(h), lo(0.0) {}  // NOLINT: implicit from double is intended
    constexpr DoubleDouble(double h, double l) : hi(h), lo(l) {}
    /// The nearest double.
    [[nodiscard]] constexpr double to_double() const noexcept { return hi + lo; }
};

/// s + e = a + b exactly (Knuth's two-sum, no ordering assumption).
inline DoubleDouble two_sum(double a, double b) noexcept {
    const double s = a + b;
    const double bb = s - a;
    const double e = (a - (s - bb)) + (b - bb);
    return {s, e};
}
/// s + e = a + b exactly, requires |a| ≥ |b| (or a = 0).
inline DoubleDouble quick_two_sum(double a, double b) noexcept {
    const double s = a + b;
    return {s, b - (s - a)};
}
/// p + e = a · b exactly (one fused multiply-add).
inline DoubleDouble two_product(double a, double b) noexcept {
    const double p = a * b;
    return {p, std::fma(a, b, -p)};
}

inline DoubleDouble operator+(const DoubleDouble& a, const DoubleDouble& b) noexcept {
    // Accurate addition (both error terms kept), Bailey's "ieee_add".
    DoubleDouble s = two_sum(a.hi, b.hi);
    const DoubleDouble t = two_sum(a.lo, b.lo);
    s.lo += t.hi;
    s = quick_two_sum(s.hi, s.lo);
    s.lo += t.lo;
    return quick_two_sum(s.hi, s.lo);
}
inline DoubleDouble operator-(const DoubleDouble& a) noexcept { return {-a.hi, -a.lo}; }
inline DoubleDouble operator-(const DoubleDouble& a, const DoubleDouble& b) noexcept { return a + (-b); }
inline DoubleDouble operator*(const DoubleDouble& a, const DoubleDouble& b) noexcept {
    DoubleDouble p = two_product(a.hi, b.hi);
    p.lo += a.hi * b.lo + a.lo * b.hi;
    return quick_two_sum(p.hi, p.lo);
}
inline DoubleDouble operator/(const DoubleDouble& a, const DoubleDouble& b) noexcept {
    // Long division: q1 = a/b in double, correct with the exact remainder, twice.
    const double q1 = a.hi / b.hi;
    DoubleDouble r = a - b * DoubleDouble(q1);
    const double q2 = r.hi / b.hi;
    r = r - b * DoubleDouble(q2);
    const double q3 = r.hi / b.hi;
    return quick_two_sum(q1, q2) + DoubleDouble(q3);
}
inline DoubleDouble& operator+=(DoubleDouble& a, const DoubleDouble& b) noexcept { return a = a + b; }
inline DoubleDouble& operator-=(DoubleDouble& a, const DoubleDouble& b) noexcept { return a = a - b; }
inline DoubleDouble& operator*=(DoubleDouble& a, const DoubleDouble& b) noexcept { return a = a * b; }

/// √a for a ≥ 0 (0 for a ≤ 0): one Newton correction of the double root (Karp's trick),
/// x = s + (a − s²)/(2s) with the residual a − s² formed in double-double. Named dd_sqrt
/// (not sqrt) so that unqualified sqrt(double) calls inside namespace jamvib stay untouched.
inline DoubleDouble dd_sqrt(const DoubleDouble& a) noexcept {
    if (!(a.hi > 0.0)) return {0.0, 0.0};
    const double s = std::sqrt(a.hi);
    const DoubleDouble residual = a - two_product(s, s);
    return quick_two_sum(s, residual.hi / (2.0 * s));
}
inline DoubleDouble dd_abs(const DoubleDouble& a) noexcept { return a.hi < 0.0 ? -a : a; }
inline bool operator<(const DoubleDouble& a, const DoubleDouble& b) noexcept {
    return a.hi < b.hi || (a.hi == b.hi && a.lo < b.lo);
}
inline bool operator>(const DoubleDouble& a, const DoubleDouble& b) noexcept { return b < a; }

/// Position coordinate k of a packing as a double-double (position_low may be empty).
inline DoubleDouble position_dd(const Packing& packing, std::size_t k) noexcept {
    return {packing.position[k],
            packing.position_low.size() == packing.position.size() ? packing.position_low[k] : 0.0};
}

/// Force balance of a packing evaluated with double-double separations (periodic image
/// shifts included), overlaps and pair forces. Definitions are those of summarize() in
/// analysis.hpp: max over mobile non-rattlers of |Σ_j F_ij|, divided by ⟨|F_ij|⟩ over
/// contacts between non-rattlers. Single-sided laws: every pair with δ > 0 in double-double;
/// double-sided laws: the packing's reference network.
struct ExtendedResidual {
    double max_force = 0;           ///< max_i |Σ_j F_ij| (absolute, units of ε/σ)
    double mean_contact_force = 0;  ///< ⟨|F_ij|⟩ over contacts between non-rattlers
    double relative = 0;            ///< max_force / mean_contact_force
    std::size_t contacts = 0;       ///< contacts between non-rattlers counted in the mean
    double energy = 0;              ///< total V (double-double summed, returned rounded)
};

/// The double-double force residual of \p packing (positions hi + lo) under \p law.
ExtendedResidual extended_residual(const Packing& packing, const PairLaw& law);

/// Options of refine_extended.
struct ExtendedOptions {
    /// Stop when max|ΣF|/⟨F⟩ measured in double-double is below this.
    double relative_force_tolerance = 1e-14;
    /// Newton / iterative-refinement iterations at most.
    std::size_t max_iterations = 30;
};

/// What refine_extended did.
struct ExtendedReport {
    bool converged = false;        ///< final relative residual ≤ tolerance
    std::size_t iterations = 0;    ///< Newton steps taken (each: one Hessian, one LDLᵀ solve)
    double initial_relative = 0;   ///< double-double residual before refinement
    double final_relative = 0;     ///< double-double residual after refinement
    double max_displacement = 0;   ///< largest coordinate change applied (length units)
    bool network_changed = false;  ///< single-sided: the set of overlapping pairs changed
    double seconds = 0;            ///< wall time
    std::vector<double> history;   ///< relative residual before each step and at the end
};

/// Mixed-precision Newton refinement of a mechanically stable packing in place:
/// r = F(x) in double-double, solve K Δ = r in double (the analytic Hessian at the hi
/// positions, jamvib::hessian_triplets, Eigen SimplicialLDLT, rattlers, fixed disks and one
/// reference disk of a periodic box removed), x ← x + Δ in double-double. Packing::position
/// receives the high parts and Packing::position_low the low parts (write_packing stores
/// them as /particles/all/position_low). Contacts and rattlers are refreshed from the
/// double-double overlaps for single-sided laws. Each step reduces the residual by about
/// the relative error of the double Hessian (≲ 1e-7 near onset), so 2–4 steps suffice from
/// a double-minimized packing. Use after minimize()/make_jammed_packing().
/// Input errors: invalid law or packing.
ExtendedReport refine_extended(Packing& packing, const PairLaw& law, const ExtendedOptions& options = {});

}  // namespace jamvib
