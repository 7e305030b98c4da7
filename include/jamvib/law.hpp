#pragma once
/// \file law.hpp
/// The pair law of the paper's Eq. (1) and its double-sided variant.
///
/// With overlap δ = 1 − r/σ_ij (σ_ij = (σ_i+σ_j)/2, ε = 1 by default):
///   single-sided: V(r) = ε/(α+1) δ^(α+1) for δ > 0, else 0;
///   double-sided: V(r) = ε/(α+1) |δ|^(α+1) on the reference contact network only.
/// The force on i from j along r̂_ij (pointing from j to i) is F = −dV/dr = ε/σ_ij δ^α
/// (single-sided) or ε/σ_ij |δ|^α sgn δ (double-sided, attractive when stretched).
#include <cmath>
#include <string>

namespace jamvib {

/// Which pairs interact: all overlapping pairs (purely repulsive) or the springs of a
/// reference contact network that also pull when stretched.
enum class Sides : int { single = 1, double_sided = 2 };

/// "single" / "double".
std::string to_string(Sides sides);
/// Parses "single" or "double"; throws an input error naming \p what otherwise.
Sides parse_sides(const std::string& text, const std::string& what = "--sides");

/// The pair law: exponent α > 0 (1 linear, 3/2 Hertz), sidedness and energy scale ε.
struct PairLaw {
    double alpha = 1.0;
    Sides sides = Sides::single;
    double epsilon = 1.0;

    /// Throws an input error if α or ε is not a positive finite number.
    void validate() const;
};

/// Value, first and second derivative of the pair potential at separation r for one pair.
struct PairTerms {
    double energy = 0.0;     ///< V(r)
    double force = 0.0;      ///< −dV/dr: positive pushes the pair apart
    double stiffness = 0.0;  ///< d²V/dr²
};

/// Evaluates the law for one pair at distance \p r with contact distance \p sigma.
/// For single-sided laws a pair with r ≥ σ has all terms zero.
inline PairTerms evaluate_pair(const PairLaw& law, double r, double sigma) noexcept {
    PairTerms t;
    const double delta = 1.0 - r / sigma;
    if (law.sides == Sides::single && !(delta > 0.0)) return t;
    const double a = std::abs(delta);
    const double sign = delta >= 0.0 ? 1.0 : -1.0;
    const double am1 = law.alpha == 1.0 ? 1.0 : std::pow(a, law.alpha - 1.0);
    const double aa = am1 * a;  // |δ|^α
    t.energy = law.epsilon / (law.alpha + 1.0) * aa * a;
    t.force = law.epsilon / sigma * aa * sign;
    t.stiffness = law.epsilon * law.alpha / (sigma * sigma) * am1;
    return t;
}

}  // namespace jamvib
