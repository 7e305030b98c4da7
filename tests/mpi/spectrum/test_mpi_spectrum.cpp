// The distributed Hessian and the SLEPc solvers on 1 and 2 ranks against the rank-independent
// dense route (so the 1-rank and 2-rank runs agree with each other through the same reference).
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <string>

#include "jamvib/analysis.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"
#include "unit/spectrum/spectrum_fixtures.hpp"

using namespace jamvib;

namespace {
const Packing& packing() {
    // Random bidisperse positions at φ = 0.86 quenched by the minimizer: a mechanically stable
    // packing, deterministic, so identical on every rank.
    static const Packing p = spectrum_test::quenched(128, 11);
    return p;
}
// The block routes' tests: an N = 256 packing, whose 494 rows hold a basis of 88 columns (and
// a block) twice over, its dense spectrum (made once for both), and the lowest 40 with vectors.
const Packing& block_route_packing() {
    static const Packing p = spectrum_test::quenched(256, 5);
    return p;
}
PairLaw linear_law() { return PairLaw{1.0, Sides::single, 1.0}; }
const Spectrum& block_route_dense() {
    static const Spectrum d = dense_spectrum(block_route_packing(), linear_law(), {});
    return d;
}
SpectrumRequest lowest_40_with_vectors() {
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::lowest;
    r.count = 40;
    r.vectors = true;
    return r;
}
}  // namespace

// Tolerance 1e-9·k_max: Krylov–Schur at tolerance 1e-12 on the inverted operator; the dense
// values are backward stable to ~1e-13 k_max.
TEST(MpiSpectrum, ShiftInvertMatchesDense) {
    const PairLaw law{1.0, Sides::single, 1.0};
    SpectrumRequest r;
    r.vectors = true;
    const Spectrum d = dense_spectrum(packing(), law, r);
    r.which = SpectrumRequest::Which::lowest;
    r.count = 20;
    const Spectrum s = slepc_spectrum(packing(), law, r, SolverKind::shift_invert);
    ASSERT_EQ(s.size(), 20u);
    for (std::size_t k = 0; k < 20; ++k) {
        EXPECT_NEAR(s.eigenvalues[k], d.eigenvalues[k], 1e-9 * d.k_max);
        EXPECT_LT(s.residuals[k], 1e-8 * s.k_max);
        EXPECT_NEAR(s.participation[k], d.participation[k], 1e-5);
    }
    // Gathered eigenvectors are complete on every rank: unit norm in the full 2N layout.
    for (std::size_t k = 0; k < 20; ++k) {
        double norm = 0;
        for (std::size_t q = 0; q < 2 * s.n; ++q) norm += s.vector(k)[q] * s.vector(k)[q];
        EXPECT_NEAR(norm, 1.0, 1e-12);
    }
}

TEST(MpiSpectrum, SlicingMatchesDense) {
    const PairLaw law{1.5, Sides::single, 1.0};
    const Spectrum d = dense_spectrum(packing(), law, {});
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::range;
    r.omega_min = 0.5 * (d.frequencies[9] + d.frequencies[10]);
    r.omega_max = 0.5 * (d.frequencies[89] + d.frequencies[90]);
    r.tuning.slice_block = 25;  // several slices, split points between ranks' inertias
    const Spectrum s = slepc_spectrum(packing(), law, r, SolverKind::slicing);
    ASSERT_EQ(s.size(), 80u);
    EXPECT_GT(s.slices, 1u);
    for (std::size_t k = 0; k < 80; ++k) EXPECT_NEAR(s.eigenvalues[k], d.eigenvalues[k + 10], 1e-9 * d.k_max);
    EXPECT_EQ(s.n_zero_unexpected, 0u);
    EXPECT_EQ(s.n_rattlers, d.n_rattlers);
}

/// The lowest 40 modes of \p s against dense \p d: eigenvalues, residuals, participation
/// and normalized vectors (tolerances as above: Krylov–Schur at 1e-12 on the inverted operator).
void expect_lowest_40(const Spectrum& s, const Spectrum& d) {
    ASSERT_EQ(s.size(), 40u);
    for (std::size_t k = 0; k < 40; ++k) {
        EXPECT_NEAR(s.eigenvalues[k], d.eigenvalues[k], 1e-9 * d.k_max);
        EXPECT_LT(s.residuals[k], 1e-8 * s.k_max);
        EXPECT_NEAR(s.participation[k], d.participation[k], 1e-5);
        double norm = 0;
        for (std::size_t q = 0; q < 2 * s.n; ++q) norm += s.vector(k)[q] * s.vector(k)[q];
        EXPECT_NEAR(norm, 1.0, 1e-12);
    }
}

bool has_stage(const Spectrum& s, const std::string& name) {
    for (const auto& [stage, seconds] : s.stage_seconds)
        if (stage == name) return true;
    return false;
}

// Lowest K with K ≥ 16 per rank on SLEPc's single-vector route (block = 0): on 2 ranks each
// rank solves one inertia-bounded slice on its own copy of K (Layout::replicated), on 1 rank
// the plain shift-invert runs; both against dense, and on 2 ranks also against one distributed
// factorization (Layout::distributed).
TEST(MpiSpectrum, LowestInRankSlicesMatchesDense) {
    const PairLaw law{1.0, Sides::single, 1.0};
    const Spectrum d = dense_spectrum(packing(), law, {});
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::lowest;
    r.count = 40;
    r.vectors = true;
    r.tuning.block = 0;
    r.tuning.layout = Layout::replicated;
    const Spectrum s = slepc_spectrum(packing(), law, r, SolverKind::shift_invert);
    r.tuning.layout = Layout::distributed;
    const Spectrum one = slepc_spectrum(packing(), law, r, SolverKind::shift_invert);
    expect_lowest_40(s, d);
    ASSERT_EQ(one.size(), 40u);
    if (world_size() > 1) EXPECT_EQ(s.slices, std::size_t(world_size()));
    for (std::size_t k = 0; k < 40; ++k) EXPECT_NEAR(s.eigenvalues[k], one.eigenvalues[k], 1e-9 * d.k_max);
}

