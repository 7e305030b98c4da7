// Energy sweeps: staged (interrupted) and resumed sweeps match an uninterrupted one, and
// the bisected E_c brackets the first contact break.
#include <gtest/gtest.h>

#include <unistd.h>
#include <cmath>

#include <filesystem>

#include "jamvib/sweep.hpp"
#include "md_fixture.hpp"

using namespace jamvib;

namespace {
SweepOptions small_sweep(const std::string& dir) {
    SweepOptions o;
    o.perturbation = md_test::mode(12, 1e-16);
    o.md.law = PairLaw{1.0, Sides::single, 1.0};
    o.md.periods = 16;
    o.md.segment_periods = 8;
    o.energy_min = 1e-14;
    o.energy_max = 1e-7;
    o.count = 8;
    o.checkpoint_dir = dir;
    return o;
}
std::string scratch(const std::string& name) {
    const auto p = std::filesystem::temp_directory_path() / ("jamvib_md_" + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(p);
    return p.string();
}
}  // namespace

// Each point's run depends only on its energy, so a sweep stopped after 3 points and
// resumed from the checkpoint files must reproduce the uninterrupted one bit for bit.
TEST(Sweep, InterruptedSweepResumesAndMatches) {
    const Packing& p = md_test::packing(1.0);
    const Spectrum& s = md_test::spectrum(1.0);
    const std::string d1 = scratch("full"), d2 = scratch("staged");
    const SweepResult full = run_sweep(p, s, small_sweep(d1));
    ASSERT_TRUE(full.complete);
    SweepOptions staged = small_sweep(d2);
    staged.stop_after = 3;
    const SweepResult part = run_sweep(p, s, staged);
    EXPECT_FALSE(part.complete);
    EXPECT_EQ(part.computed, 3u);
    staged.stop_after = 0;
    staged.resume = true;
    const SweepResult done = run_sweep(p, s, staged);
    ASSERT_TRUE(done.complete);
    EXPECT_EQ(done.resumed, 3u);
    EXPECT_EQ(done.computed, 5u);
    EXPECT_EQ(done.density, full.density);
    EXPECT_EQ(done.omega, full.omega);
    EXPECT_EQ(done.contacts_mean, full.contacts_mean);
    EXPECT_EQ(done.contacts_missing, full.contacts_missing);
    EXPECT_EQ(done.E_c, full.E_c);
    EXPECT_EQ(done.E_1, full.E_1);
    // A checkpoint made with other options is not reused.
    SweepOptions other = small_sweep(d2);
    other.resume = true;
    other.md.periods = 17;
    const SweepResult fresh = run_sweep(p, s, other);
    EXPECT_EQ(fresh.resumed, 0u);
    std::filesystem::remove_all(d1);
    std::filesystem::remove_all(d2);
}

// E_c is the geometric midpoint of a bracket narrower than 1 %: an independent run at its
// upper end must break a contact and one at its lower end must not (each run depends only
// on its energy, so this re-derives the bracket from scratch rather than reading it back).
// Runs just outside the bracket are not checked: in a finite run breaking is not monotone
// in E near E_c (this packing flickers over ~8 % below it; see SweepResult::E_c). N_c(E)
// is the exact initial count below the grid's first break and E_1 lies above E_c.
TEST(Sweep, ContactBreakingEnergiesAreBracketed) {
    const Packing& p = md_test::packing(1.0);
    const Spectrum& s = md_test::spectrum(1.0);
    SweepOptions o = small_sweep("");
    const SweepResult r = run_sweep(p, s, o);
    ASSERT_TRUE(std::isfinite(r.E_c));
    ASSERT_TRUE(std::isfinite(r.E_1));
    EXPECT_GE(r.E_1, r.E_c);
    const double lo = r.E_c_bracket[0], hi = r.E_c_bracket[1];
    EXPECT_LT(lo, r.E_c);
    EXPECT_GT(hi, r.E_c);
    EXPECT_LE(hi / lo - 1.0, o.bisection_tolerance);
    EXPECT_NEAR(std::sqrt(lo * hi), r.E_c, 1e-12 * r.E_c);
    MdOptions probe = o.md;
    probe.observe.contacts = true;
    Perturbation pert = o.perturbation;
    pert.energy_per_particle = hi;
    EXPECT_TRUE(run_vibration(p, s, pert, probe).contact_broken);
    pert.energy_per_particle = lo;
    EXPECT_FALSE(run_vibration(p, s, pert, probe).contact_broken);
    // Below the grid point just under the first broken grid point nothing breaks.
    std::size_t first = 0;
    while (first < r.contact_broken.size() && !r.contact_broken[first]) ++first;
    ASSERT_GT(first, 0u);
    EXPECT_LE(r.energy_per_particle[first - 1], lo);
    EXPECT_GE(r.energy_per_particle[first], hi);
    for (std::size_t k = 0; k < first; ++k) EXPECT_EQ(r.contacts_mean[k], double(r.contacts_initial));
    ASSERT_EQ(r.density.size(), r.energy_per_particle.size() * r.omega.size());
}
