#pragma once
/// \file accuracy.hpp
/// Accuracy presets: one named level sets every accuracy knob of the pipeline (jamming
/// protocol, minimizer, eigensolver, MD, energy bisection) to a point on the fronts measured
/// by jamvib-bench-accuracy, and states the error each output can then be expected to have.
/// The values live in one table (lib/core/accuracy.cpp) whose comment names the benchmark
/// row behind each of them. Explicit settings always win over a preset: the preset only fills
/// what the caller left unset.
#include <cstddef>
#include <string>
#include <vector>

namespace jamvib {

/// The levels, cheapest first. `standard` is the library's defaults (the word "default"
/// in the CLI and scene files).
enum class Accuracy { fast, standard, paper };

/// "fast", "default" or "paper"; anything else is an input error naming \p what.
Accuracy parse_accuracy(const std::string& text, const std::string& what = "--accuracy");
/// "fast", "default" or "paper".
std::string to_string(Accuracy level);

/// What a user reads from a run, each with its own expected error.
enum class AccuracyOutput {
    pressure,         ///< P of a packing at a requested Δφ: |P/P_converged − 1|
    force_balance,    ///< max|ΣF|/⟨|F|⟩ of a packing (double-double evaluation)
    frequencies,      ///< ω of the lowest modes: max |ω/ω_converged − 1|
    energy,           ///< MD: relative energy fluctuation max|E(t) − E(0)|/E
    vacf_dos,         ///< D(ω^v): Wasserstein-1 distance to the converged line spectrum, over ω₁
    covariance,       ///< ω^c: median |ω^c/ω^d − 1| (all-modes kick)
    critical_energy,  ///< E_c of a sweep: |E_c/E_c,converged − 1|
};
/// "pressure", "force_balance", ...
std::string to_string(AccuracyOutput output);

/// The settings of one level and the errors they give.
struct AccuracySettings {
    Accuracy level = Accuracy::standard;
    // Packings (JammingOptions, MinimizeOptions, refine_extended)
    double delta_phi_tolerance = 1e-3;        ///< JammingOptions::delta_phi_tolerance
    double relative_force_tolerance = 1e-13;  ///< MinimizeOptions::relative_force_tolerance
    bool extended_precision = false;          ///< refine_extended after minimizing
    // Spectra
    double eigensolver_tolerance = 1e-12;  ///< SpectrumRequest::tolerance (iterative solvers)
    // MD (MdOptions)
    double dt_fraction = 1.0 / 60.0;
    double periods = 64;          ///< observation window in t₁
    double segment_periods = 16;  ///< VACF segment in t₁ (resolution ω₁/segment_periods)
    // Energy searches (SweepOptions::bisection_tolerance, scene energy searches)
    double bisection_tolerance = 0.01;
    /// Relative cost of one MD run against the default level (steps ∝ periods/dt_fraction).
    [[nodiscard]] double md_cost_factor() const;
    /// The expected error of \p output at these settings (measured; see the table).
    [[nodiscard]] double expected_error(AccuracyOutput output) const;
};

/// The table row of \p level.
const AccuracySettings& accuracy_settings(Accuracy level);

/// The cheapest level whose expected error of every output in \p outputs is at most
/// \p target (a relative error). Input error naming \p what if \p target is not a finite
/// number > 0, or if even the paper level cannot promise it (the message gives the best).
Accuracy accuracy_for_target(double target, const std::vector<AccuracyOutput>& outputs,
                             const std::string& what = "target");

/// "accuracy" plus one "expected_error_<output>" per entry of \p outputs, as written to
/// output files' root attributes (name, value) by the CLI and the scene runner.
std::vector<std::pair<std::string, double>> expected_error_attributes(const AccuracySettings& settings,
                                                                      const std::vector<AccuracyOutput>& outputs);

}  // namespace jamvib
