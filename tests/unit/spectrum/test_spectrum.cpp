// Known-answer spectra, dense against SLEPc, zero modes and rattlers, mode files.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/models.hpp"
#include "jamvib/spectrum.hpp"
#include "spectrum_fixtures.hpp"

using namespace jamvib;
using spectrum_test::jammed;

namespace {
const auto* session_env = ::testing::AddGlobalTestEnvironment(new spectrum_test::SessionEnvironment);

SpectrumRequest request_for(SolverKind solver, SpectrumRequest::Which which = SpectrumRequest::Which::all,
                            std::size_t count = 0) {
    SpectrumRequest r;
    r.solver = solver;
    r.which = which;
    r.count = count;
    return r;
}

/// The first \p count modes of \p s (with vectors) against the dense \p d: eigenvalues to
/// 1e-9·k_max, residuals below 1e-8·k_max, participation to 1e-5, and eigenvectors up to sign
/// (|⟨v_d, v_s⟩| > 1 − 1e-6 for modes separated from their neighbours by > 1e-3 k).
void expect_lowest_match_dense(const Spectrum& s, const Spectrum& d, std::size_t count) {
    for (std::size_t k = 0; k < count; ++k) {
        EXPECT_NEAR(s.eigenvalues[k], d.eigenvalues[k], 1e-9 * d.k_max) << k;
        EXPECT_LT(s.residuals[k], 1e-8 * s.k_max);
        EXPECT_NEAR(s.participation[k], d.participation[k], 1e-5);
        const double gap =
            std::min(k > 0 ? d.eigenvalues[k] - d.eigenvalues[k - 1] : 1e300, d.eigenvalues[k + 1] - d.eigenvalues[k]);
        if (gap < 1e-3 * d.eigenvalues[k]) continue;
        double dot = 0;
        for (std::size_t q = 0; q < 2 * d.n; ++q) dot += d.vector(k)[q] * s.vector(k)[q];
        EXPECT_GT(std::abs(dot), 1 - 1e-6) << k;
    }
}
}  // namespace

// The compressed triangular crystal: every eigenvalue, including the degenerate ones that
// the lattice symmetry forces, against the analytic D(q). Tolerance 1e-11·k_max: LAPACK (dsytrd, dstedc) is
// backward stable (errors ~ m·ε·‖K‖ ≈ 1e-13‖K‖ at m = 48), the analytic values are exact.
TEST(KnownSpectra, TriangularCrystalDense) {
    for (double alpha : {1.0, 1.5})
        for (bool stressed : {true, false}) {
            const Packing p = spectrum_test::triangular_crystal(6, 4, 0.98);
            ASSERT_EQ(p.contacts.size(), 3u * 24u);  // 6 neighbours per disk
            const PairLaw law{alpha, Sides::single, 1.0};
            SpectrumRequest r = request_for(SolverKind::dense);
            r.hessian.stressed = stressed;
            const Spectrum s = dense_spectrum(p, law, r);
            const auto expect = spectrum_test::triangular_crystal_spectrum(6, 4, 0.98, law, stressed);
            ASSERT_EQ(s.size(), expect.size());
            EXPECT_EQ(s.n_zero_removed, 2u);
            EXPECT_EQ(s.n_rattlers, 0u);
            for (std::size_t k = 0; k < expect.size(); ++k)
                EXPECT_NEAR(s.eigenvalues[k], expect[k], 1e-11 * s.k_max) << k;
            // Degeneracy: the lowest nonzero eigenvalue (q = ±b/6 and its rotations) is at
            // least doubly degenerate, as the analytic list says.
            const double lowest = expect.front();
            const auto multiplicity = std::count_if(expect.begin(), expect.end(),
                                                    [&](double k) { return std::abs(k - lowest) < 1e-9 * s.k_max; });
            EXPECT_GE(multiplicity, 2);
            const auto found = std::count_if(s.eigenvalues.begin(), s.eigenvalues.end(),
                                             [&](double k) { return std::abs(k - lowest) < 1e-9 * s.k_max; });
            EXPECT_EQ(found, multiplicity);
            for (double res : s.residuals) EXPECT_LT(res, 1e-12 * s.k_max);
        }
}

