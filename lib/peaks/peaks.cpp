#include "jamvib/peaks.hpp"

#include <algorithm>
#include <cmath>

#include "jamvib/error.hpp"

namespace jamvib {

std::vector<Peak> find_peaks(const std::vector<double>& omega, const std::vector<double>& density,
                             const PeakOptions& o) {
    const std::size_t n = density.size();
    JAMVIB_VERIFY(omega.size() == n, "peaks: omega and density differ in length (" + std::to_string(omega.size()) +
                                         " vs " + std::to_string(n) + ")");
    JAMVIB_VERIFY(n >= 3, "peaks: need at least 3 spectrum points");
    JAMVIB_VERIFY(o.floor_relative > 0.0 && o.floor_relative < 1.0, "peaks: floor_relative must be in (0, 1)");
    JAMVIB_VERIFY(o.min_separation >= 0.0 && o.min_prominence_decades >= 0.0,
                  "peaks: min_separation and min_prominence_decades must be >= 0");
    double dmax = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        JAMVIB_VERIFY(std::isfinite(density[i]) && density[i] >= 0.0 && std::isfinite(omega[i]),
                      "peaks: density and omega must be finite and density >= 0 (index " + std::to_string(i) + ")");
        if (i > 0) JAMVIB_VERIFY(omega[i] > omega[i - 1], "peaks: omega must be ascending");
        dmax = std::max(dmax, density[i]);
    }
    std::vector<Peak> out;
    if (!(dmax > 0.0)) return out;
    const double floor = o.floor_relative * dmax;
    std::vector<double> h(n);
    for (std::size_t i = 0; i < n; ++i) h[i] = std::log10(std::max(density[i], floor));
    for (std::size_t i = 1; i + 1 < n; ++i) {
        // A maximum rises strictly on its left and does not fall on its right (a plateau
        // counts once). The grid ends are never peaks (their prominence is undefined).
        if (!(h[i] > h[i - 1] && h[i] >= h[i + 1])) continue;
        if (density[i] < o.min_height_relative * dmax) continue;
        // Topographic prominence: on each side the lowest point before higher ground (or the
        // grid end); the peak stands above the higher of the two.
        double left_min = h[i], right_min = h[i];
        for (std::size_t k = i; k-- > 0 && h[k] <= h[i];) left_min = std::min(left_min, h[k]);
        for (std::size_t k = i + 1; k < n && h[k] <= h[i]; ++k) right_min = std::min(right_min, h[k]);
        const double base = std::max(left_min, right_min);
        const double prominence = h[i] - base;
        if (prominence < o.min_prominence_decades) continue;
        Peak p;
        p.index = i;
        p.height = density[i];
        p.prominence_decades = prominence;
        p.frequency = omega[i];
        // Vertex of the parabola through (i−1, i, i+1) of log D: exact for a Gaussian peak.
        const double denom = h[i - 1] - 2.0 * h[i] + h[i + 1];
        if (denom < 0.0) {
            const double shift = 0.5 * (h[i - 1] - h[i + 1]) / denom;
            p.frequency = omega[i] + std::clamp(shift, -0.5, 0.5) * (omega[i + 1] - omega[i - 1]) / 2.0;
        }
        out.push_back(p);
    }
    if (o.min_separation > 0.0 && out.size() > 1) {
        // Greedy from the highest: a lower maximum within min_separation of a kept one is its sidelobe.
        std::vector<Peak> by_height = out;
        std::sort(by_height.begin(), by_height.end(), [](const Peak& a, const Peak& b) { return a.height > b.height; });
        std::vector<Peak> kept;
        for (const Peak& p : by_height) {
            bool close = false;
            for (const Peak& k : kept) close = close || std::abs(k.frequency - p.frequency) < o.min_separation;
            if (!close) kept.push_back(p);
        }
        std::sort(kept.begin(), kept.end(), [](const Peak& a, const Peak& b) { return a.index < b.index; });
        out = std::move(kept);
    }
    if (out.size() > o.max_peaks) {
        std::sort(out.begin(), out.end(),
                  [](const Peak& a, const Peak& b) { return a.prominence_decades > b.prominence_decades; });
        out.resize(o.max_peaks);
        std::sort(out.begin(), out.end(), [](const Peak& a, const Peak& b) { return a.index < b.index; });
    }
    return out;
}

