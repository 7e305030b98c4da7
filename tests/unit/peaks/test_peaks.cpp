// Peak finding and labelling on synthetic spectra whose lines are known by construction.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "jamvib/error.hpp"
#include "jamvib/peaks.hpp"

namespace jamvib {
namespace {

struct Line {
    double frequency, height;
};

// Gaussian lines of width `width` on a 1e-8 floor, sampled every `step`.
void synthetic(const std::vector<Line>& lines, double step, double width, std::vector<double>& w,
               std::vector<double>& d) {
    w.clear();
    d.clear();
    for (double x = 0; x <= 6.0; x += step) {
        double v = 1e-8;
        for (const Line& l : lines)
            v += l.height * std::exp(-0.5 * (x - l.frequency) * (x - l.frequency) / (width * width));
        w.push_back(x);
        d.push_back(v);
    }
}

// Full width at half maximum of a Gaussian of standard deviation sigma.
double fwhm(double sigma) { return 2.0 * std::sqrt(2.0 * std::log(2.0)) * sigma; }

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
    EXPECT_GT(peaks[3].prominence_decades, 2.5);    // 1e-5 line on a 1e-8 floor: 3 decades
    // Half height lies at 1.18 sigma, near the Gaussian's inflection point, where a chord
    // between grid points half a sigma apart misplaces the crossing by at most h²|g''|/(8|g'|)
    // = 0.01 sigma per side (0.9 % of the width); the 1e-8 floor under the 1e-5 line adds
    // 0.1 %, the cut at half of (line + floor). 2 % bounds both.
    for (const Peak& p : peaks) EXPECT_NEAR(p.width, fwhm(0.02), 0.02 * fwhm(0.02)) << p.frequency;
}

TEST(Peaks, WidthOfALorentzianAndOfAPeakOnAShoulder) {
    // A Lorentzian (the shape of a damped line) of half width g has FWHM 2g exactly.
    std::vector<double> w, d;
    const double g = 0.03;
    for (double x = 0; x <= 4.0; x += 0.002) {
        w.push_back(x);
        d.push_back(1e-8 + 1.0 / (1.0 + (x - 2.0) * (x - 2.0) / (g * g)) +
                    // a small line on the Lorentzian's flank, a decade above it
                    0.2 * std::exp(-0.5 * (x - 2.2) * (x - 2.2) / (0.005 * 0.005)));
    }
    const auto peaks = find_peaks(w, d);
    ASSERT_EQ(peaks.size(), 2u);
    // Linear interpolation of 1/(1+u²) between points 0.067 g apart near u = 1: error < 0.1 %.
    EXPECT_NEAR(peaks[0].width, 2 * g, 0.002 * 2 * g);
    // The small line stands on the Lorentzian's tail (D ≈ 0.022 there, 10 % of its top), which
    // lifts its flanks and pushes the half-height crossings outward: the measured width lies
    // between the bare line's FWHM and twice it.
    EXPECT_GT(peaks[1].width, fwhm(0.005));
    EXPECT_LT(peaks[1].width, 2 * fwhm(0.005));
}

TEST(Peaks, HarmonicsAndBeatsOfTwoModesAreLabelled) {
    const double w1 = 1.0, w2 = 1.37;
    std::vector<double> w, d;
    synthetic({{w1, 1.0},
               {w2, 0.8},
               {2 * w1, 1e-2},
               {3 * w1, 1e-3},
               {2 * w2, 1e-3},
               {w2 - w1, 1e-4},
               {w1 + w2, 1e-4},
               {2 * w1 - w2 + 1.0, 1e-5} /* = 1.63 = 2w1 - w2 + w1: order 4, not a candidate */,
               {2 * w2 - w1, 1e-4}},
              0.005, 0.01, w, d);
    const auto peaks = find_peaks(w, d);
    LabelOptions o;
    o.tolerance_factor = 1.0;
    const auto labelled = label_peaks(peaks, {w1, w2}, o).peaks;
    const double tol = 1e-3;
    auto expect = [&](double f, PeakKind kind, const std::string& text) {
        const LabeledPeak* p = near(labelled, f, tol);
        ASSERT_NE(p, nullptr) << "no peak near " << f;
        EXPECT_EQ(p->label.kind, kind) << f;
        EXPECT_EQ(p->label.text(), text) << f;
        if (kind != PeakKind::unidentified) {
            // The fundamentals are found at their exact centres (to the 1e-6 of the test
            // above), so the predictions built from them are exact to a few times that.
            EXPECT_NEAR(p->label.predicted, f, 1e-5);
            EXPECT_LE(p->label.error, p->tolerance);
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

TEST(Peaks, ShiftedFundamentalsCarryTheirHarmonicsAndBeats) {
    // The dynamical matrix says ω = 1 and 1.37; the measured lines sit at Ω₁ = 1.03 and
    // Ω₂ = 1.35 (an amplitude shift), and their combinations follow Ω, not ω. Small lines at
    // the harmonic-approximation positions 1.0, 2.0 and 3.0 are not what the motion makes
    // and must stay unlabelled, as must lines at positions no combination explains.
    const double w1 = 1.0, w2 = 1.37, W1 = 1.03, W2 = 1.35, sigma = 0.004;
    std::vector<Line> lines = {{W1, 1.0},      {W2, 0.7},       {2 * W1, 1e-2},      {3 * W1, 1e-3},
                               {2 * W2, 1e-3}, {W1 + W2, 1e-3}, {2 * W2 - W1, 1e-4}, {W2 - W1, 1e-4}};
    const std::vector<double> noise = {1.0, 2.0, 3.0, 0.6, 1.5, 2.2, 2.9, 4.4};
    for (double x : noise) lines.push_back({x, 1e-5});
    std::vector<double> w, d;
    synthetic(lines, 0.001, sigma, w, d);
    const auto a = label_peaks(find_peaks(w, d), {w1, w2}, LabelOptions{});
    ASSERT_EQ(a.fundamentals.size(), 2u);
    EXPECT_TRUE(a.fundamentals[0].measured && a.fundamentals[1].measured);
    EXPECT_NEAR(a.fundamentals[0].frequency, W1, 1e-6);  // parabola vertex of a Gaussian, as above
    EXPECT_NEAR(a.fundamentals[1].frequency, W2, 1e-6);
    EXPECT_NEAR(a.fundamentals[0].width, fwhm(sigma), 0.01 * fwhm(sigma));
    auto expect = [&](double f, const std::string& text, int order) {
        const LabeledPeak* p = near(a.peaks, f, 1e-4);
        ASSERT_NE(p, nullptr) << "no peak near " << f;
        EXPECT_EQ(p->label.text(), text) << f;
        EXPECT_EQ(p->order, order) << f;
        if (order <= 1) return;
        // Tolerance from the widths: ½√(δ_p² + (n₁δ_a)² + (n₂δ_b)²) at factor 1.
        const double da = a.fundamentals[p->label.mode1 - 1].width;
        const double db = p->label.n2 ? a.fundamentals[p->label.mode2 - 1].width : 0.0;
        const double want = 0.5
                            * std::sqrt(p->peak.width * p->peak.width + p->label.n1 * p->label.n1 * da * da
                                        + p->label.n2 * p->label.n2 * db * db);
        EXPECT_NEAR(p->tolerance, want, 1e-12 * want) << f;
        EXPECT_LE(p->label.error, p->tolerance) << f;
        EXPECT_NEAR(p->label.predicted, f, 1e-5) << f;  // built from Ω (1e-6 each), not ω
    };
    expect(W1, "w1", 1);
    expect(W2, "w2", 1);
    expect(2 * W1, "2w1", 2);
    expect(3 * W1, "3w1", 3);
    expect(2 * W2, "2w2", 2);
    expect(W1 + W2, "w1+w2", 2);
    expect(2 * W2 - W1, "2w2-w1", 3);
    expect(W2 - W1, "w2-w1", 2);
    for (double x : noise) {
        const LabeledPeak* p = near(a.peaks, x, 1e-4);
        ASSERT_NE(p, nullptr) << "noise line " << x << " not found";
        EXPECT_EQ(p->label.kind, PeakKind::unidentified) << x << " labelled " << p->label.text();
        EXPECT_EQ(p->order, 0);
    }
    EXPECT_EQ(a.peaks.size(), 8u + noise.size());
}

TEST(Peaks, RandomSmallPeaksAwayFromEveryCombinationStayUnlabelled) {
    // Two lines and 120 small peaks at random positions: a random peak farther than twice
    // its tolerance from every candidate combination must not be labelled; one inside the
    // tolerance may be (a chance coincidence the labeller cannot tell apart).
    const double W1 = 0.9, W2 = 1.3, sigma = 0.003;
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> pos(0.2, 5.8);
    std::vector<Line> lines = {{W1, 1.0}, {W2, 0.8}};
    std::vector<double> noise;
    while (noise.size() < 120) {
        const double x = pos(rng);
        bool clear = std::abs(x - W1) > 0.08 && std::abs(x - W2) > 0.08;      // outside the fundamentals' windows
        for (double y : noise) clear = clear && std::abs(x - y) > 6 * sigma;  // resolvable from each other
        if (clear) noise.push_back(x), lines.push_back({x, 1e-5});
    }
    std::vector<double> w, d;
    synthetic(lines, 0.001, sigma, w, d);
    PeakOptions po;
    po.max_peaks = 200;
    const auto a = label_peaks(find_peaks(w, d, po), {W1, W2}, LabelOptions{});
    const double width = fwhm(sigma);
    std::vector<std::pair<double, int>> candidates;  // frequency, n1² + n2²
    for (int k = 2; k <= 4; ++k) candidates.push_back({k * W1, k * k}), candidates.push_back({k * W2, k * k});
    for (int n1 = 1; n1 < 3; ++n1)
        for (int n2 = 1; n1 + n2 <= 3; ++n2) {
            candidates.push_back({n1 * W1 + n2 * W2, n1 * n1 + n2 * n2});
            candidates.push_back({std::abs(n1 * W1 - n2 * W2), n1 * n1 + n2 * n2});
            candidates.push_back({std::abs(n1 * W2 - n2 * W1), n1 * n1 + n2 * n2});
        }
    int checked = 0;
    for (double x : noise) {
        bool far = true;
        for (auto [f, nsq] : candidates) far = far && std::abs(x - f) > 2 * 0.5 * width * std::sqrt(1.0 + nsq);
        if (!far) continue;
        const LabeledPeak* p = near(a.peaks, x, 1e-4);
        ASSERT_NE(p, nullptr) << x;
        EXPECT_EQ(p->label.kind, PeakKind::unidentified) << x << " labelled " << p->label.text();
        ++checked;
    }
    EXPECT_GT(checked, 100);  // of 120: most random positions are far from the ~20 candidates
}

TEST(Peaks, ToleranceScalesWithTheWidths) {
    // A line displaced from 2Ω₁ by 1.5 × the combined half width is not a harmonic at
    // factor 1, and is at factor 2.
    const double sigma = 0.01, dw = fwhm(sigma);
    const double shift = 1.5 * 0.5 * std::sqrt(dw * dw + 4 * dw * dw);
    std::vector<double> w, d;
    synthetic({{1.0, 1.0}, {2.0 + shift, 1e-3}}, 0.001, sigma, w, d);
    const auto peaks = find_peaks(w, d);
    ASSERT_EQ(peaks.size(), 2u);
    LabelOptions o;
    EXPECT_EQ(label_peaks(peaks, {1.0}, o).peaks[1].label.kind, PeakKind::unidentified);
    o.tolerance_factor = 2.0;
    EXPECT_EQ(label_peaks(peaks, {1.0}, o).peaks[1].label.text(), "2w1");
}

TEST(Peaks, AFundamentalOutsideItsWindowIsNotMeasured) {
    // ω = 1 but the strong line sits at 1.08: outside the 5 % window, so mode 1 has no
    // measured line and the peak is unidentified; with a 10 % window it is mode 1's line. A
    // small line at 2ω = 2.0 is a harmonic of neither: no measured line at 1.0 makes it.
    std::vector<double> w, d;
    synthetic({{1.08, 1.0}, {2.0, 1e-3}}, 0.001, 0.005, w, d);
    const auto peaks = find_peaks(w, d);
    ASSERT_EQ(peaks.size(), 2u);
    LabelOptions o;
    auto a = label_peaks(peaks, {1.0}, o);
    EXPECT_FALSE(a.fundamentals[0].measured);
    EXPECT_EQ(a.fundamentals[0].frequency, 1.0);
    EXPECT_EQ(a.peaks[0].label.kind, PeakKind::unidentified);
    EXPECT_EQ(a.peaks[1].label.kind, PeakKind::unidentified);
    o.max_shift_relative = 0.1;
    a = label_peaks(peaks, {1.0}, o);
    EXPECT_TRUE(a.fundamentals[0].measured);
    EXPECT_EQ(a.peaks[0].label.text(), "w1");
    EXPECT_NEAR(a.peaks[0].label.error, 0.08, 1e-6);
    EXPECT_EQ(a.peaks[1].label.kind, PeakKind::unidentified);  // 2Ω = 2.16, far from 2.0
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
    const auto labelled = label_peaks(find_peaks(w, d, po), {w1, w2}, LabelOptions{1.0, 0.05, 4, 3, {}}).peaks;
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
    EXPECT_THROW(label_peaks({}, {1.0}, LabelOptions{0.0, 0.05, 4, 3, {}}), Error);   // tolerance 0
    EXPECT_THROW(label_peaks({}, {1.0}, LabelOptions{1.0, 1.0, 4, 3, {}}), Error);    // shift 100 %
    EXPECT_THROW(label_peaks({}, {1.0}, LabelOptions{1.0, 0.05, 4, 3, {2}}), Error);  // mode 2 of 1
    Peak no_width;
    no_width.frequency = 1.0;
    EXPECT_THROW(label_peaks({no_width}, {1.0}, LabelOptions{}), Error);
}

}  // namespace
}  // namespace jamvib