// The same crystal with SLEPc: shift-invert for the lowest modes (degenerate clusters must
// come out with full multiplicity) and slicing over an interval. Tolerance 1e-9·k_max:
// the Krylov–Schur tolerance 1e-12 bounds the relative residual of the inverted problem.
// Both shift-invert routes: jamvib's block Krylov–Schur (block 8, which this 240-row matrix
// admits for 20 modes) and SLEPc's (block 0).
TEST(KnownSpectra, TriangularCrystalSlepc) {
    const Packing p = spectrum_test::triangular_crystal(12, 10, 0.99);
    const PairLaw law{1.5, Sides::single, 1.0};
    const auto expect = spectrum_test::triangular_crystal_spectrum(12, 10, 0.99, law, true);
    for (const std::size_t block : {std::size_t(8), std::size_t(0)}) {
        SpectrumRequest r = request_for(SolverKind::shift_invert, SpectrumRequest::Which::lowest, 20);
        r.tuning.block = block;
        const Spectrum low = slepc_spectrum(p, law, r, SolverKind::shift_invert);
        ASSERT_EQ(low.size(), 20u);
        for (std::size_t k = 0; k < 20; ++k)
            EXPECT_NEAR(low.eigenvalues[k], expect[k], 1e-9 * low.k_max) << "block " << block << " mode " << k;
        for (double res : low.residuals) EXPECT_LT(res, 1e-8 * low.k_max) << "block " << block;
    }
    SpectrumRequest range = request_for(SolverKind::slicing, SpectrumRequest::Which::range);
    range.omega_min = std::sqrt(expect[30]) * 0.999;
    range.omega_max = std::sqrt(expect[90]) * 1.001;
    const Spectrum sl = slepc_spectrum(p, law, range, SolverKind::slicing);
    std::vector<double> inside;
    for (double k : expect)
        if (std::sqrt(k) >= range.omega_min && std::sqrt(k) <= range.omega_max) inside.push_back(k);
    ASSERT_EQ(sl.size(), inside.size());
    for (std::size_t k = 0; k < inside.size(); ++k) EXPECT_NEAR(sl.eigenvalues[k], inside[k], 1e-9 * sl.k_max) << k;
    EXPECT_EQ(sl.n_zero_unexpected, 0u);
    EXPECT_EQ(sl.n_zero_removed, 2u);
}

// Two equal disks in a periodic box of width 2r (< 2σ): each touches the other directly and
// through the image, two contacts along x. Relative modes: 4V″ (along the bond) and 4V′/r
// (across it, negative: a compressed chain buckles), translations removed. Exact to rounding.
TEST(KnownSpectra, TwoDiskChain) {
    for (double alpha : {1.0, 1.5}) {
        const double r = 0.97;
        Packing p;
        p.box.edges = {2 * r, 5.0};
        p.position = {0.2, 2.0, 0.2 + r, 2.0};
        p.diameter = {1.0, 1.0};
        p.validate("two disks");
        p.contacts = {{0, 1}};
        p.rattler = {0, 0};  // 2 contacts each: keep both rows (they are the system)
        const PairLaw law{alpha, Sides::single, 1.0};
        const PairTerms t = evaluate_pair(law, r, 1.0);
        const Spectrum s = dense_spectrum(p, law, request_for(SolverKind::dense));
        ASSERT_EQ(s.size(), 2u);
        EXPECT_NEAR(s.eigenvalues[0], 4 * (-t.force / r), 1e-13);
        EXPECT_NEAR(s.eigenvalues[1], 4 * t.stiffness, 1e-13);
        EXPECT_EQ(s.n_negative, 1u);  // reported, not hidden
        EXPECT_LT(s.frequencies[0], 0.0);
        // Unequal masses: relative motion has reduced mass μ = m1 m2/(m1+m2), k = 2V″/μ.
        p.mass = {1.0, 3.0};
        const Spectrum w = dense_spectrum(p, law, request_for(SolverKind::dense));
        const double mu = 3.0 / 4.0;
        EXPECT_NEAR(w.eigenvalues[1], 2 * t.stiffness / mu, 1e-12);
        EXPECT_NEAR(w.eigenvalues[0], 2 * (-t.force / r) / mu, 1e-12);
        // Shift-invert at a target just below 0 factors K − σI by CHOLMOD when it is positive
        // definite; here it is not (the buckling mode), so CHOLMOD fails and MUMPS LDLᵀ takes
        // over: the same negative mode as the dense route (1e-12: both exact to rounding).
        const Spectrum q = slepc_spectrum(
            p, law, request_for(SolverKind::shift_invert, SpectrumRequest::Which::lowest, 1), SolverKind::shift_invert);
        ASSERT_EQ(q.size(), 1u);
        EXPECT_NEAR(q.eigenvalues[0], w.eigenvalues[0], 1e-12);
        EXPECT_EQ(q.n_negative, 1u);
    }
}

