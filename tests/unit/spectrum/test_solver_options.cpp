// SpectrumRequest::solver_options (PETSc options for one solve) and the precedence of PETSc's
// global -jamvib_block over SolverTuning::block. The routes taken are told apart by their
// stages: the block route factors first ("factor"), SLEPc's Krylov–Schur has no such stage.
#include <gtest/gtest.h>
#include <petscsys.h>

#include <algorithm>
#include <string>

#include "jamvib/error.hpp"
#include "jamvib/spectrum.hpp"
#include "spectrum_fixtures.hpp"

using namespace jamvib;

namespace {

// The 12 × 10 triangular crystal (240 rows): the block route admits its lowest 20 modes.
struct Crystal {
    Packing packing = spectrum_test::triangular_crystal(12, 10, 0.99);
    PairLaw law{1.5, Sides::single, 1.0};
    std::vector<double> expect = spectrum_test::triangular_crystal_spectrum(12, 10, 0.99, law, true);
};

SpectrumRequest lowest(std::size_t count) {
    SpectrumRequest r;
    r.solver = SolverKind::shift_invert;
    r.which = SpectrumRequest::Which::lowest;
    r.count = count;
    return r;
}

bool has_stage(const Spectrum& s, const std::string& name) {
    return std::any_of(s.stage_seconds.begin(), s.stage_seconds.end(),
                       [&](const auto& st) { return st.first == name; });
}

bool global_option_set(const char* name) {
    PetscBool set = PETSC_FALSE;
    PetscOptionsHasName(nullptr, nullptr, name, &set);
    return set == PETSC_TRUE;
}

// Input errors carry their message; the kind is what the CLI maps to exit status 2.
template <typename F>
std::string input_error_of(F&& f) {
    try {
        f();
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input) << e.what();
        return e.what();
    }
    ADD_FAILURE() << "no error thrown";
    return {};
}

}  // namespace

// The options reach the solve (a rejected value fails it, as on the command line), apply to
// that call only (nothing is left in PETSc's database), and a value SLEPc reads gives the
// same modes as without it. Tolerance 1e-9·k_max against the analytic spectrum, as in
// KnownSpectra.TriangularCrystalSlepc (Krylov–Schur tolerance 1e-12 on the inverted problem).
TEST(SolverOptions, AppliedToOneSolveOnly) {
    const Crystal c;
    SpectrumRequest r = lowest(20);
    r.tuning.block = 0;  // SLEPc's Krylov–Schur, which reads -eps_*
    r.solver_options = {"-eps_tol", "abc"};
    const std::string bad = input_error_of([&] { slepc_spectrum(c.packing, c.law, r, SolverKind::shift_invert); });
    EXPECT_NE(bad.find("option rejected"), std::string::npos) << bad;
    EXPECT_FALSE(global_option_set("-eps_tol"));

    r.solver_options = {"-eps_ncv", "48", "-eps_type", "krylovschur"};
    const Spectrum s = compute_spectrum(c.packing, c.law, r);
    ASSERT_EQ(s.size(), 20u);
    for (std::size_t k = 0; k < 20; ++k) EXPECT_NEAR(s.eigenvalues[k], c.expect[k], 1e-9 * s.k_max) << k;
    EXPECT_FALSE(has_stage(s, "factor"));
    for (const char* name : {"-eps_ncv", "-eps_type"}) EXPECT_FALSE(global_option_set(name)) << name;
}

// A value the Session (or the command line) set is overridden for the call and back after it.
TEST(SolverOptions, RestoresTheSessionValue) {
    const Crystal c;
    ASSERT_EQ(PetscOptionsSetValue(nullptr, "-eps_ncv", "60"), 0);
    SpectrumRequest r = lowest(20);
    r.tuning.block = 0;
    r.solver_options = {"-eps_ncv", "48"};
    const Spectrum s = compute_spectrum(c.packing, c.law, r);
    EXPECT_EQ(s.size(), 20u);
    char value[32] = {};
    PetscBool set = PETSC_FALSE;
    PetscOptionsGetString(nullptr, nullptr, "-eps_ncv", value, sizeof value, &set);
    EXPECT_TRUE(set);
    EXPECT_EQ(std::string(value), "60");
    PetscOptionsClearValue(nullptr, "-eps_ncv");
}

// Bad input, each named: a word that is no option, an option for the dense solver (checked
// before it runs), and an option no solver of the call read (the block route reads no -eps_*).
TEST(SolverOptions, BadInputIsNamed) {
    const Crystal c;
    SpectrumRequest r = lowest(20);
    r.solver_options = {"eps_ncv", "48"};
    std::string m = input_error_of([&] { compute_spectrum(c.packing, c.law, r); });
    EXPECT_NE(m.find("'eps_ncv'"), std::string::npos) << m;

    r.solver = SolverKind::dense;
    r.solver_options = {"-eps_ncv", "48"};
    m = input_error_of([&] { compute_spectrum(c.packing, c.law, r); });
    EXPECT_NE(m.find("dense"), std::string::npos) << m;
    EXPECT_NE(m.find("-eps_ncv"), std::string::npos) << m;

    r.solver = SolverKind::shift_invert;
    r.tuning.block = 8;
    r.solver_options = {"-eps_nvc", "48"};
    m = input_error_of([&] { compute_spectrum(c.packing, c.law, r); });
    EXPECT_NE(m.find("-eps_nvc"), std::string::npos) << m;
    EXPECT_NE(m.find("not used"), std::string::npos) << m;
    EXPECT_FALSE(global_option_set("-eps_nvc"));
}

// PETSc's global -jamvib_block fills the block size only where the caller left it automatic:
// an explicit SolverTuning::block wins (block route: a "factor" stage), the automatic one
// takes the option (0: SLEPc's route, no "factor" stage). Both give the analytic modes.
TEST(SolverOptions, ExplicitBlockWinsOverTheGlobalOption) {
    const Crystal c;
    ASSERT_EQ(PetscOptionsSetValue(nullptr, "-jamvib_block", "0"), 0);
    SpectrumRequest r = lowest(20);
    r.tuning.block = 8;
    const Spectrum explicit_block = compute_spectrum(c.packing, c.law, r);
    r.tuning.block = SolverTuning::automatic_block;
    const Spectrum from_option = compute_spectrum(c.packing, c.law, r);
    PetscOptionsClearValue(nullptr, "-jamvib_block");
    EXPECT_TRUE(has_stage(explicit_block, "factor"));
    EXPECT_FALSE(has_stage(from_option, "factor"));
    ASSERT_EQ(explicit_block.size(), 20u);
    ASSERT_EQ(from_option.size(), 20u);
    for (std::size_t k = 0; k < 20; ++k) {
        EXPECT_NEAR(explicit_block.eigenvalues[k], c.expect[k], 1e-9 * explicit_block.k_max) << k;
        EXPECT_NEAR(from_option.eigenvalues[k], c.expect[k], 1e-9 * from_option.k_max) << k;
    }
}
