#pragma once
// Internal: a supernodal LDLᵀ, A = L S Lᵀ with S = diag(±1), whose pivoting stays inside
// each supernode (1 × 1 pivots only), for the symmetric indefinite K − σI of an interior
// spectrum slice, stored in CHOLMOD's supernodal layout so that supernodal_solve serves it.
//
// Why not MUMPS (whose LDLᵀ pivots freely): its solves cost several times those of
// supernodal_solve on blocks, and a slice spends most of its time in solves (docs/design.md,
// "Signed supernodal LDLᵀ"; jamvib modes --range on an interior interval). Why so
// little pivoting serves here: in a nested-dissection order the leading blocks are the
// Hessians of clamped patches, positive definite below their lowest mode, so negative pivots
// arise only as the patches grow past σ, in the separators (wide supernodes), where the
// pivoting inside the supernode has room to avoid the cancelling columns. It guarantees
// nothing: a pivot that cancels to near zero stops it (ok = false), and the caller checks the
// backward error of a solve and falls back to refinement or to MUMPS.
#include <cholmod.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace jamvib::detail {

/// The permuted lower triangle P A Pᵀ (column k holds the rows ≥ k of the unknowns in
/// elimination order), compressed by columns; rows within a column in any order.
struct PermutedLower {
    std::vector<int> starts, rows;
    std::vector<double> values;
};

/// P A Pᵀ from the lower triangle of A (compressed by columns: starts[n + 1], rows, values)
/// and CHOLMOD's permutation (perm[k] = the original index of the k-th unknown eliminated).
PermutedLower permuted_lower(std::size_t n, const int* starts, const int* rows, const double* values, const int* perm);

struct SignedFactorization {
    bool ok = false;              ///< every pivot nonzero and above the cancellation floor
    std::int64_t negative = 0;    ///< pivots below zero: eigenvalues of A below 0 (Sylvester)
    double smallest_pivot = 0.0;  ///< min |d_j| / max_j |a_jj|, the worst cancellation
};

/// The numeric factor L S Lᵀ = Q A Qᵀ on a supernodal symbolic analysis: Q is the analysis's
/// permutation with each supernode's columns reordered by its pivots, so `perm` and the row
/// indices `rows` (CHOLMOD's `s`) are the factor's own; `values` (xsize) is L in the
/// supernodal layout, column j scaled by √|d_j|, and `signs` (n) the diagonal of S in
/// elimination order.
struct SignedFactor {
    std::vector<double> values, signs;
    std::vector<int> perm, rows;
};

/// Factors the permuted matrix \p a (permuted_lower with symbolic.Perm) on the supernodal
/// \p symbolic analysis (cholmod_analyze with CHOLMOD_SUPERNODAL: super, pi, px, s, Perm,
/// xsize) into \p factor. Within a supernode the column of largest remaining |diagonal| is
/// eliminated next (1 × 1 pivots; without that choice pivots cancel in the wide supernodes of
/// the separators and the block Krylov–Schur stalls). A pivot |d_j| ≤ \p floor ·
/// max |a_jj| stops it with ok = false.
SignedFactorization signed_supernodal_factorize(const cholmod_factor& symbolic, const PermutedLower& a,
                                                SignedFactor& factor, double floor = 1e-14);

}  // namespace jamvib::detail
