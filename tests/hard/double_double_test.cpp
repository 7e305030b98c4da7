// Double-double arithmetic against an independent wider type: GCC's __float128 (113-bit
// significand, software arithmetic in libgcc), which holds every double-double value
// (≤ 107 significant bits) exactly and rounds results 2^-113 ≈ 1e-34 relative.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "jamvib/precision.hpp"

namespace {

using jamvib::DoubleDouble;
using quad = __float128;

quad to_quad(const DoubleDouble& a) { return quad(a.hi) + quad(a.lo); }
double relative_error(const DoubleDouble& got, quad exact) {
    const quad diff = to_quad(got) - exact;
    const quad scale = exact < 0 ? -exact : exact;
    return double((diff < 0 ? -diff : diff) / scale);
}

// Random double-doubles spanning many magnitudes, normalized (|lo| ≤ ulp(hi)/2).
DoubleDouble random_dd(std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::uniform_int_distribution<int> e(-30, 30);
    const double hi = std::ldexp(u(rng), e(rng));
    return jamvib::quick_two_sum(hi, hi * 1e-17 * u(rng));
}

TEST(DoubleDouble, ErrorFreeTransformationsAreExact) {
    // two_sum and two_product must be exact: the quad value of s + e equals a ∘ b with zero
    // error (a + b and a · b of doubles fit in 113 bits when exponents are within ±30).
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int k = 0; k < 20000; ++k) {
        const double a = std::ldexp(u(rng), int(rng() % 40) - 20), b = std::ldexp(u(rng), int(rng() % 40) - 20);
        EXPECT_TRUE(to_quad(jamvib::two_sum(a, b)) == quad(a) + quad(b)) << a << " + " << b;
        EXPECT_TRUE(to_quad(jamvib::two_product(a, b)) == quad(a) * quad(b)) << a << " * " << b;
    }
}

TEST(DoubleDouble, ArithmeticReachesAbout1e30Relative) {
    // Bound: Bailey's accurate addition and the Dekker product are within ~2^-104 ≈ 5e-32
    // relative (a few units of the low part); 4e-31 leaves a factor 8 for the division and
    // square root, which chain two such operations. Double arithmetic would fail at 1e-16.
    std::mt19937_64 rng(5);
    double worst_add = 0, worst_mul = 0, worst_div = 0, worst_sqrt = 0;
    for (int k = 0; k < 20000; ++k) {
        const DoubleDouble a = random_dd(rng), b = random_dd(rng);
        const quad qa = to_quad(a), qb = to_quad(b);
        // Addition is checked only without catastrophic cancellation (relative error of a
        // sum is bounded relative to |a| + |b|, not to |a + b|).
        const quad sum = qa + qb;
        const quad mag = (qa < 0 ? -qa : qa) + (qb < 0 ? -qb : qb);
        const quad diff = to_quad(a + b) - sum;
        worst_add = std::max(worst_add, double((diff < 0 ? -diff : diff) / mag));
        worst_mul = std::max(worst_mul, relative_error(a * b, qa * qb));
        worst_div = std::max(worst_div, relative_error(a / b, qa / qb));
        const DoubleDouble p = jamvib::dd_abs(a);
        const DoubleDouble root = jamvib::dd_sqrt(p);
        // √ checked by squaring in quad: (r² − p)/p ≈ 2 × the relative error of r.
        const quad qr = to_quad(root);
        worst_sqrt = std::max(
            worst_sqrt,
            0.5 * double(((qr * qr - to_quad(p)) < 0 ? -(qr * qr - to_quad(p)) : (qr * qr - to_quad(p))) / to_quad(p)));
    }
    EXPECT_LT(worst_add, 4e-31);
    EXPECT_LT(worst_mul, 4e-31);
    EXPECT_LT(worst_div, 4e-31);
    EXPECT_LT(worst_sqrt, 4e-31);
    EXPECT_EQ(jamvib::dd_sqrt(DoubleDouble(0.0)).hi, 0.0);
}

TEST(DoubleDouble, OverlapOfNearlyTouchingDisksKeepsItsDigits) {
    // The case the type exists for: two disks at x ≈ 5 whose overlap is 1e-8. Double loses
    // ~8 of 16 digits of δ = 1 − r/σ; double-double keeps ≥ 20. Reference in quad.
    const double xi = 5.123456789012345, lo_i = 3.1e-16;
    const double xj_hi = xi - 0.99999999, lo_j = -1.7e-17;
    const DoubleDouble d = (DoubleDouble(xi, lo_i) - DoubleDouble(xj_hi, lo_j));
    const DoubleDouble delta = DoubleDouble(1.0) - jamvib::dd_sqrt(d * d) / DoubleDouble(1.0);
    const quad qd = (quad(xi) + quad(lo_i)) - (quad(xj_hi) + quad(lo_j));
    const quad qdelta = quad(1.0) - qd;
    EXPECT_LT(relative_error(delta, qdelta), 1e-20);
    const double plain = 1.0 - std::abs((xi + lo_i) - (xj_hi + lo_j));
    EXPECT_GT(std::abs(plain - double(qdelta)) / double(qdelta), 1e-12);  // double really does run out
}

}  // namespace