// The paper's three-disk model (appendix): one mobile disk held by three fixed disks. K is
// the 2×2 sum of the three pair blocks, whose eigenvalues follow from trace and determinant;
// computed here from the law directly. Fixed disks: no translations to remove.
TEST(KnownSpectra, ThreeDiskModel) {
    for (Sides sides : {Sides::single, Sides::double_sided}) {
        ThreeDiskOptions o;
        o.sides = sides;
        const Packing p = make_three_disk(o);
        const PairLaw law{o.alpha, sides, 1.0};
        double xx = 0, xy = 0, yy = 0;
        for (std::size_t j = 1; j < 4; ++j) {
            double dx, dy;
            p.separation(0, j, dx, dy);
            const double r = std::hypot(dx, dy), nx = dx / r, ny = dy / r;
            const PairTerms t = evaluate_pair(law, r, p.sigma(0, j));
            const double ten = -t.force / r;
            xx += t.stiffness * nx * nx + ten * (1 - nx * nx);
            xy += (t.stiffness - ten) * nx * ny;
            yy += t.stiffness * ny * ny + ten * (1 - ny * ny);
        }
        const double m = p.mass[0];
        const double tr = (xx + yy) / m, disc = std::hypot(0.5 * (xx - yy), xy) / m;
        const Spectrum s = dense_spectrum(p, law, request_for(SolverKind::dense));
        ASSERT_EQ(s.size(), 2u);
        EXPECT_EQ(s.n_zero_removed, 0u);
        EXPECT_NEAR(s.eigenvalues[0], tr / 2 - disc, 1e-12 * tr);
        EXPECT_NEAR(s.eigenvalues[1], tr / 2 + disc, 1e-12 * tr);
        // The SLEPc route assembles the same matrix through PETSc.
        const Spectrum q = slepc_spectrum(
            p, law, request_for(SolverKind::shift_invert, SpectrumRequest::Which::lowest, 2), SolverKind::shift_invert);
        ASSERT_EQ(q.size(), 2u);
        EXPECT_NEAR(q.eigenvalues[0], tr / 2 - disc, 1e-10 * tr);
        EXPECT_NEAR(q.eigenvalues[1], tr / 2 + disc, 1e-10 * tr);
    }
}

// Dense and SLEPc on the same jammed packing: eigenvalues to 1e-9·k_max and eigenvectors up
// to sign (|⟨v_d, v_s⟩| > 1 − 1e-6 for modes separated from their neighbours by > 1e-3 k).
TEST(DenseVsSlepc, JammedPacking) {
    const Packing p = jammed(64, 1e-3, 3);
    const PairLaw law{1.0, Sides::single, 1.0};
    SpectrumRequest r = request_for(SolverKind::dense, SpectrumRequest::Which::all);
    r.vectors = true;
    const Spectrum d = dense_spectrum(p, law, r);
    r.which = SpectrumRequest::Which::lowest;
    r.count = 12;
    const Spectrum s = slepc_spectrum(p, law, r, SolverKind::shift_invert);
    ASSERT_EQ(s.size(), 12u);
    EXPECT_EQ(s.n_rattlers, d.n_rattlers);
    EXPECT_NEAR(s.k_max, d.k_max, 1e-6 * d.k_max);
    expect_lowest_match_dense(s, d, 12);
    // Slicing over [ω_5, ω_40] returns exactly the dense modes inside.
    SpectrumRequest range = request_for(SolverKind::slicing, SpectrumRequest::Which::range);
    range.omega_min = 0.5 * (d.frequencies[4] + d.frequencies[5]);
    range.omega_max = 0.5 * (d.frequencies[40] + d.frequencies[41]);
    const Spectrum sl = slepc_spectrum(p, law, range, SolverKind::slicing);
    ASSERT_EQ(sl.size(), 36u);
    for (std::size_t k = 0; k < 36; ++k) EXPECT_NEAR(sl.eigenvalues[k], d.eigenvalues[k + 5], 1e-9 * d.k_max);
    // The dense range filter agrees as well.
    const Spectrum dr = dense_spectrum(p, law, range);
    ASSERT_EQ(dr.size(), 36u);
}