// The default block route: on 2 ranks the basis is split by rows and every rank holds its own
// CHOLMOD factor (lowest_by_row_split: a "factor" stage, no inertia counts); on 1 rank the
// same function on a team of one. Beyond a slice's worth, slices (lowest_by_slices). Both
// against dense, on an N = 256 packing whose 494 rows hold the basis of 88 columns (and a
// block) twice over.
TEST(MpiSpectrum, LowestByRowSplitBasisMatchesDense) {
    const Packing& p = block_route_packing();
    const PairLaw law = linear_law();
    const Spectrum& d = block_route_dense();
    SpectrumRequest r = lowest_40_with_vectors();
    const Spectrum s = slepc_spectrum(p, law, r, SolverKind::shift_invert);
    expect_lowest_40(s, d);
    EXPECT_TRUE(has_stage(s, "factor"));
    EXPECT_FALSE(has_stage(s, "inertia"));
    EXPECT_EQ(s.n_zero_unexpected, 0u);
    // More than a slice's worth (slice_block 15): [0, k_top) bracketed by inertia and sliced
    // over the ranks (the interior slices on the supernodal LDLᵀ), the pairs above the lowest
    // 40 dropped, vectors included.
    r.tuning.slice_block = 15;
    const Spectrum sliced = slepc_spectrum(p, law, r, SolverKind::shift_invert);
    expect_lowest_40(sliced, d);
    EXPECT_TRUE(has_stage(sliced, "inertia"));
    EXPECT_GE(sliced.slices, 3u);
    EXPECT_EQ(sliced.solver, "slicing");
    EXPECT_EQ(s.solver, "shift-invert");
    EXPECT_EQ(sliced.eigenvectors.size(), 40 * 2 * sliced.n);
}

// The lowest K where K is distributed over the ranks (Layout::distributed): the block route
// on one MUMPS factor shared by the ranks, the basis by K's rows (lowest_by_distributed_block:
// a "factor" stage; on 1 rank the layout is replicated and the row-split route runs), against
// dense with vectors, and against SLEPc's Krylov–Schur on the same distributed factor (block
// 0, no "factor" stage). Tolerances as above.
TEST(MpiSpectrum, DistributedBlockRouteMatchesDense) {
    const Packing& p = block_route_packing();
    const PairLaw law = linear_law();
    const Spectrum& d = block_route_dense();
    SpectrumRequest r = lowest_40_with_vectors();
    r.tuning.layout = Layout::distributed;
    const Spectrum s = slepc_spectrum(p, law, r, SolverKind::shift_invert);
    expect_lowest_40(s, d);
    EXPECT_TRUE(s.certified);
    EXPECT_TRUE(has_stage(s, "factor"));
    EXPECT_EQ(s.layout, world_size() > 1 ? Layout::distributed : Layout::replicated);
    r.tuning.block = 0;
    const Spectrum slepc = slepc_spectrum(p, law, r, SolverKind::shift_invert);
    expect_lowest_40(slepc, d);
    EXPECT_FALSE(has_stage(slepc, "factor"));
    for (std::size_t k = 0; k < 40; ++k) EXPECT_NEAR(s.eigenvalues[k], slepc.eigenvalues[k], 1e-9 * d.k_max);
}

// A range from ω = 0 on both layouts. Each rank with its own copy of K (Layout::replicated): up to a slice's worth
// (slice_block 50 here), the lowest ν(k_hi) − ν(0) modes from the one positive-definite shift, the basis split by rows,
// no slice; with slice_block 20, slices spread over the ranks (interior ones on the supernodal LDLᵀ). One factorization
// shared by the ranks (Layout::distributed): slicing on the distributed factor. All find the
// dense modes (tolerances as above).
TEST(MpiSpectrum, RangeFromZeroMatchesDenseOnBothLayouts) {
    const PairLaw law{1.0, Sides::single, 1.0};
    const Spectrum d = dense_spectrum(packing(), law, {});
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::range;
    r.omega_min = 0.0;
    r.omega_max = 0.5 * (d.frequencies[49] + d.frequencies[50]);
    for (const auto [rank_slices, block] : {std::pair{true, 50}, std::pair{true, 20}, std::pair{false, 20}}) {
        r.tuning.layout = rank_slices ? Layout::replicated : Layout::distributed;
        r.tuning.slice_block = std::size_t(block);
        const Spectrum s = slepc_spectrum(packing(), law, r, SolverKind::slicing);
        ASSERT_EQ(s.size(), 50u) << "rank_slices " << rank_slices << ", block " << block;
        if (rank_slices && block == 50) EXPECT_EQ(s.slices, 0u);
        else EXPECT_GE(s.slices, 3u);
        for (std::size_t k = 0; k < 50; ++k) {
            EXPECT_NEAR(s.eigenvalues[k], d.eigenvalues[k], 1e-9 * d.k_max) << "rank_slices " << rank_slices;
            if (rank_slices) EXPECT_LT(s.residuals[k], 1e-8 * s.k_max);
        }
    }
}
