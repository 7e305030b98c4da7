#include "jamvib/peaks.hpp"

#include <algorithm>
#include <cmath>

#include "jamvib/error.hpp"

namespace jamvib {

namespace {

// FWHM of the maximum at grid index i (centre c): on each side the half-height crossing by
// linear interpolation, unless D rises again (a valley) or the grid ends first. A side
// without a crossing borrows the other side's half width; with neither, the nearer
// valley's distance bounds the half width from below. At least one grid step.
double full_width_at_half_maximum(const std::vector<double>& omega, const std::vector<double>& d, std::size_t i,
                                  double c) {
    const double half = 0.5 * d[i];
    const std::size_t n = d.size();
    double left = -1, right = -1, left_valley = c - omega[0], right_valley = omega[n - 1] - c;
    for (std::size_t k = i; k-- > 0;) {
        if (d[k] <= half) {
            const double x = omega[k] + (half - d[k]) / (d[k + 1] - d[k]) * (omega[k + 1] - omega[k]);
            left = c - x;
            break;
        }
        if (d[k] > d[k + 1]) {
            left_valley = c - omega[k + 1];
            break;
        }
    }
    for (std::size_t k = i + 1; k < n; ++k) {
        if (d[k] <= half) {
            const double x = omega[k - 1] + (d[k - 1] - half) / (d[k - 1] - d[k]) * (omega[k] - omega[k - 1]);
            right = x - c;
            break;
        }
        if (d[k] > d[k - 1]) {
            right_valley = omega[k - 1] - c;
            break;
        }
    }
    double w;
    if (left > 0 && right > 0) w = left + right;
    else if (left > 0) w = 2 * left;
    else if (right > 0) w = 2 * right;
    else w = 2 * std::min(left_valley, right_valley);
    const double step = (omega[n - 1] - omega[0]) / double(n - 1);
    return std::max(w, step);
}

}  // namespace

std::vector<Peak> find_peaks(const std::vector<double>& omega, const std::vector<double>& density,
                             const PeakOptions& o) {
    const std::size_t n = density.size();
    JAMVIB_VERIFY(omega.size() == n, "peaks: omega and density differ in length (" + std::to_string(omega.size())
                                         + " vs " + std::to_string(n) + ")");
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
        p.width = full_width_at_half_maximum(omega, density, i, p.frequency);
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
        case PeakKind::eigenfrequency:
            return "eigenfrequency";
        case PeakKind::harmonic:
            return "harmonic";
        case PeakKind::beat:
            return "beat";
        case PeakKind::unidentified:
            break;
    }
    return "unidentified";
}

std::string PeakLabel::text() const {
    auto term = [](int n, std::size_t mode) {
        return (n == 1 ? std::string() : std::to_string(n)) + "w" + std::to_string(mode);
    };
    switch (kind) {
        case PeakKind::eigenfrequency:
        case PeakKind::harmonic:
            return term(n1, mode1);
        case PeakKind::beat:
            return term(n1, mode1) + (sign > 0 ? "+" : "-") + term(n2, mode2);
        case PeakKind::unidentified:
            break;
    }
    return "?";
}

