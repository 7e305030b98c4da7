// The pair law against its definition and against finite differences.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "jamvib/error.hpp"
#include "jamvib/law.hpp"

using namespace jamvib;

TEST(PairLaw, MatchesDefinitionLinearAndHertz) {
    for (double alpha : {1.0, 1.5, 2.5}) {
        const PairLaw law{alpha, Sides::single, 1.0};
        const double sigma = 1.2, r = 1.1;
        const double delta = 1.0 - r / sigma;
        const PairTerms t = evaluate_pair(law, r, sigma);
        // Exact formulas; only rounding separates them (1e-15 relative).
        EXPECT_NEAR(t.energy, std::pow(delta, alpha + 1) / (alpha + 1), 1e-15 * t.energy);
        EXPECT_NEAR(t.force, std::pow(delta, alpha) / sigma, 1e-15 * t.force);
        EXPECT_NEAR(t.stiffness, alpha * std::pow(delta, alpha - 1) / (sigma * sigma), 1e-15 * t.stiffness);
    }
}

TEST(PairLaw, SingleSidedVanishesOutsideContact) {
    const PairLaw law{1.5, Sides::single, 1.0};
    const PairTerms t = evaluate_pair(law, 1.0000001, 1.0);
    EXPECT_EQ(t.energy, 0.0);
    EXPECT_EQ(t.force, 0.0);
    EXPECT_EQ(t.stiffness, 0.0);
    // Exactly at contact the overlap is zero, so single-sided terms vanish too.
    EXPECT_EQ(evaluate_pair(law, 1.0, 1.0).force, 0.0);
}

TEST(PairLaw, DoubleSidedPullsWhenStretched) {
    const PairLaw law{1.5, Sides::double_sided, 1.0};
    const PairTerms t = evaluate_pair(law, 1.01, 1.0);
    EXPECT_LT(t.force, 0.0);  // attractive
    EXPECT_NEAR(t.force, -std::pow(0.01, 1.5), 1e-15);
    EXPECT_NEAR(t.energy, std::pow(0.01, 2.5) / 2.5, 1e-18);
}

TEST(PairLaw, ForceAndStiffnessAreDerivatives) {
    // Central differences with h = 1e-6: truncation O(h²V''') ~ 1e-12, rounding O(eps V/h)
    // ~ 1e-13 at these magnitudes, so 1e-7 relative is a safe, still discriminating bound.
    for (Sides s : {Sides::single, Sides::double_sided})
        for (double alpha : {1.0, 1.5}) {
            const PairLaw law{alpha, s, 1.0};
            const double sigma = 1.2, h = 1e-6;
            for (double r : {1.05, 1.15, 1.25}) {
                if (s == Sides::single && r >= sigma) continue;
                const PairTerms t = evaluate_pair(law, r, sigma);
                const double dv =
                    (evaluate_pair(law, r + h, sigma).energy - evaluate_pair(law, r - h, sigma).energy) / (2 * h);
                const double df =
                    (evaluate_pair(law, r + h, sigma).force - evaluate_pair(law, r - h, sigma).force) / (2 * h);
                EXPECT_NEAR(-dv, t.force, 1e-7 * std::abs(t.force));
                EXPECT_NEAR(-df, t.stiffness, 1e-6 * std::abs(t.stiffness));
            }
        }
}

TEST(PairLaw, ValidateRejectsBadAlpha) {
    EXPECT_THROW((PairLaw{0.0}.validate()), std::exception);
    EXPECT_THROW((PairLaw{std::nan("")}.validate()), std::exception);
    EXPECT_NO_THROW((PairLaw{1.5}.validate()));
}

// Messages carry the offending value legibly: std::to_string printed 1e-9 as "-0.000000".
TEST(PairLaw, ValidationMessageNamesTheValue) {
    EXPECT_EQ(format_number(1e-16), "1e-16");
    EXPECT_EQ(format_number(3e-7), "3e-07");
    EXPECT_EQ(format_number(1.5), "1.5");
    EXPECT_EQ(format_number(-INFINITY), "-inf");
    try {
        PairLaw{-1e-9, Sides::single, 1.0}.validate();
        FAIL() << "a negative alpha was accepted";
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_NE(std::string(e.what()).find("got -1e-09"), std::string::npos) << e.what();
    }
}