std::string to_string(PeakKind kind) {
    switch (kind) {
        case PeakKind::eigenfrequency: return "eigenfrequency";
        case PeakKind::harmonic: return "harmonic";
        case PeakKind::beat: return "beat";
        case PeakKind::unidentified: break;
    }
    return "unidentified";
}

std::string PeakLabel::text() const {
    auto term = [](int n, std::size_t mode) { return (n == 1 ? std::string() : std::to_string(n)) + "w" + std::to_string(mode); };
    switch (kind) {
        case PeakKind::eigenfrequency:
        case PeakKind::harmonic: return term(n1, mode1);
        case PeakKind::beat: return term(n1, mode1) + (sign > 0 ? "+" : "-") + term(n2, mode2);
        case PeakKind::unidentified: break;
    }
    return "?";
}

namespace {

struct Candidate {
    PeakLabel label;
    int order = 0;
    int rank = 0;  // eigenfrequency 0, harmonic 1, beat 2
};

bool better(const Candidate& a, const Candidate& b) {
    if (a.order != b.order) return a.order < b.order;
    if (a.rank != b.rank) return a.rank < b.rank;
    return a.label.error < b.label.error;
}

}  // namespace

std::vector<LabeledPeak> label_peaks(const std::vector<Peak>& peaks, const std::vector<double>& w,
                                     const LabelOptions& o) {
    JAMVIB_VERIFY(std::isfinite(o.resolution) && o.resolution > 0.0, "peaks: resolution must be > 0");
    JAMVIB_VERIFY(std::isfinite(o.tolerance_factor) && o.tolerance_factor > 0.0, "peaks: tolerance factor must be > 0");
    JAMVIB_VERIFY(o.max_harmonic >= 1 && o.max_harmonic <= 32, "peaks: max harmonic must be in 1..32");
    JAMVIB_VERIFY(o.max_beat_order >= 0 && o.max_beat_order <= 32, "peaks: max beat order must be in 0..32");
    for (std::size_t l = 0; l < w.size(); ++l)
        JAMVIB_VERIFY(std::isfinite(w[l]) && w[l] > 0.0, "peaks: eigenfrequencies must be positive (mode " +
                                                             std::to_string(l + 1) + ")");
    std::vector<std::size_t> base = o.base_modes;
    if (base.empty())
        for (std::size_t l = 1; l <= w.size(); ++l) base.push_back(l);
    for (std::size_t m : base)
        JAMVIB_VERIFY(m >= 1 && m <= w.size(), "peaks: base mode " + std::to_string(m) + " out of range 1.." +
                                                   std::to_string(w.size()));
    const double tol = o.tolerance_factor * o.resolution;
    std::vector<LabeledPeak> out;
    for (const Peak& p : peaks) {
        Candidate best;
        bool found = false;
        auto consider = [&](Candidate c) {
            c.label.error = std::abs(p.frequency - c.label.predicted);
            if (c.label.error > tol) return;
            if (!found || better(c, best)) best = c, found = true;
        };
        for (std::size_t l = 0; l < w.size(); ++l) {
            Candidate c;
            c.label = {PeakKind::eigenfrequency, 1, l + 1, 1, 0, 0, w[l], 0};
            c.order = 1;
            c.rank = 0;
            consider(c);
        }
        for (std::size_t m : base)
            for (int k = 2; k <= o.max_harmonic; ++k) {
                Candidate c;
                c.label = {PeakKind::harmonic, k, m, 1, 0, 0, k * w[m - 1], 0};
                c.order = k;
                c.rank = 1;
                consider(c);
            }
        for (std::size_t a : base)
            for (std::size_t b : base) {
                if (a == b) continue;  // n₁ω ± n₂ω of one mode is a harmonic
                for (int n1 = 1; n1 < o.max_beat_order; ++n1)
                    for (int n2 = 1; n1 + n2 <= o.max_beat_order; ++n2)
                        for (int sign : {1, -1}) {
                            // Each unordered sum once (a < b); differences keep the positive ordering.
                            if (sign > 0 && a > b) continue;
                            const double f = n1 * w[a - 1] + sign * n2 * w[b - 1];
                            if (!(f > 0.0)) continue;
                            Candidate c;
                            c.label = {PeakKind::beat, n1, a, sign, n2, b, f, 0};
                            c.order = n1 + n2;
                            c.rank = 2;
                            consider(c);
                        }
            }
        LabeledPeak lp{p, {}};
        if (found) lp.label = best.label;
        out.push_back(lp);
    }
    return out;
}

}  // namespace jamvib
