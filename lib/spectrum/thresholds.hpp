#pragma once
// Internal: the scales every spectrum route shares, derived from rounding (docs/design.md,
// "Zero threshold, shift and residual bound"): which |k| counts as zero, the shift below the
// spectrum, and the residual every returned pair must meet.
#include <cstddef>

#include "jamvib/spectrum.hpp"

namespace jamvib::detail {

/// |k| below this counts as a zero mode: 64 ε √nnz k_max, with nnz the stored entries of K
/// (both triangles). The translations' eigenvalues of the stored K are off zero by the
/// rounding of its row sums and of a factorization's backward error, ε √nnz k_max in size
/// for random rounding; 64 is the margin. Units of k (absolute). Never below the smallest
/// normal double times k_max's scale (a zero K gives the smallest normal double).
double zero_threshold(double k_max, std::size_t nnz);

/// The shift σ < 0 of the positive-definite factor K − σI "just below 0": −max(1e-9 \p bound,
/// 8 × the zero threshold), with \p bound ≥ k_max (Gershgorin). Below every translation's
/// rounded eigenvalue (8 × the threshold, which grows as √nnz), and no closer to 0 than 1e-9 of
/// the spectrum's width: (K − σI)⁻¹ then has norm ≤ 1e9/k_max even where K has exact zero
/// modes that are not deflated (a mobile rattler), which keeps the inverted problem's rounding
/// below the tolerance of its other modes; soft modes at k₁ ~ 1e-10 k_max stay separated in
/// (k − σ)⁻¹ by (k₂ − k₁)/(k₂ − σ), enough for Krylov–Schur.
double shift_below_zero(double zero_threshold, double bound);

/// The largest residual ‖Kv − kv‖ (unit v) a returned pair may have: 10 k_max max(tol,
/// ε √rows). A shift-and-invert pair converged to ‖(K − σI)⁻¹v − θv‖ ≤ tol |θ| has
/// ‖Kv − kv‖ ≤ tol ‖K − σI‖ ≈ tol k_max (the scale is k_max, not |k|: a backward-stable
/// solve meets an absolute error ε k_max at any k); ε √rows is the rounding floor of the
/// vectors' inner products, and 10 covers k_max being a Lanczos estimate and ‖K − σI‖ ≥ k_max.
double residual_bound(double k_max, double tol, std::size_t rows);

/// Checks every pair of \p s against residual_bound(s.k_max, tol, s.n_dof) plus, where the
/// pairs came from shift-and-invert at \p sigma (< the lowest of them; NaN: a direct solve,
/// no such term), the rounding floor of the inverted operator, 10 ε k_max (k − σ)/(k_low − σ):
/// (K − σI)⁻¹ is applied to ε of its norm 1/(k_low − σ), which the back-transform to k
/// multiplies by (k − σ) k_max; it matters only where K has near-zero modes that are not
/// deflated (a mobile rattler: k_low ≈ 0). Sets s.tolerance = \p tol and s.residual_bound to
/// the largest pair bound; throws jamvib::Error (numerical) naming the first pair above its
/// bound (or NaN).
void enforce_residual_bound(Spectrum& s, double tol, double sigma);

}  // namespace jamvib::detail
