#pragma once
// Shared helpers of the hard-case suite (issue 5).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "jamvib/jamming.hpp"
#include "jamvib/spectrum.hpp"

namespace hard {

/// A jammed packing from the library's protocol. The protocol can miss a target for an
/// unlucky seed (it then throws); the hard cases are about the states it returns, so a
/// few consecutive seeds are tried and the test fails only if all of them miss.
inline jamvib::Packing jammed(std::size_t n, double delta_phi, double alpha, std::uint64_t seed = 1,
                              double polydispersity = 0.0, double diameter_ratio = 1.4, double large_fraction = 0.5) {
    std::string last;
    for (std::uint64_t s = seed; s < seed + 12; ++s) {
        jamvib::JammingOptions o;
        o.n = n;
        o.delta_phi = delta_phi;
        o.alpha = alpha;
        o.seed = s;
        o.polydispersity = polydispersity;
        o.diameter_ratio = diameter_ratio;
        o.large_fraction = large_fraction;
        try {
            return jamvib::make_jammed_packing(o);
        } catch (const std::exception& e) {
            last = e.what();
        }
    }
    ADD_FAILURE() << "no seed in [" << seed << ", " << seed + 12 << ") jammed: " << last;
    return {};
}

/// All modes of the dense route with vectors.
inline jamvib::Spectrum dense_all(const jamvib::Packing& p, const jamvib::PairLaw& law, bool vectors = false) {
    jamvib::SpectrumRequest r;
    r.vectors = vectors;
    r.solver = jamvib::SolverKind::dense;
    return jamvib::compute_spectrum(p, law, r);
}

/// The mechanical-stability checks every jammed state must pass, with the bounds of the
/// issue: exactly the two translations deflated, no further zero mode, none negative, and
/// every remaining eigenvalue positive.
inline void expect_stable_spectrum(const jamvib::Spectrum& s, const std::string& what) {
    EXPECT_EQ(s.n_zero_removed, 2u) << what;
    EXPECT_EQ(s.n_zero_unexpected, 0u) << what;
    EXPECT_EQ(s.n_negative, 0u) << what;
    ASSERT_FALSE(s.eigenvalues.empty()) << what;
    EXPECT_GT(s.eigenvalues.front(), s.zero_threshold) << what;
    EXPECT_EQ(s.eigenvalues.size(), s.n_dof - 2) << what;
}

}  // namespace hard
