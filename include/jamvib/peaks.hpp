#pragma once
/// \file peaks.hpp
/// Peaks of a measured spectrum D(ω^v) and what they are: an eigenfrequency ω_l of the
/// dynamical matrix, a harmonic n·ω_l, or a beat n₁ω_a ± n₂ω_b (paper Figs. 3, 4 and 6).
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace jamvib {

/// How peaks are found.
struct PeakOptions {
    /// A local maximum counts if it rises this many decades of log₁₀ D above the higher
    /// of the two valleys separating it from higher ground (topographic prominence).
    double min_prominence_decades = 0.5;
    /// Values below floor_relative × max D are raised to it before taking logs.
    double floor_relative = 1e-12;
    /// Only peaks at least this high relative to the highest are kept.
    double min_height_relative = 1e-10;
    /// A peak closer than this (in ω) to a higher kept peak is dropped: set it to a few
    /// resolutions to suppress window sidelobes (Hann: ±2.5, ±3.5, … bins). 0 keeps all.
    double min_separation = 0;
    /// At most this many peaks are returned (the most prominent).
    std::size_t max_peaks = 64;
};

/// One peak of a sampled spectrum.
struct Peak {
    std::size_t index = 0;        ///< grid index of the local maximum
    double frequency = 0;         ///< refined by a parabola through log D at the three nearest points
    double height = 0;            ///< D at the grid maximum
    double prominence_decades = 0;
};

/// Finds the peaks of \p density sampled at ascending, uniformly spaced \p omega, sorted
/// by frequency. Input errors for mismatched sizes, fewer than 3 points, NaN or negative D.
std::vector<Peak> find_peaks(const std::vector<double>& omega, const std::vector<double>& density,
                             const PeakOptions& options = {});

enum class PeakKind { eigenfrequency, harmonic, beat, unidentified };
std::string to_string(PeakKind kind);

/// The identification of one peak: predicted = n1·ω_{mode1} + sign·n2·ω_{mode2}
/// (n2 = 0 for eigenfrequencies and harmonics). Modes are numbered from 1.
struct PeakLabel {
    PeakKind kind = PeakKind::unidentified;
    int n1 = 0;
    std::size_t mode1 = 0;
    int sign = 1;
    int n2 = 0;
    std::size_t mode2 = 0;
    double predicted = std::numeric_limits<double>::quiet_NaN();
    double error = std::numeric_limits<double>::quiet_NaN();  ///< |peak − predicted|
    /// "w12", "2w12", "w1+2w2", "?" (ASCII, for JSON and plot annotations).
    [[nodiscard]] std::string text() const;
};

/// How peaks are labelled.
struct LabelOptions {
    /// Frequency resolution Δω of the measured spectrum (e.g. 2π/T of one Welch segment), > 0.
    double resolution = 0;
    /// A candidate matches if |peak − predicted| ≤ tolerance_factor × resolution.
    double tolerance_factor = 1.0;
    int max_harmonic = 4;     ///< harmonics n·ω_l for n = 2..max_harmonic
    int max_beat_order = 3;   ///< beats n₁ω_a ± n₂ω_b with n₁, n₂ ≥ 1, n₁ + n₂ ≤ this
    /// Modes (1-based) whose harmonics and beats are considered; empty: all. Every mode is
    /// always a candidate eigenfrequency. Restricting the basis (e.g. to the driven mode)
    /// keeps the candidate set sparse when there are many eigenfrequencies.
    std::vector<std::size_t> base_modes;
};

struct LabeledPeak {
    Peak peak;
    PeakLabel label;
};

/// Labels each peak with the simplest matching candidate: lowest order first (an
/// eigenfrequency is order 1, n·ω_l order n, n₁ω_a ± n₂ω_b order n₁ + n₂), at equal order an
/// eigenfrequency before a harmonic before a beat, then the smallest error.
/// \p eigenfrequencies are ω_1, ω_2, ... (ascending, > 0).
std::vector<LabeledPeak> label_peaks(const std::vector<Peak>& peaks, const std::vector<double>& eigenfrequencies,
                                     const LabelOptions& options);

}  // namespace jamvib
