#pragma once
// Options shared by `vibrate`, `sweep` and `validate`: the perturbation, the law and the run.
#include <CLI/CLI.hpp>
#include <cmath>
#include <memory>
#include <string>

#include "accuracy_cli.hpp"
#include "checks.hpp"
#include "jamvib/error.hpp"
#include "jamvib/md.hpp"
#include "jamvib/packing.hpp"

namespace jamvib::cli {

struct MdArgs {
    std::string file;
    std::size_t mode = 0;
    bool all_modes = false, random = false;
    std::uint64_t seed = 1;
    std::string sides;  // "" = the packing's
    double alpha = 0;   // 0 = the packing's
    double periods = 64;
    std::size_t steps = 0;
    double dt_fraction = MdOptions{}.dt_fraction;
    double segment_periods = MdOptions{}.segment_periods;
    double skin = 0;
    bool json = false;
    /// --accuracy, and which of the settings it fills were given explicitly (those win).
    std::string accuracy = "default";
    bool dt_given = false, periods_given = false, segment_given = false;
    std::size_t dense_rows = VibrationSpectrumRequest{}.dense_rows, lowest = 0;
};

/// Registers the perturbation flags; \p allow_random adds --random.
inline void add_perturbation_options(CLI::App& app, MdArgs& a, bool allow_random) {
    app.add_option("file", a.file, "packing file (HDF5)")->required();
    auto* m = app.add_option("--mode", a.mode, "perturb along eigenmode L (1 = lowest non-trivial mode)")
                  ->check(count_in(1, 1'000'000'000))
                  ->default_str("");
    auto* all = app.add_flag("--all-modes", a.all_modes, "perturb along the equal superposition of all 2N'-2 modes");
    if (allow_random) {
        auto* r = app.add_flag("--random", a.random, "random velocities with zero total momentum");
        m->excludes(all)->excludes(r);
        all->excludes(r);
        app.add_option("--seed", a.seed, "seed of --random (streams keyed by seed and particle)")
            ->check(count_in(0, UINT64_MAX));
    } else {
        m->excludes(all);
    }
}

/// The spectrum request of a run: what its kick and observers need (md.hpp).
inline VibrationSpectrumRequest spectrum_request(const MdArgs& a, const Perturbation& pert,
                                                 const ObserverSelection& observe) {
    VibrationSpectrumRequest rq;
    rq.kind = pert.kind;
    rq.mode = pert.mode;
    rq.covariance = observe.covariance;
    rq.dense_rows = a.dense_rows;
    rq.lowest = a.lowest;
    return rq;
}

/// Registers the law and run flags.
inline void add_run_options(CLI::App& app, MdArgs& a) {
    app.add_option("--dense-rows", a.dense_rows,
                   "up to this many rows of K (2 x mobile non-rattlers) every mode is computed densely; above, only "
                   "the lowest modes (shift-invert): the all-modes kick superposes them and the covariance is "
                   "projected on them")
        ->check(count_in(0, 1'000'000'000));
    app.add_option("--modes", a.lowest,
                   "above --dense-rows: how many of the lowest modes (0: the kick's mode, >= 64 with covariance; 128 "
                   "for --all-modes; 1, or 128 with covariance, for --random)")
        ->check(count_in(0, 1'000'000));
    app.add_option("--sides", a.sides,
                   "single (purely repulsive) or double (reference network springs); default: the packing's");
    app.add_option("--alpha", a.alpha, "law exponent > 0 (default: the packing's)")->check(positive_number());
    auto* p = app.add_option("--periods", a.periods,
                             "observation window after t1, in units of t1 = 2 pi/omega_1; --accuracy fast sets "
                                 + format_number(accuracy_settings(Accuracy::fast).periods) + ", paper "
                                 + format_number(accuracy_settings(Accuracy::paper).periods))
                  ->check(positive_number())
                  ->capture_default_str()
                  ->each([&a](const std::string&) { a.periods_given = true; });
    auto* s = app.add_option("--steps", a.steps, "total steps (instead of --periods)")
                  ->check(count_in(1, 1'000'000'000'000ULL))
                  ->default_str("");
    p->excludes(s);
    app.add_option("--dt-fraction", a.dt_fraction,
                   "timestep as a fraction of the shortest harmonic period 2 pi/omega_max; --accuracy sets it: "
                   "fast 1/"
                       + format_number(1 / accuracy_settings(Accuracy::fast).dt_fraction) + ", paper 1/"
                       + format_number(1 / accuracy_settings(Accuracy::paper).dt_fraction))
        ->check(positive_number())
        ->capture_default_str()
        ->each([&a](const std::string&) { a.dt_given = true; });
    app.add_option("--segment-periods", a.segment_periods,
                   "VACF segment length in units of t1, frequency resolution omega_1/value; --accuracy sets it: "
                   "fast "
                       + format_number(accuracy_settings(Accuracy::fast).segment_periods) + ", paper "
                       + format_number(accuracy_settings(Accuracy::paper).segment_periods))
        ->check(positive_number())
        ->capture_default_str()
        ->each([&a](const std::string&) { a.segment_given = true; });
    app.add_option("--skin", a.skin, "Verlet skin for single-sided runs (0 = 0.1 sigma_min)")
        ->check(nonnegative_number());
    app.add_flag("--json", a.json, "print a one-line JSON summary on stdout");
}

/// The outputs of an MD run whose expected errors --accuracy states.
inline const std::vector<AccuracyOutput>& md_accuracy_outputs() {
    static const std::vector<AccuracyOutput> outputs{AccuracyOutput::energy, AccuracyOutput::vacf_dos,
                                                     AccuracyOutput::covariance};
    return outputs;
}

/// The settings of --accuracy (validated by the option's check).
inline const AccuracySettings& md_accuracy(const MdArgs& a) { return accuracy_settings(parse_accuracy(a.accuracy)); }

inline PairLaw md_law(const Packing& p, const MdArgs& a) {
    PairLaw law{a.alpha > 0 ? a.alpha : p.parameters.alpha, a.sides.empty() ? p.parameters.sides : parse_sides(a.sides),
                1.0};
    law.validate();
    return law;
}

inline Perturbation md_perturbation(const MdArgs& a, bool allow_random, const std::string& command) {
    Perturbation pert;
    const int chosen = (a.mode > 0 ? 1 : 0) + (a.all_modes ? 1 : 0) + (a.random ? 1 : 0);
    JAMVIB_VERIFY(chosen == 1, command + ": choose one of --mode L, --all-modes" + (allow_random ? ", --random" : ""));
    pert.kind = a.mode > 0    ? PerturbationKind::mode
                : a.all_modes ? PerturbationKind::all_modes
                              : PerturbationKind::random;
    pert.mode = a.mode > 0 ? a.mode : 1;
    pert.seed = a.seed;
    return pert;
}

inline MdOptions md_options(const Packing& p, const MdArgs& a) {
    MdOptions o;
    o.law = md_law(p, a);
    // Explicit flags win over the preset.
    const AccuracySettings& acc = md_accuracy(a);
    o.dt_fraction = a.dt_given ? a.dt_fraction : acc.dt_fraction;
    o.periods = a.periods_given ? a.periods : acc.periods;
    o.steps = a.steps;
    o.segment_periods = a.segment_given ? a.segment_periods : acc.segment_periods;
    o.skin = a.skin;
    return o;
}

/// Parses LO:HI:COUNT.
inline void parse_energy_grid(const std::string& text, double& lo, double& hi, std::size_t& count) {
    const auto c1 = text.find(':'), c2 = text.rfind(':');
    JAMVIB_VERIFY(c1 != std::string::npos && c2 != c1, "--energies: expected LO:HI:COUNT, got '" + text + "'");
    try {
        std::size_t used = 0;
        lo = std::stod(text.substr(0, c1), &used);
        JAMVIB_VERIFY(used == c1, "--energies: bad LO in '" + text + "'");
        const std::string mid = text.substr(c1 + 1, c2 - c1 - 1);
        hi = std::stod(mid, &used);
        JAMVIB_VERIFY(used == mid.size(), "--energies: bad HI in '" + text + "'");
        const std::string last = text.substr(c2 + 1);
        const long long n = std::stoll(last, &used);
        JAMVIB_VERIFY(used == last.size() && n >= 1 && n <= 100'000,
                      "--energies: COUNT must be an integer in [1, 100000] in '" + text + "'");
        count = std::size_t(n);
    } catch (const Error&) {
        throw;
    } catch (const std::exception&) {
        input_error("--energies: expected numbers LO:HI:COUNT, got '" + text + "'");
    }
    JAMVIB_VERIFY(std::isfinite(lo) && std::isfinite(hi) && lo > 0 && hi >= lo,
                  "--energies: expected 0 < LO <= HI, got '" + text + "'");
}

}  // namespace jamvib::cli
