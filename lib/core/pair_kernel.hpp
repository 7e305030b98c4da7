#pragma once
// Internal: the pair loop, specialised at compile time on the law exponent and the
// sidedness so that the hot loop has no branch or pow() it does not need (STYLE rule 4).
#include <cmath>
#include <cstddef>

#include "jamvib/forces.hpp"
#include "jamvib/law.hpp"
#include "jamvib/neighbors.hpp"

namespace jamvib::detail {

enum class Exponent { linear, hertz, general };

/// |δ|^(α−1) for the three specialisations.
template <Exponent E>
inline double power_alpha_minus_one(double a, double alpha) noexcept {
    if constexpr (E == Exponent::linear) {
        (void)a;
        (void)alpha;
        return 1.0;
    } else if constexpr (E == Exponent::hertz) {
        (void)alpha;
        return std::sqrt(a);
    } else {
        return std::pow(a, alpha - 1.0);
    }
}

/// Accumulates −∇V into force[2N] (which the caller zeroes) over \p pairs and returns
/// energy and virial. \p diameter is [N], \p position [2N], box edges lx, ly.
template <Exponent E, Sides S>
ForceEvaluation accumulate_forces(const Pair* pairs, std::size_t npairs, const double* position, const double* diameter,
                                  double lx, double ly, double alpha, double epsilon, double* force) noexcept {
    double energy = 0.0, virial = 0.0, force_sum = 0.0;
    std::size_t interacting = 0;
    for (std::size_t k = 0; k < npairs; ++k) {
        const Pair& p = pairs[k];
        const double dx = position[2 * p.i] - position[2 * p.j] + p.sx * lx;
        const double dy = position[2 * p.i + 1] - position[2 * p.j + 1] + p.sy * ly;
        const double sigma = 0.5 * (diameter[p.i] + diameter[p.j]);
        const double r2 = dx * dx + dy * dy;
        if constexpr (S == Sides::single) {
            if (r2 >= sigma * sigma) continue;
        }
        const double r = std::sqrt(r2);
        const double delta = 1.0 - r / sigma;
        double a = delta, sign = 1.0;
        if constexpr (S == Sides::double_sided) {
            if (delta < 0.0) {
                a = -delta;
                sign = -1.0;
            }
        }
        const double am1 = power_alpha_minus_one<E>(a, alpha);
        const double aa = am1 * a;
        const double f = epsilon / sigma * aa * sign;  // −dV/dr
        energy += epsilon / (alpha + 1.0) * aa * a;
        virial += f * r;
        force_sum += std::abs(f);
        ++interacting;
        const double fr = f / r;
        force[2 * p.i] += fr * dx;
        force[2 * p.i + 1] += fr * dy;
        force[2 * p.j] -= fr * dx;
        force[2 * p.j + 1] -= fr * dy;
    }
    return {energy, virial, force_sum, interacting};
}

/// Dispatches on the law once, outside the loop.
inline ForceEvaluation dispatch_forces(const PairLaw& law, const Pair* pairs, std::size_t npairs,
                                       const double* position, const double* diameter, double lx, double ly,
                                       double* force) noexcept {
    const double a = law.alpha, e = law.epsilon;
    if (law.sides == Sides::single) {
        if (a == 1.0)
            return accumulate_forces<Exponent::linear, Sides::single>(pairs, npairs, position, diameter, lx, ly, a, e,
                                                                      force);
        if (a == 1.5)
            return accumulate_forces<Exponent::hertz, Sides::single>(pairs, npairs, position, diameter, lx, ly, a, e,
                                                                     force);
        return accumulate_forces<Exponent::general, Sides::single>(pairs, npairs, position, diameter, lx, ly, a, e,
                                                                   force);
    }
    if (a == 1.0)
        return accumulate_forces<Exponent::linear, Sides::double_sided>(pairs, npairs, position, diameter, lx, ly, a, e,
                                                                        force);
    if (a == 1.5)
        return accumulate_forces<Exponent::hertz, Sides::double_sided>(pairs, npairs, position, diameter, lx, ly, a, e,
                                                                       force);
    return accumulate_forces<Exponent::general, Sides::double_sided>(pairs, npairs, position, diameter, lx, ly, a, e,
                                                                     force);
}

/// The reference network as pairs with the minimum-image shift at \p position.
std::vector<Pair> network_pairs(const Packing& packing, const double* position);

}  // namespace jamvib::detail
