// A frequency range (or all modes) by the SLEPc routes: the modes below the zero threshold
// counted exactly from two inertias, and a range from ω = 0 that holds at most a slice's worth
// solved as the lowest K on one positive-definite shift, with no interior slice (more are
// sliced: route_slicing.cpp; docs/design.md, "Spectrum slicing driver").
#include <cmath>

#include "jamvib/error.hpp"
#include "spectrum/routes.hpp"

namespace jamvib::route {

RangeCounts count_range(Problem& p, InertiaCounter& counter) {
    const SpectrumRequest& request = p.request;
    Spectrum& s = p.s;
    const double zero = p.zero;
    // Interval in k = ω². Modes with |k| < zero_threshold (translations and any extra
    // zero modes) are below the interval; they are counted exactly from two inertias.
    RangeCounts r;
    r.k_lo = zero;
    r.k_hi = p.H.gershgorin_bound * (1.0 + 1e-8) + zero;
    if (request.which == SpectrumRequest::Which::range) {
        JAMVIB_VERIFY(request.omega_max > request.omega_min && request.omega_max > 0,
                      "modes: --range W1:W2 needs W2 > W1 and W2 > 0");
        r.k_lo = std::max(zero, request.omega_min > 0 ? request.omega_min * request.omega_min : 0.0);
        r.k_hi = std::min(r.k_hi, request.omega_max * request.omega_max);
    } else {
        JAMVIB_VERIFY(request.which == SpectrumRequest::Which::all,
                      "modes: slicing computes a frequency range (--range) or all modes, not the lowest K");
    }
    {
        const auto c = counts_below(counter, {-zero, zero}, p.team);
        s.n_negative = std::size_t(c[0]);
        s.n_zero_unexpected = std::size_t(std::max<std::int64_t>(0, c[1] - c[0] - std::int64_t(s.n_zero_removed)));
        r.below_zero = c[1];
    }
    // A range from ω = 0 without soft modes (negative or unexpected zero ones) holds the
    // lowest ν(k_hi) − ν(0) modes.
    if (r.k_lo <= zero && s.n_negative + s.n_zero_unexpected == 0) {
        const std::int64_t below_hi = counts_below(counter, {r.k_hi}, p.team)[0];
        r.lowest = std::size_t(std::max<std::int64_t>(0, below_hi - r.below_zero));
    }
    return r;
}

void range_as_lowest(Problem& p, std::size_t want, double k_hi) {
    const Spectrum& s = p.s;
    lowest_by_row_split(p, want);
    // The count says all of them lie below k_hi; a pair at or above it would mean a missed
    // one below.
    if (s.size() != want || (want > 0 && !(s.eigenvalues.back() < k_hi)))
        numerical_error("modes: the lowest " + std::to_string(want)
                        + " modes by inertia do not all lie in the range (shift-invert found "
                        + std::to_string(s.size()) + ")");
}

}  // namespace jamvib::route
