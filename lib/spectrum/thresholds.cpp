// The rounding-derived scales of the spectrum routes (thresholds.hpp).
#include "spectrum/thresholds.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "jamvib/error.hpp"

namespace jamvib::detail {

double zero_threshold(double k_max, std::size_t nnz) {
    constexpr double eps = std::numeric_limits<double>::epsilon();
    const double scale = 64.0 * eps * std::sqrt(double(std::max<std::size_t>(nnz, 1)));
    return std::max(scale * k_max, std::numeric_limits<double>::min());
}

double shift_below_zero(double zero_threshold, double bound) { return -std::max(1e-9 * bound, 8.0 * zero_threshold); }

double residual_bound(double k_max, double tol, std::size_t rows) {
    constexpr double eps = std::numeric_limits<double>::epsilon();
    return 10.0 * k_max * std::max(tol, eps * std::sqrt(double(std::max<std::size_t>(rows, 1))));
}

void enforce_residual_bound(Spectrum& s, double tol, double sigma) {
    constexpr double eps = std::numeric_limits<double>::epsilon();
    s.tolerance = tol;
    const double base = residual_bound(s.k_max, tol, s.n_dof);
    double k_low = std::numeric_limits<double>::infinity();
    for (double k : s.eigenvalues) k_low = std::min(k_low, k);
    const bool inverted = std::isfinite(sigma) && k_low > sigma;
    s.residual_bound = base;
    for (std::size_t i = 0; i < s.residuals.size(); ++i) {
        const double floor = inverted ? 10.0 * eps * s.k_max * (s.eigenvalues[i] - sigma) / (k_low - sigma) : 0.0;
        const double bound = base + floor;
        s.residual_bound = std::max(s.residual_bound, bound);
        if (s.residuals[i] <= bound) continue;
        numerical_error("modes: pair " + std::to_string(i + 1) + " of the " + std::to_string(s.residuals.size())
                        + " returned (k = " + format_number(s.eigenvalues[i]) + ") has residual |Kv - kv| = "
                        + format_number(s.residuals[i]) + ", above its bound " + format_number(bound)
                        + " = 10 k_max max(tolerance " + format_number(tol)
                        + ", eps sqrt(rows)) + the shift-invert rounding floor: not an eigenpair to the requested "
                          "tolerance (-eps_max_it, -eps_ncv or a looser tolerance)");
    }
}

}  // namespace jamvib::detail
