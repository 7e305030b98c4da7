// MdOptions::trajectory: the frames a run hands out against an independent integration of
// the same kick (one NveIntegrator advanced straight to each frame's step).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "jamvib/error.hpp"
#include "jamvib/md.hpp"
#include "md_fixture.hpp"

using namespace jamvib;
using md_test::mode;
using md_test::packing;
using md_test::spectrum;

namespace {
struct Recorded {
    std::size_t step;
    double time;
    std::vector<double> position, velocity;
};

MdOptions short_run() {
    MdOptions o;
    o.law = {1.0, Sides::single, 1.0};
    o.steps = 3000;
    o.observe = ObserverSelection::parse("vacf,contacts");
    o.segment_periods = 1;
    return o;
}
}  // namespace

TEST(Trajectory, FramesMatchAnIndependentIntegrationOfTheSameKick) {
    const Packing& p = packing(1.0);
    const Spectrum& s = spectrum(1.0);
    const Perturbation kick = mode(5, 1e-12);
    MdOptions o = short_run();
    const std::size_t every = 37;  // not a multiple of the observers' sample interval
    std::vector<Recorded> frames;
    o.trajectory_every = every;
    o.trajectory = [&](const TrajectoryFrame& f) { frames.push_back({f.step, f.time, f.position, f.velocity}); };
    const MdResult r = run_vibration(p, s, kick, o);
    ASSERT_GT(r.steps % every, 0u) << "the test wants a last step off the frame grid";

    // Steps 0, every, 2 every, ..., and the last step; time = step dt.
    ASSERT_EQ(frames.size(), r.steps / every + 2);
    for (std::size_t k = 0; k + 1 < frames.size(); ++k) EXPECT_EQ(frames[k].step, k * every);
    EXPECT_EQ(frames.back().step, r.steps);
    for (const auto& f : frames) EXPECT_EQ(f.time, double(f.step) * r.timestep);

    // Frame 0 is the MS packing with the kick's velocities, exactly.
    const std::vector<double> v0 = perturbation_velocities(p, s, kick);
    EXPECT_EQ(frames[0].position, p.position);
    EXPECT_EQ(frames[0].velocity, v0);

    // Later frames against one integrator advanced in a single call to each frame's step.
    // The run stops at frames and samples, splitting velocity Verlet's fused kick
    // (v + h f + h f against v + dt f): rounding of 1 ulp per split, far below 1e-9 of the
    // velocity scale over 3000 steps of a harmonic (non-chaotic) motion.
    double v_scale = 0;
    for (double x : v0) v_scale = std::max(v_scale, std::abs(x));
    const double u_scale = v_scale / r.omega_1;  // amplitude of the slowest motion
    for (const std::size_t k : {std::size_t(1), frames.size() / 2, frames.size() - 1}) {
        NveIntegrator md(p, o.law, r.timestep);
        md.reset(v0);
        md.advance(frames[k].step);
        for (std::size_t d = 0; d < 2 * p.size(); ++d) {
            ASSERT_NEAR(frames[k].velocity[d], md.velocity()[d], 1e-9 * v_scale) << "frame " << k << " dof " << d;
            ASSERT_NEAR(frames[k].position[d], p.position[d] + md.displacement()[d], 1e-9 * u_scale + 1e-14)
                << "frame " << k << " dof " << d;
        }
    }
    // And the run itself is the one without a trajectory, up to that rounding.
    MdOptions plain = short_run();
    const MdResult q = run_vibration(p, s, kick, plain);
    ASSERT_EQ(q.vacf_density.size(), r.vacf_density.size());
    const double peak = *std::max_element(q.vacf_density.begin(), q.vacf_density.end());
    for (std::size_t k = 0; k < q.vacf_density.size(); ++k)
        EXPECT_NEAR(r.vacf_density[k], q.vacf_density[k], 1e-9 * peak);
    EXPECT_EQ(r.contacts_mean, q.contacts_mean);
}

TEST(Trajectory, AnIntervalWithoutAWriterIsAnInputError) {
    MdOptions o = short_run();
    o.trajectory_every = 10;
    EXPECT_THROW((void)run_vibration(packing(1.0), spectrum(1.0), mode(5, 1e-12), o), Error);
}
