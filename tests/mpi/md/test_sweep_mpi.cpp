// A sweep spread over the ranks equals the same sweep computed by one rank alone, bit for
// bit (points are independent runs; rank layout must not enter).
#include <gtest/gtest.h>

#include "jamvib/jamming.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/sweep.hpp"

using namespace jamvib;

TEST(SweepMpi, DistributedEqualsSerial) {
    JammingOptions jo;
    jo.n = 16;
    jo.delta_phi = 1e-4;
    jo.seed = 3;
    const Packing p = make_jammed_packing(jo);
    Spectrum s = vibration_spectrum(p, {1.0, Sides::single, 1.0});
    broadcast(s.frequencies);  // identical inputs on every rank
    broadcast(s.eigenvectors);
    SweepOptions o;
    o.perturbation.kind = PerturbationKind::mode;
    o.perturbation.mode = 5;
    o.md.law = PairLaw{1.0, Sides::single, 1.0};
    o.md.periods = 16;
    o.md.segment_periods = 8;
    o.energy_min = 1e-14;
    o.energy_max = 1e-6;
    o.count = 7;
    const SweepResult dist = run_sweep(p, s, o);
    o.distribute = false;
    const SweepResult serial = run_sweep(p, s, o);
    EXPECT_EQ(dist.density, serial.density);
    EXPECT_EQ(dist.contacts_mean, serial.contacts_mean);
    EXPECT_EQ(dist.contacts_missing, serial.contacts_missing);
    EXPECT_EQ(dist.energy_drift, serial.energy_drift);
    EXPECT_EQ(dist.omega, serial.omega);
    EXPECT_EQ(dist.E_1, serial.E_1);
    EXPECT_EQ(dist.E_c, serial.E_c);
    EXPECT_EQ(dist.computed, serial.computed);
}
