// The accuracy presets: one table of settings and expected errors.
#include "jamvib/accuracy.hpp"

#include <array>
#include <cmath>

#include "jamvib/error.hpp"

namespace jamvib {
namespace {

struct Level {
    AccuracySettings settings;
    /// Expected errors, indexed by AccuracyOutput.
    std::array<double, 7> expected;
};

// The table. Every value is a point on a front of jamvib-bench-accuracy (docs/benchmarks.md,
// the accuracy-* reports), named by knob and row:
//  - delta_phi_tolerance: by construction (the protocol stops within it, JammingOptions);
//    P ∝ Δφ^α, so the pressure error is at most α (≤ 1.5) times the Δφ tolerance. The
//    report's jamming_tolerance rows measure its cost.
//  - relative_force_tolerance, extended_precision: minimizer_alpha1 / _alpha1.5 and
//    minimizer_N1e4, rows "Newton, tol 1e-10", "Newton, tol 1e-13 (default)", "Newton +
//    extended precision". Near onset a double minimum stops at the rounding floor whatever
//    the tolerance (the force_residual_dd of those rows at Δφ = 1e-7, and hard_delta_phi1e-06:
//    both Newton rows alike), so fast and default promise the same force balance and only
//    extended precision reaches refine_extended's 1e-14. Down to Δφ = 1e-7; hard_delta_phi1e-08
//    shows the floor rising as 1/Δφ below.
//  - eigensolver_tolerance: eigensolver_tolerance (N = 128) and eigensolver_tolerance_N1e5,
//    rows 1e-8 / 1e-12. The eigenvalues converge past the tolerance; what limits ω₁ is the
//    packing's own rounding floor (minimizer_alpha1.5: every double row, extended included,
//    within ~1e-9 of the extended minimum's ω₁), so the frequencies' bound is that floor for
//    every level.
//  - dt_fraction: md_timestep rows 1/30, 1/60, 1/120 (energy fluctuation ∝ dt²).
//  - periods, segment_periods: record_length and record_length_N1e3 rows (32, 8), (64, 16),
//    (256, 64) and (64, 64) for D(ω^v); covariance_length and covariance_length_N1e3 rows 16
//    (bounding fast's 32), 64 and 256 for ω^c (the error grows with N at a fixed window: the
//    N = 1e3 rows set the bounds).
//  - bisection_tolerance: critical_energy rows (bisection 0.03 / 0.01 / 0.001): E_c is the
//    geometric midpoint of a bracket of relative width tol, so |E_c/E_c,converged − 1| ≤ tol/2,
//    the timestep's effect on E_c being far below it (the rows at dt 1/30 and 1/60).
// Expected errors are bounds: the largest value measured in those rows rounded up to the next
// 1, 2 or 5, or the bound the setting guarantees by construction where that is larger
// (pressure, force balance with extended precision, E_c). In the order of AccuracyOutput:
// pressure, force balance, frequencies, energy, D(ω^v), ω^c, E_c.
const std::array<Level, 3> kLevels = {{
    {{Accuracy::fast, 1e-2, 1e-10, false, 1e-8, 1.0 / 30.0, 32, 8, 0.03},
     {1.5e-2, 5e-8, 2e-9, 5e-3, 0.1, 5e-2, 1.5e-2}},
    {{Accuracy::standard, 1e-3, 1e-13, false, 1e-12, 1.0 / 60.0, 64, 16, 0.01},
     {1.5e-3, 5e-8, 2e-9, 1e-3, 5e-2, 1e-2, 5e-3}},
    {{Accuracy::paper, 1e-4, 1e-13, true, 1e-14, 1.0 / 120.0, 256, 64, 0.001},
     {1.5e-4, 1e-14, 2e-9, 5e-4, 2e-2, 5e-4, 5e-4}},
}};

const Level& level_of(Accuracy a) { return kLevels[std::size_t(a)]; }

}  // namespace

Accuracy parse_accuracy(const std::string& text, const std::string& what) {
    if (text == "fast") return Accuracy::fast;
    if (text == "default") return Accuracy::standard;
    if (text == "paper") return Accuracy::paper;
    input_error(what + ": unknown accuracy '" + text + "' (expected fast, default or paper)");
}

std::string to_string(Accuracy level) {
    switch (level) {
        case Accuracy::fast:
            return "fast";
        case Accuracy::standard:
            return "default";
        case Accuracy::paper:
            return "paper";
    }
    return "?";
}

std::string to_string(AccuracyOutput output) {
    switch (output) {
        case AccuracyOutput::pressure:
            return "pressure";
        case AccuracyOutput::force_balance:
            return "force_balance";
        case AccuracyOutput::frequencies:
            return "frequencies";
        case AccuracyOutput::energy:
            return "energy";
        case AccuracyOutput::vacf_dos:
            return "vacf_dos";
        case AccuracyOutput::covariance:
            return "covariance";
        case AccuracyOutput::critical_energy:
            return "critical_energy";
    }
    return "?";
}

const AccuracySettings& accuracy_settings(Accuracy level) { return level_of(level).settings; }

double AccuracySettings::md_cost_factor() const {
    const AccuracySettings& d = accuracy_settings(Accuracy::standard);
    return ((1 + periods) / dt_fraction) / ((1 + d.periods) / d.dt_fraction);
}

double AccuracySettings::expected_error(AccuracyOutput output) const {
    return level_of(level).expected[std::size_t(output)];
}

Accuracy accuracy_for_target(double target, const std::vector<AccuracyOutput>& outputs, const std::string& what) {
    JAMVIB_VERIFY(std::isfinite(target) && target > 0,
                  what + ": expected a relative error > 0, got " + format_number(target));
    for (const Level& l : kLevels) {
        bool ok = true;
        for (AccuracyOutput o : outputs) ok = ok && l.settings.expected_error(o) <= target;
        if (ok) return l.settings.level;
    }
    std::string best;
    for (AccuracyOutput o : outputs)
        best +=
            (best.empty() ? "" : ", ") + to_string(o) + " " + format_number(kLevels.back().settings.expected_error(o));
    input_error(what + ": " + format_number(target) + " is below what the paper accuracy reaches (" + best + ")");
}

std::vector<std::pair<std::string, double>> expected_error_attributes(const AccuracySettings& settings,
                                                                      const std::vector<AccuracyOutput>& outputs) {
    std::vector<std::pair<std::string, double>> out;
    for (AccuracyOutput o : outputs) out.emplace_back("expected_error_" + to_string(o), settings.expected_error(o));
    return out;
}

}  // namespace jamvib