PeakAssignment label_peaks(const std::vector<Peak>& peaks, const std::vector<double>& w, const LabelOptions& o) {
    JAMVIB_VERIFY(std::isfinite(o.tolerance_factor) && o.tolerance_factor > 0.0, "peaks: tolerance factor must be > 0");
    JAMVIB_VERIFY(std::isfinite(o.max_shift_relative) && o.max_shift_relative > 0.0 && o.max_shift_relative < 1.0,
                  "peaks: max_shift_relative must be in (0, 1)");
    JAMVIB_VERIFY(o.max_harmonic >= 1 && o.max_harmonic <= 32, "peaks: max harmonic must be in 1..32");
    JAMVIB_VERIFY(o.max_beat_order >= 0 && o.max_beat_order <= 32, "peaks: max beat order must be in 0..32");
    for (std::size_t l = 0; l < w.size(); ++l)
        JAMVIB_VERIFY(std::isfinite(w[l]) && w[l] > 0.0,
                      "peaks: eigenfrequencies must be positive (mode " + std::to_string(l + 1) + ")");
    for (const Peak& p : peaks)
        JAMVIB_VERIFY(std::isfinite(p.frequency) && std::isfinite(p.width) && p.width > 0.0,
                      "peaks: every peak needs a finite frequency and a width > 0 (find_peaks measures it)");
    std::vector<std::size_t> base = o.base_modes;
    if (base.empty())
        for (std::size_t l = 1; l <= w.size(); ++l) base.push_back(l);
    for (std::size_t m : base)
        JAMVIB_VERIFY(m >= 1 && m <= w.size(),
                      "peaks: base mode " + std::to_string(m) + " out of range 1.." + std::to_string(w.size()));
    PeakAssignment out;
    out.peaks.resize(peaks.size());
    for (std::size_t i = 0; i < peaks.size(); ++i) out.peaks[i].peak = peaks[i];
    out.fundamentals.resize(w.size());
    for (std::size_t l = 0; l < w.size(); ++l) out.fundamentals[l].frequency = w[l];

    // Fundamentals. A mode's window is its allowed shift, but never past half way to another
    // eigenfrequency (a line nearer to ω_m belongs to m). Higher peaks are assigned first, a
    // peak inside two windows to the nearer mode; each mode and each peak is used once.
    struct Pair {
        std::size_t mode, peak;
        double height, distance;
    };
    std::vector<Pair> pairs;
    for (std::size_t l = 0; l < w.size(); ++l) {
        double window = o.max_shift_relative * w[l];
        for (std::size_t m = 0; m < w.size(); ++m)
            if (m != l && w[m] != w[l]) window = std::min(window, 0.5 * std::abs(w[m] - w[l]));
        for (std::size_t i = 0; i < peaks.size(); ++i) {
            const double dist = std::abs(peaks[i].frequency - w[l]);
            if (dist <= window) pairs.push_back({l, i, peaks[i].height, dist});
        }
    }
    std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
        return a.height != b.height ? a.height > b.height : a.distance < b.distance;
    });
    std::vector<char> peak_used(peaks.size(), 0);
    for (const Pair& q : pairs) {
        Fundamental& f = out.fundamentals[q.mode];
        if (f.measured || peak_used[q.peak]) continue;
        f = {true, peaks[q.peak].frequency, peaks[q.peak].width, q.peak};
        peak_used[q.peak] = 1;
        LabeledPeak& lp = out.peaks[q.peak];
        lp.label = {PeakKind::eigenfrequency, 1, q.mode + 1, 1, 0, 0, w[q.mode], q.distance};
        lp.order = 1;
        double window = o.max_shift_relative * w[q.mode];
        for (std::size_t m = 0; m < w.size(); ++m)
            if (m != q.mode && w[m] != w[q.mode]) window = std::min(window, 0.5 * std::abs(w[m] - w[q.mode]));
        lp.tolerance = window;
    }

    // Harmonics and beats of the measured lines.
    const auto& F = out.fundamentals;
    for (std::size_t i = 0; i < peaks.size(); ++i) {
        if (peak_used[i]) continue;
        const Peak& p = peaks[i];
        struct Best {
            PeakLabel label;
            int order = 0, rank = 0;
            double tolerance = 0;
        } best;
        bool found = false;
        auto consider = [&](const PeakLabel& label, int order, int rank, double width_sq) {
            const double tol = o.tolerance_factor * 0.5 * std::sqrt(p.width * p.width + width_sq);
            const double err = std::abs(p.frequency - label.predicted);
            if (!(err <= tol)) return;
            const bool better =
                !found || order < best.order || (order == best.order && rank < best.rank)
                || (order == best.order && rank == best.rank && err / tol < best.label.error / best.tolerance);
            if (!better) return;
            best = {label, order, rank, tol};
            best.label.error = err;
            found = true;
        };
        for (std::size_t m : base)
            for (int k = 2; k <= o.max_harmonic; ++k) {
                const Fundamental& a = F[m - 1];
                if (!a.measured) break;  // combinations only of lines the spectrum shows
                consider({PeakKind::harmonic, k, m, 1, 0, 0, k * a.frequency, 0}, k, 1, k * k * a.width * a.width);
            }
        for (std::size_t ma : base)
            for (std::size_t mb : base) {
                if (ma == mb) continue;  // n₁Ω ± n₂Ω of one mode is a harmonic
                const Fundamental &a = F[ma - 1], &b = F[mb - 1];
                if (!a.measured || !b.measured) continue;
                for (int n1 = 1; n1 < o.max_beat_order; ++n1)
                    for (int n2 = 1; n1 + n2 <= o.max_beat_order; ++n2)
                        for (int sign : {1, -1}) {
                            // Each unordered sum once (a < b); differences keep the positive ordering.
                            if (sign > 0 && ma > mb) continue;
                            const double f = n1 * a.frequency + sign * n2 * b.frequency;
                            if (!(f > 0.0)) continue;
                            const double wsq = n1 * n1 * a.width * a.width + n2 * n2 * b.width * b.width;
                            consider({PeakKind::beat, n1, ma, sign, n2, mb, f, 0}, n1 + n2, 2, wsq);
                        }
            }
        if (found) {
            out.peaks[i].label = best.label;
            out.peaks[i].order = best.order;
            out.peaks[i].tolerance = best.tolerance;
        }
    }
    return out;
}

}  // namespace jamvib