// The block route against dense on a mechanically stable packing large enough for it
// (N = 256 quenched from random positions at φ = 0.86, ~490 rows; the protocol's packing at a
// set Δφ takes seconds at this N): the lowest 40 on the CHOLMOD factor, and slicing in
// slices of ≤ 10 modes, whose interior slices use MUMPS's LDLᵀ. Tolerances as above (1e-12
// on the inverted operator).
TEST(DenseVsSlepc, BlockRouteOnAJammedPacking) {
    const Packing p = spectrum_test::quenched(256, 5);
    const PairLaw law{1.5, Sides::single, 1.0};
    SpectrumRequest r = request_for(SolverKind::dense, SpectrumRequest::Which::all);
    r.vectors = true;
    const Spectrum d = dense_spectrum(p, law, r);
    r.which = SpectrumRequest::Which::lowest;
    r.count = 40;
    const Spectrum s = slepc_spectrum(p, law, r, SolverKind::shift_invert);
    ASSERT_EQ(s.size(), 40u);
    ASSERT_EQ(s.stage_seconds.size() > 2 ? s.stage_seconds[2].first : "", "factor");  // the block route ran
    expect_lowest_match_dense(s, d, 40);
    SpectrumRequest range = request_for(SolverKind::slicing, SpectrumRequest::Which::range);
    range.omega_min = 0.5 * (d.frequencies[19] + d.frequencies[20]);
    range.omega_max = 0.5 * (d.frequencies[79] + d.frequencies[80]);
    range.tuning.slice_block = 10;
    const Spectrum sl = slepc_spectrum(p, law, range, SolverKind::slicing);
    ASSERT_EQ(sl.size(), 60u);
    EXPECT_GE(sl.slices, 6u);
    for (std::size_t k = 0; k < 60; ++k) {
        EXPECT_NEAR(sl.eigenvalues[k], d.eigenvalues[k + 20], 1e-9 * d.k_max) << k;
        EXPECT_LT(sl.residuals[k], 1e-8 * sl.k_max);
    }
    // A range from ω = 0 (no soft mode here) is the lowest ν(k_hi) − ν(0) modes: up to a
    // slice's worth they come from the one positive-definite shift (no slice), more are sliced
    // from halfway to the first nonzero mode (interior slices). The same 80 dense modes either
    // way.
    range.omega_min = 0.0;
    for (const std::size_t block : {100, 30}) {
        range.tuning.slice_block = block;
        const Spectrum low = slepc_spectrum(p, law, range, SolverKind::slicing);
        ASSERT_EQ(low.size(), 80u) << block;
        if (block >= 80) EXPECT_EQ(low.slices, 0u);
        else EXPECT_GE(low.slices, 3u);
        for (std::size_t k = 0; k < 80; ++k) {
            EXPECT_NEAR(low.eigenvalues[k], d.eigenvalues[k], 1e-9 * d.k_max) << k << ", block " << block;
            EXPECT_LT(low.residuals[k], 1e-8 * low.k_max);
        }
    }
}

