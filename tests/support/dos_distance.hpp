#pragma once
// Shared by the stochastic-DOS tests (unit KPM/SLQ, hard cases): the distance of a binned
// density from an exact spectrum, and uniform bin edges.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <vector>

#include "jamvib/kpm.hpp"

namespace jamvib_test {

/// W1 between the density \p d (on its edges) and the exact frequencies \p exact, divided by
/// the top edge: Σ_b |C_d(e_b) − C_exact(e_b)| Δ_b / e_B.
inline double wasserstein_relative(const jamvib::KpmDensity& d, const std::vector<double>& exact) {
    std::vector<double> w(exact);
    std::sort(w.begin(), w.end());
    double c = 0, w1 = 0;
    std::size_t below = 0;
    for (std::size_t b = 0; b + 1 < d.edges.size(); ++b) {
        const double width = d.edges[b + 1] - d.edges[b];
        c += d.density[b] * width;
        while (below < w.size() && w[below] <= d.edges[b + 1]) ++below;
        w1 += std::abs(c - double(below) / double(w.size())) * width;
    }
    return w1 / d.edges.back();
}

/// \p bins uniform bins over [0, hi]: bins + 1 edges.
inline std::vector<double> edges_to(double hi, std::size_t bins) {
    std::vector<double> e(bins + 1);
    for (std::size_t b = 0; b <= bins; ++b) e[b] = hi * double(b) / double(bins);
    return e;
}

}  // namespace jamvib_test
