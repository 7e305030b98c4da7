// Binned densities, force distributions and the law ratios γ_ω ∝ Δφ^0.25, γ_F ∝ Δφ^0.5.
#include <gtest/gtest.h>

#include <cmath>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/spectral_analysis.hpp"

using namespace jamvib;

// Hand-counted case: values {0.1, 0.2, 0.6, 0.9, 1.0} on 2 bins over [0, 1]:
// 2 in [0, 0.5), 3 in [0.5, 1] → D = 2/(5·0.5), 3/(5·0.5). Exact.
TEST(BinnedDensity, HandCounted) {
    const BinnedDensity d = binned_density({0.1, 0.2, 0.6, 0.9, 1.0}, 2, 0.0, 1.0);
    EXPECT_DOUBLE_EQ(d.density[0], 0.8);
    EXPECT_DOUBLE_EQ(d.density[1], 1.2);
    EXPECT_DOUBLE_EQ(d.integral(), 1.0);
    // Ensemble: equal weight per set, so the average of {0.1} and {0.9, 0.9, 0.9} is 1, 1.
    const BinnedDensity e = ensemble_density({{0.1}, {0.9, 0.9, 0.9}}, 2, 0.0, 1.0);
    EXPECT_DOUBLE_EQ(e.density[0], 1.0);
    EXPECT_DOUBLE_EQ(e.density[1], 1.0);
    EXPECT_EQ(e.sets, 2u);
    EXPECT_THROW(binned_density({0.5}, 0, 0.0, 1.0), Error);
    EXPECT_DOUBLE_EQ(law_ratio({{2.0, 4.0}}, {{1.0, 2.0}}), 2.0);
    const auto n = normalized_by_set_mean({{1.0, 3.0}});
    EXPECT_DOUBLE_EQ(n[0][0], 0.5);
}

// The paper's Fig. 1(c): for linear and Hertz packings sharing a contact network, overlaps
// scale as δ ∝ Δφ, so F_H/F_L ∝ δ^0.5 and √(k_H/k_L) ∝ δ^0.25. Over two decades of Δφ on
// small ensembles the fitted exponents must be 0.5 and 0.25 within 0.05 (ensemble scatter
// of the per-Δφ ratios is a few per cent at N = 32; a wrong law would give 0 or 1).
TEST(LawRatios, ScalingWithDeltaPhi) {
    const std::vector<double> dphis = {1e-4, 1e-2};
    std::vector<double> gw, gf;
    for (double dphi : dphis) {
        std::vector<std::vector<double>> wl, wh, fl, fh;
        for (std::uint64_t seed = 1; seed <= 12 && wl.size() < 3; ++seed) {
            JammingOptions o;
            o.n = 32;
            o.delta_phi = dphi;
            o.seed = seed;
            Packing lin;
            try {
                lin = make_jammed_packing(o);
            } catch (const Error&) {
                continue;  // the protocol may miss Δφ for a seed; another seed will do
            }
            bool same = false;
            const PairLaw hertz{1.5, Sides::single, 1.0}, linear{1.0, Sides::single, 1.0};
            const Packing her = reminimize_with_law(lin, hertz, &same);
            if (!same) continue;
            wl.push_back(compute_spectrum(lin, linear).frequencies);
            wh.push_back(compute_spectrum(her, hertz).frequencies);
            fl.push_back(contact_force_magnitudes(lin, linear));
            fh.push_back(contact_force_magnitudes(her, hertz));
        }
        ASSERT_GE(wl.size(), 2u) << "too few packings with identical networks at dphi " << dphi;
        gw.push_back(law_ratio(wh, wl));
        gf.push_back(law_ratio(fh, fl));
        // Each density integrates to one.
        EXPECT_NEAR(ensemble_density(wl, 30, 0.0, 3.0).integral(), 1.0, 1e-12);
    }
    const double span = std::log(dphis[1] / dphis[0]);
    EXPECT_NEAR(std::log(gw[1] / gw[0]) / span, 0.25, 0.05);
    EXPECT_NEAR(std::log(gf[1] / gf[0]) / span, 0.5, 0.05);
}