// Rattlers: jammed packings near onset have them (fewer than 3 contacts). Their rows are
// dropped, eigenvector entries are zero, no extra zero mode appears. Then one contact-free
// rattler is declared mobile: its two zero modes must be reported by every solver.
TEST(ZeroModes, RattlersAndUnexpectedZeroModes) {
    const PairLaw law{1.0, Sides::single, 1.0};
    Packing p;
    std::size_t victim = 0;
    bool found = false;
    const std::vector<Contact> none;
    for (std::uint64_t seed = 1; seed < 40 && !found; ++seed) {
        p = jammed(64, 1e-4, seed);
        const std::vector<Contact> contacts = find_contacts(p);
        for (std::size_t i = 0; i < p.size() && !found; ++i) {
            if (!p.rattler[i]) continue;
            const bool touches = std::any_of(contacts.begin(), contacts.end(), [&](const Contact& c) {
                return std::size_t(c[0]) == i || std::size_t(c[1]) == i;
            });
            if (!touches) {
                victim = i;
                found = true;
            }
        }
    }
    ASSERT_TRUE(found) << "no packing with a contact-free rattler among 39 seeds";
    const auto n_rattlers = std::size_t(std::count(p.rattler.begin(), p.rattler.end(), 1));
    SpectrumRequest r = request_for(SolverKind::dense);
    r.vectors = true;
    const Spectrum d = dense_spectrum(p, law, r);
    EXPECT_EQ(d.n_rattlers, n_rattlers);
    EXPECT_EQ(d.n_zero_unexpected, 0u);
    EXPECT_EQ(d.n_negative, 0u);
    EXPECT_EQ(d.size(), 2 * (p.size() - n_rattlers) - 2);
    for (std::size_t k = 0; k < d.size(); ++k)
        for (std::size_t i = 0; i < p.size(); ++i)
            if (p.rattler[i]) {
                EXPECT_EQ(d.vector(k)[2 * i], 0.0);
                EXPECT_EQ(d.vector(k)[2 * i + 1], 0.0);
            }
    // Declare the contact-free rattler mobile: two extra zero modes.
    p.rattler[victim] = 0;
    const Spectrum z = dense_spectrum(p, law, request_for(SolverKind::dense));
    EXPECT_EQ(z.n_zero_unexpected, 2u);
    EXPECT_LT(std::abs(z.eigenvalues[0]), z.zero_threshold);
    const Spectrum zs = slepc_spectrum(p, law, request_for(SolverKind::shift_invert, SpectrumRequest::Which::lowest, 4),
                                       SolverKind::shift_invert);
    EXPECT_EQ(zs.n_zero_unexpected, 2u);
    SpectrumRequest range = request_for(SolverKind::slicing, SpectrumRequest::Which::range);
    range.omega_min = 0.0;
    range.omega_max = 0.5 * (z.frequencies[10] + z.frequencies[11]);
    const Spectrum zl = slepc_spectrum(p, law, range, SolverKind::slicing);
    EXPECT_EQ(zl.n_zero_unexpected, 2u);  // counted from inertias
    // A range from ω = 0 returns the two zero modes and then modes 3..11 of the dense list.
    ASSERT_EQ(zl.size(), 11u);
    for (std::size_t k = 0; k < 11; ++k) EXPECT_LT(zl.residuals[k], 1e-8 * zl.k_max) << "residual " << k;
    for (std::size_t k = 0; k < 11; ++k) EXPECT_NEAR(zl.eigenvalues[k], z.eigenvalues[k], 1e-9 * z.k_max) << k;
}

TEST(Solver, AutomaticChoiceAndBadInput) {
    const Packing p = jammed(32, 1e-2, 2);
    const PairLaw law{1.0, Sides::single, 1.0};
    EXPECT_EQ(compute_spectrum(p, law, {}).solver, "dense");
    SpectrumRequest bad;
    bad.which = SpectrumRequest::Which::lowest;
    bad.count = 0;
    EXPECT_THROW(compute_spectrum(p, law, bad), Error);
    bad.which = SpectrumRequest::Which::range;
    bad.omega_min = 2;
    bad.omega_max = 1;
    EXPECT_THROW(compute_spectrum(p, law, bad), Error);
    EXPECT_THROW(parse_solver("lapack"), Error);
}

// Mode files round-trip exactly; a damaged file is an input error naming it.
TEST(ModeFile, RoundTrip) {
    const Packing p = jammed(32, 1e-2, 4);
    const PairLaw law{1.0, Sides::single, 1.0};
    SpectrumRequest r;
    r.vectors = true;
    const Spectrum s = dense_spectrum(p, law, r);
    const std::string path = (std::filesystem::temp_directory_path() / "jamvib_test_modes.h5").string();
    write_modes(path, s, {"packing.h5", 1.0, Sides::single, true, true});
    ModeFileMetadata meta;
    const Spectrum t = read_modes(path, &meta);
    EXPECT_EQ(t.eigenvalues, s.eigenvalues);
    EXPECT_EQ(t.eigenvectors, s.eigenvectors);
    EXPECT_EQ(t.residuals, s.residuals);
    EXPECT_EQ(t.n, s.n);
    EXPECT_EQ(t.solver, "dense");
    EXPECT_EQ(t.n_zero_removed, 2u);
    EXPECT_EQ(meta.packing, "packing.h5");
    std::filesystem::remove(path);
    try {
        read_modes(path);
        FAIL();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_NE(std::string(e.what()).find("jamvib_test_modes.h5"), std::string::npos);
    }
}
