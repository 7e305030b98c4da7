// Peak finding and labelling on synthetic spectra whose lines are known by construction.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "jamvib/error.hpp"
#include "jamvib/peaks.hpp"

namespace jamvib {
namespace {

struct Line {
    double frequency, height;
};

// Gaussian lines of width `width` on a 1e-8 floor, sampled every `step`.
void synthetic(const std::vector<Line>& lines, double step, double width, std::vector<double>& w, std::vector<double>& d) {
    w.clear();
    d.clear();
    for (double x = 0; x <= 6.0; x += step) {
        double v = 1e-8;
        for (const Line& l : lines) v += l.height * std::exp(-0.5 * (x - l.frequency) * (x - l.frequency) / (width * width));
        w.push_back(x);
        d.push_back(v);
    }
}

const LabeledPeak* near(const std::vector<LabeledPeak>& peaks, double f, double tol) {
    for (const auto& p : peaks)
        if (std::abs(p.peak.frequency - f) < tol) return &p;
    return nullptr;
}

TEST(Peaks, GaussianLinesAreFoundAtTheirCentres) {
    std::vector<double> w, d;
    synthetic({{1.0, 1.0}, {1.37, 0.5}, {2.0, 1e-3}, {3.0031, 1e-5}}, 0.01, 0.02, w, d);
    const auto peaks = find_peaks(w, d);
    ASSERT_EQ(peaks.size(), 4u);
    // The parabola through log D is exact for a Gaussian line, so the only error is the other
    // lines' tails (< 1e-6 relative here) and rounding: 1e-6 is a safe bound.
    EXPECT_NEAR(peaks[0].frequency, 1.0, 1e-6);
    EXPECT_NEAR(peaks[1].frequency, 1.37, 1e-6);
    EXPECT_NEAR(peaks[2].frequency, 2.0, 1e-6);
    EXPECT_NEAR(peaks[3].frequency, 3.0031, 1e-6);  // off-grid centre
    EXPECT_GT(peaks[3].prominence_decades, 2.5);      // 1e-5 line on a 1e-8 floor: 3 decades
}

TEST(Peaks, HarmonicsAndBeatsOfTwoModesAreLabelled) {
    const double w1 = 1.0, w2 = 1.37;
    std::vector<double> w, d;
    synthetic({{w1, 1.0}, {w2, 0.8}, {2 * w1, 1e-2}, {3 * w1, 1e-3}, {2 * w2, 1e-3}, {w2 - w1, 1e-4},
               {w1 + w2, 1e-4}, {2 * w1 - w2 + 1.0, 1e-5} /* = 1.63 = 2w1 - w2 + w1: order 4, not a candidate */,
               {2 * w2 - w1, 1e-4}},
              0.005, 0.01, w, d);
    const auto peaks = find_peaks(w, d);
    LabelOptions o;
    o.resolution = 0.005;
    o.tolerance_factor = 1.0;
    const auto labelled = label_peaks(peaks, {w1, w2}, o);
    const double tol = 1e-3;
    auto expect = [&](double f, PeakKind kind, const std::string& text) {
        const LabeledPeak* p = near(labelled, f, tol);
        ASSERT_NE(p, nullptr) << "no peak near " << f;
        EXPECT_EQ(p->label.kind, kind) << f;
        EXPECT_EQ(p->label.text(), text) << f;
        if (kind != PeakKind::unidentified) {
            EXPECT_NEAR(p->label.predicted, f, 1e-12);
            EXPECT_LE(p->label.error, o.resolution);
        }
    };
    expect(w1, PeakKind::eigenfrequency, "w1");
    expect(w2, PeakKind::eigenfrequency, "w2");
    expect(2 * w1, PeakKind::harmonic, "2w1");
    expect(3 * w1, PeakKind::harmonic, "3w1");
    expect(2 * w2, PeakKind::harmonic, "2w2");
    expect(w2 - w1, PeakKind::beat, "w2-w1");
    expect(w1 + w2, PeakKind::beat, "w1+w2");
    expect(2 * w2 - w1, PeakKind::beat, "2w2-w1");
    expect(1.63, PeakKind::unidentified, "?");
    EXPECT_EQ(labelled.size(), 9u);
}

TEST(Peaks, ToleranceFollowsTheResolution) {
    // A line displaced by 3Δω from 2ω₁ is not called a harmonic at 1Δω tolerance, but is at 4Δω.
    std::vector<double> w, d;
    const double res = 0.005;
    synthetic({{1.0, 1.0}, {2.0 + 3 * res, 1e-3}}, res, 0.01, w, d);
    const auto peaks = find_peaks(w, d);
    ASSERT_EQ(peaks.size(), 2u);
    LabelOptions o;
    o.resolution = res;
    EXPECT_EQ(label_peaks(peaks, {1.0}, o)[1].label.kind, PeakKind::unidentified);
    o.tolerance_factor = 4.0;
    EXPECT_EQ(label_peaks(peaks, {1.0}, o)[1].label.text(), "2w1");
}

TEST(Peaks, PowerSpectrumOfANonlinearSignal) {
    // x(t) = cos(ω₁t) + cos(ω₂t) passed through a weak cubic x + 0.05 x³ generates
    // 3ω₁, 3ω₂, 2ω₁ ± ω₂, 2ω₂ ± ω₁ (order 3), the set a Hertzian nonlinearity produces.
    // The power spectrum is computed by a direct Hann-windowed DFT, an independent route
    // to the lines, so the labeller sees real leakage and sidelobes.
    const double w1 = 0.9, w2 = 1.3, dt = 0.2;
    const std::size_t n = 4096;
    std::vector<double> x(n);
    for (std::size_t k = 0; k < n; ++k) {
        const double s = std::cos(w1 * k * dt) + std::cos(w2 * k * dt);
        const double hann = 0.5 - 0.5 * std::cos(2 * std::numbers::pi * k / (n - 1));
        x[k] = (s + 0.05 * s * s * s) * hann;
    }
    const double resolution = 2 * std::numbers::pi / (n * dt);
    std::vector<double> w, d;
    for (double f = 0.05; f < 4.5; f += resolution / 4) {  // 4× zero-padded grid
        double re = 0, im = 0;
        for (std::size_t k = 0; k < n; ++k) {
            re += x[k] * std::cos(f * k * dt);
            im += x[k] * std::sin(f * k * dt);
        }
        w.push_back(f);
        d.push_back(re * re + im * im);
    }
    PeakOptions po;
    // Hann sidelobes sit at ±2.5, ±3.5, ... bins, −31 dB (power 8e-4) first and falling 18 dB per
    // octave: within 4 bins they are dropped by min_separation, beyond it they are below the
    // 1e-5 floor. The weakest true lines (3ω: amplitude 0.05/4, power 1.6e-4) stay above it.
    po.min_separation = 4 * resolution;
    po.floor_relative = 1e-5;
    const auto labelled = label_peaks(find_peaks(w, d, po), {w1, w2}, LabelOptions{resolution, 1.0, 4, 3, {}});
    std::vector<std::string> got;
    for (const auto& p : labelled) got.push_back(p.label.text());
    for (const char* want : {"w1", "w2", "3w1", "3w2", "2w1-w2" /* 0.5 */, "2w2-w1" /* 1.7 */}) {
        bool seen = false;
        for (const auto& g : got) seen = seen || g == want;
        EXPECT_TRUE(seen) << want;
    }
    for (const auto& p : labelled) EXPECT_NE(p.label.kind, PeakKind::unidentified) << p.peak.frequency;
}

TEST(Peaks, BadInputIsRejected) {
    EXPECT_THROW(find_peaks({0, 1}, {1, 2}), Error);
    EXPECT_THROW(find_peaks({0, 1, 2}, {1, -2, 1}), Error);
    EXPECT_THROW(find_peaks({0, 2, 1}, {1, 2, 1}), Error);
    EXPECT_THROW(label_peaks({}, {1.0}, LabelOptions{}), Error);  // resolution 0
    EXPECT_THROW(label_peaks({}, {1.0}, LabelOptions{0.1, 1, 4, 3, {2}}), Error);  // mode 2 of 1
}

}  // namespace
}  // namespace jamvib
