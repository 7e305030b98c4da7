// Certification of a lowest-K solve by one inertia count: the routes that find the lowest K
// on one shift (the block route, SLEPc's Krylov–Schur) converge to the eigenvalues nearest
// it, which can skip one whose start vector held little of it. ν(σ), the eigenvalues of K
// below σ from a MUMPS LDLᵀ of K − σI (Sylvester's law of inertia), decides: with σ just above
// the K-th computed eigenvalue it must count exactly the K modes plus the translations.
#include <algorithm>
#include <cmath>

#include "jamvib/error.hpp"
#include "spectrum/routes.hpp"
#include "spectrum/thresholds.hpp"

namespace jamvib::route {

namespace {

/// σ above the K-th computed eigenvalue by more than its error: a unit v with residual r has
/// an eigenvalue within ‖r‖ of its Rayleigh quotient, and the factorization's backward error
/// moves the counted eigenvalues by at most the zero threshold (its rounding scale); twice
/// both, so that the true K-th eigenvalue is counted. A σ within the zero threshold of 0 would
/// count the translations by the sign of their rounding: it is moved to twice the threshold
/// (above them all).
double shift_above(const Spectrum& s, std::size_t want, double zero) {
    const double r_max = *std::max_element(s.residuals.begin(), s.residuals.begin() + std::ptrdiff_t(want));
    const double sigma = s.eigenvalues[want - 1] + 2.0 * (r_max + zero);
    return sigma > -zero ? std::max(sigma, 2.0 * zero) : sigma;
}

/// Empties the arrays of \p s for a fresh solve (the counts and timings stay).
void clear_pairs(Spectrum& s) {
    s.eigenvalues.clear();
    s.frequencies.clear();
    s.residuals.clear();
    s.participation.clear();
    s.eigenvectors.clear();
    s.vectors_layout = VectorsLayout::gathered;  // the next solve's route says how it holds them
}

std::size_t pairs_below(const Spectrum& s, double sigma) {
    return std::size_t(std::count_if(s.eigenvalues.begin(), s.eigenvalues.end(), [&](double k) { return k < sigma; }));
}

}  // namespace

void certify_lowest(Problem& p, std::size_t want, bool bounded, const std::function<bool(std::size_t)>& solve) {
    Spectrum& s = p.s;
    if (s.size() < want)
        numerical_error("modes: the lowest-K solve returned " + std::to_string(s.size()) + " of " + std::to_string(want)
                        + " modes");
    if (bounded || !p.request.certify) {
        s.certified = bounded;
        return;
    }
    const double sigma = shift_above(s, want, p.zero);
    std::int64_t below = 0;
    {
        InertiaCounter counter(p.A());
        below = counts_below(counter, {sigma}, p.team)[0];
    }
    p.clock.mark("certify");
    // Non-trivial modes below σ: the translations lie below any σ above the zero threshold, and
    // above a negative one (shift_above never puts σ between).
    const std::int64_t modes = below - (sigma > 0 ? std::int64_t(s.n_zero_removed) : 0);
    s.inertia_below = below;
    s.inertia_shift = sigma;
    if (modes < std::int64_t(want))
        numerical_error("modes: the lowest " + std::to_string(want)
                        + " modes end at k = " + format_number(s.eigenvalues[want - 1]) + ", but K has only "
                        + std::to_string(modes) + " non-trivial eigenvalues below " + format_number(sigma)
                        + " by inertia: the solve returned spurious pairs");
    if (modes == std::int64_t(want)) {
        s.certified = true;
        return;
    }
    // A mode below the K-th was missed (or the K-th is degenerate with the next): solve again
    // for every counted mode, which must then all lie below σ; twice more modes if not.
    std::size_t ask = std::size_t(modes);
    for (int attempt = 0; attempt < 3; ++attempt) {
        clear_pairs(s);
        solve(std::min(ask, p.nontrivial));
        p.clock.mark("recompute");
        if (pairs_below(s, sigma) == std::size_t(modes)) {
            keep_lowest(s, want, p.request.vectors);
            s.certified = true;
            return;
        }
        ask *= 2;
    }
    numerical_error("modes: inertia counts " + std::to_string(modes) + " non-trivial modes below k = "
                    + format_number(sigma) + ", but shift-invert found " + std::to_string(pairs_below(s, sigma))
                    + " of them after three attempts (try -eps_ncv or a smaller --lowest)");
}

void enforce_residuals(Problem& p) { detail::enforce_residual_bound(p.s, std::max(p.tol, p.s.tolerance), p.shift); }

}  // namespace jamvib::route
