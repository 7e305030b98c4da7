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
    std::size_t index = 0;  ///< grid index of the local maximum
    double frequency = 0;   ///< refined by a parabola through log D at the three nearest points
    double height = 0;      ///< D at the grid maximum
    double prominence_decades = 0;
    /// Full width at half maximum of D (linear interpolation between grid points). Where a
    /// side meets a valley or the grid end before falling to half height, that side's half
    /// width is taken from the other side; never less than one grid step.
    double width = 0;
};

/// Finds the peaks of \p density sampled at ascending, uniformly spaced \p omega, sorted
/// by frequency. Input errors for mismatched sizes, fewer than 3 points, NaN or negative D.
std::vector<Peak> find_peaks(const std::vector<double>& omega, const std::vector<double>& density,
                             const PeakOptions& options = {});

enum class PeakKind { eigenfrequency, harmonic, beat, unidentified };
std::string to_string(PeakKind kind);

/// The identification of one peak: predicted = n1·Ω_{mode1} + sign·n2·Ω_{mode2}, Ω the
/// measured fundamental lines (n2 = 0 for eigenfrequencies and harmonics; a fundamental is
/// kind eigenfrequency, n1 = 1, predicted = its dynamical-matrix ω_l). Modes numbered from 1.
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
///
/// First the fundamental lines are measured: for each eigenfrequency ω_l the highest free
/// peak within its window, max_shift_relative × ω_l (a nonlinear line moves with amplitude)
/// but at most half way to another eigenfrequency; peaks are assigned highest first, one per
/// mode, a peak in two windows to the nearer mode. Its centre Ω_l and width δ_l replace
/// ω_l for predicting harmonics and beats, so shifted fundamentals shift their combinations
/// with them. Every other peak is compared with n₁Ω_a ± n₂Ω_b within
///   tolerance = tolerance_factor × ½ √(δ_p² + (n₁δ_a)² + (n₂δ_b)²),
/// the combined half widths of the peak and of the lines it is built from (a line's centre
/// is known to a fraction of its width, and n·Ω carries n times that).
struct LabelOptions {
    /// Scale of the width-based tolerance above, > 0.
    double tolerance_factor = 1.0;
    /// How far (relative) a fundamental line may sit from its eigenfrequency, in (0, 1).
    double max_shift_relative = 0.05;
    int max_harmonic = 4;    ///< harmonics n·Ω_l for n = 2..max_harmonic
    int max_beat_order = 3;  ///< beats n₁Ω_a ± n₂Ω_b with n₁, n₂ ≥ 1, n₁ + n₂ ≤ this
    /// Modes (1-based) whose harmonics and beats are considered; empty: all. Restricting the
    /// basis (e.g. to the driven mode) keeps the candidate set sparse when there are many
    /// eigenfrequencies. Fundamentals are searched for every mode.
    std::vector<std::size_t> base_modes;
};

/// A measured fundamental line: the peak standing for eigenfrequency ω_l.
struct Fundamental {
    bool measured = false;  ///< false: no peak within the allowed shift (Ω = ω_l, δ = 0, unused)
    double frequency = 0;   ///< Ω_l
    double width = 0;       ///< δ_l
    std::size_t peak = 0;   ///< index into the peaks passed to label_peaks (if measured)
};

struct LabeledPeak {
    Peak peak;
    PeakLabel label;
    int order = 0;         ///< 1 for a fundamental, n for n·Ω, n₁ + n₂ for a beat, 0 unlabelled
    double tolerance = 0;  ///< the tolerance the label was accepted within (0 unlabelled)
};

/// Labelled peaks and the measured fundamentals (one per eigenfrequency) they refer to.
struct PeakAssignment {
    std::vector<LabeledPeak> peaks;
    std::vector<Fundamental> fundamentals;
};

/// Labels \p peaks (as returned by find_peaks): the fundamentals as described at
/// LabelOptions, every other peak with the simplest matching combination of the measured
/// lines (lowest order first, a harmonic before a beat at equal order, then the smallest
/// error relative to its tolerance); no match leaves it unidentified. Only measured lines
/// form harmonics and beats, and PeakLabel::predicted is in their frequencies Ω.
/// \p eigenfrequencies are ω_1, ω_2, ... (> 0), modes numbered from 1.
PeakAssignment label_peaks(const std::vector<Peak>& peaks, const std::vector<double>& eigenfrequencies,
                           const LabelOptions& options);

}  // namespace jamvib
