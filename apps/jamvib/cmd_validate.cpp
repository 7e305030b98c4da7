// jamvib validate: the paper's question in one command. At each E/N of a log grid, perturb
// the MS packing, integrate at constant energy and compare what the packing does with the
// harmonic prediction of its dense eigenmodes; report where linear response breaks down.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <sstream>

#include "command.hpp"
#include "jamvib/io.hpp"
#include "jamvib/md.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/sweep.hpp"
#include "md_common.hpp"

namespace jamvib::cli {
namespace {

// The tolerances that decide "the harmonic prediction holds" at one energy.
constexpr double min_harmonic_weight = 0.95;  // the single-peak threshold
constexpr double max_peak_offset_bins = 1.0;  // peak of D(ω^v) within one native bin of ω_l
constexpr double max_omega_c_error = 0.01;    // the 1% on ω^c against ω^d
constexpr double min_overlap = 0.90;          // ∫min(D_v, D_d) dω
constexpr double window_halfwidth_bins = 3.0; // ±3 native bins hold > 99.9% of a Hann peak

const char* tolerance_text =
    "The harmonic prediction holds at an energy when all of: (1) D(omega^v) holds >= 95% of its "
    "weight within +-3 native bins of the predicted frequencies (omega_l, or every omega_k for "
    "--all-modes); (2) its peak (for --all-modes: the local peak of every mode isolated by >= 8 "
    "bins) lies within 1 native bin of the predicted frequency; (3) omega^c matches omega^d to 1% "
    "(mode L: the dominant covariance eigenvalue against omega_l; all modes: every k); (4) the "
    "overlap int min(D_v, D_d) domega >= 0.90, where D_d is the harmonic prediction seen through "
    "the same Hann-windowed estimator (each omega_k spread by the window's power response) on the "
    "VACF grid, both normalized to int D domega = 1; (5) no contact of the MS network opened "
    "during the run. Linear response breaks down at the lowest energy that fails any of them.";

struct ValidateArgs : MdArgs {
    std::string energies = "1e-16:1e-6:11";
    bool periods_given = false;
};

/// Power response of the Hann window to a sinusoid detuned by x native bins (1 at x = 0).
double hann_power(double x) {
    x = std::abs(x);
    if (x < 1e-9) return 1.0;
    if (std::abs(x - 1.0) < 1e-9) return 0.25;
    const double a = std::sin(std::numbers::pi * x) / (std::numbers::pi * x) / (1.0 - x * x);
    return a * a;
}

struct Row {
    double energy = 0, temperature = 0, weight = 0, peak_offset = 0, omega_c_error = 0, overlap = 0;
    double missing = 0, broken = 0, drift = 0, contacts_mean = 0;
    static constexpr std::size_t fields = 10;
    void pack(double* d) const {
        const double v[fields] = {energy, temperature, weight, peak_offset, omega_c_error, overlap, missing, broken, drift, contacts_mean};
        std::copy(v, v + fields, d);
    }
    static Row unpack(const double* d) {
        return {d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7], d[8], d[9]};
    }
    [[nodiscard]] bool holds() const {
        return weight >= min_harmonic_weight && peak_offset <= max_peak_offset_bins && omega_c_error <= max_omega_c_error
               && overlap >= min_overlap && broken == 0.0;
    }
    [[nodiscard]] std::string failures() const {
        std::string f;
        auto add = [&f](const char* s) { f += f.empty() ? s : std::string(",") + s; };
        if (weight < min_harmonic_weight) add("weight");
        if (peak_offset > max_peak_offset_bins) add("peak");
        if (omega_c_error > max_omega_c_error) add("omega_c");
        if (overlap < min_overlap) add("overlap");
        if (broken != 0.0) add("contacts");
        return f;
    }
};

/// Compares one run with the harmonic prediction (the predicted frequencies and weights).
Row compare(const MdResult& r, const std::vector<double>& predicted, double energy) {
    Row row;
    row.energy = energy;
    row.temperature = r.kinetic_temperature;
    row.drift = r.energy.drift;
    row.missing = r.contacts_missing_mean;
    row.broken = r.contact_broken ? 1.0 : 0.0;
    row.contacts_mean = r.contacts_mean;
    const double res = r.vacf_resolution;
    const std::vector<double>& om = r.vacf_omega;
    const std::vector<double>& dv = r.vacf_density;
    const std::size_t f = om.size();
    const double dw = f > 1 ? om[1] - om[0] : 1.0;
    // (1) weight near the predicted frequencies (each grid point counted once).
    double near = 0, total = 0;
    for (std::size_t k = 0; k < f; ++k) {
        total += dv[k];
        const auto it = std::lower_bound(predicted.begin(), predicted.end(), om[k]);
        double dist = 1e300;
        if (it != predicted.end()) dist = std::min(dist, *it - om[k]);
        if (it != predicted.begin()) dist = std::min(dist, om[k] - *(it - 1));
        if (dist <= window_halfwidth_bins * res) near += dv[k];
    }
    row.weight = total > 0 ? near / total : 0.0;
    // (2) peak offsets, in native bins, of isolated predicted frequencies.
    double worst = 0;
    for (std::size_t l = 0; l < predicted.size(); ++l) {
        const double w = predicted[l];
        const double gap_lo = l > 0 ? w - predicted[l - 1] : 1e300, gap_hi = l + 1 < predicted.size() ? predicted[l + 1] - w : 1e300;
        if (predicted.size() > 1 && std::min(gap_lo, gap_hi) < 8 * res) continue;
        std::size_t best = f;
        for (std::size_t k = 0; k < f; ++k)
            if (std::abs(om[k] - w) <= window_halfwidth_bins * res && (best == f || dv[k] > dv[best])) best = k;
        if (predicted.size() == 1) best = std::size_t(std::max_element(dv.begin(), dv.end()) - dv.begin());
        worst = std::max(worst, best < f ? std::abs(om[best] - w) / res : 1e300);
    }
    row.peak_offset = worst;
    // (3) ω^c against ω^d.
    double cerr = 0;
    if (predicted.size() == 1) {
        cerr = r.covariance_frequencies.empty() ? 1e300 : std::abs(r.covariance_frequencies[0] / predicted[0] - 1.0);
    } else {
        if (r.covariance_frequencies.size() != predicted.size()) cerr = 1e300;
        for (std::size_t k = 0; k < predicted.size() && k < r.covariance_frequencies.size(); ++k) {
            const double q = r.covariance_frequencies[k] / predicted[k];
            cerr = std::max(cerr, std::isfinite(q) ? std::abs(q - 1.0) : 1e300);
        }
    }
    row.omega_c_error = cerr;
    // (4) overlap with the harmonic prediction seen through the same estimator.
    std::vector<double> dd(f, 0.0);
    for (double w : predicted)
        for (std::size_t k = 0; k < f; ++k) dd[k] += hann_power((om[k] - w) / res) + hann_power((om[k] + w) / res);
    double sd = 0;
    for (double x : dd) sd += x * dw;
    double overlap = 0;
    for (std::size_t k = 0; k < f; ++k) overlap += std::min(dv[k], sd > 0 ? dd[k] / sd : 0.0) * dw;
    row.overlap = overlap;
    return row;
}

std::string fmt(double v, const char* f = "%.3e") {
    if (v >= 1e299) return "inf";
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

int run_validate(const ValidateArgs& a) {
    const Packing p = read_packing(a.file);
    MdArgs margs = a;
    if (margs.mode == 0 && !margs.all_modes) margs.mode = 1;  // default: the lowest mode
    Perturbation pert = md_perturbation(margs, false, "validate");
    MdOptions o = md_options(p, margs);
    o.observe = ObserverSelection{true, true, true};
    double lo = 0, hi = 0;
    std::size_t count = 0;
    parse_energy_grid(a.energies, lo, hi, count);
    const Spectrum s = vibration_spectrum(p, o.law, spectrum_request(margs, pert, o.observe));
    JAMVIB_VERIFY(s.size() > 0, "validate: " + a.file + " has no non-trivial modes");
    JAMVIB_VERIFY(pert.kind != PerturbationKind::mode || pert.mode <= s.size(),
                  "validate: --mode " + std::to_string(pert.mode) + " is outside 1.." + std::to_string(s.size()));
    std::vector<double> predicted;
    if (pert.kind == PerturbationKind::mode) predicted = {s.frequencies[pert.mode - 1]};
    else predicted = s.frequencies;
    if (pert.kind == PerturbationKind::all_modes && !a.periods_given) {
        // Cross terms ⟨q_k q_l⟩ of modes started in phase average out only over times long
        // compared with 2π/|ω_k − ω_l|: take 8/(Δω_min/ω₁) periods of ω₁ (at least 64, at most 2000).
        double gap = 1e300;
        for (std::size_t k = 1; k < s.size(); ++k) gap = std::min(gap, s.frequencies[k] - s.frequencies[k - 1]);
        o.periods = std::clamp(8.0 * s.frequencies[0] / std::max(gap, 1e-300), 64.0, 2000.0);
    }
    const std::vector<double> grid = log_grid(lo, hi, count);
    const int rank = world_rank(), size = world_size();
    std::vector<double> table(count * Row::fields, 0.0);
    double seconds = 0, ns = 0;
    std::size_t steps = 0;
    double timestep = 0;
    Progress progress("validate");
    // A run that fails on one rank stops every rank before the sums below (with its message).
    std::exception_ptr failure;
    for (std::size_t m = 0; m < count && !failure; ++m) {
        if (int(m % std::size_t(size)) != rank) continue;
        try {
            pert.energy_per_particle = grid[m];
            const MdResult r = run_vibration(p, s, pert, o);
            compare(r, predicted, grid[m]).pack(table.data() + m * Row::fields);
            seconds += r.seconds;
            ns = r.ns_per_particle_step;
            steps = r.steps;
            timestep = r.timestep;
        } catch (...) {
            failure = std::current_exception();
        }
        progress.update("energies", double(m + 1) / double(count));
    }
    progress.done();
    throw_if_any_rank_failed(failure);
    allreduce_sum(table);
    seconds = allreduce_sum(seconds);
    if (rank != 0) steps = 0, timestep = 0, ns = 0;
    steps = std::size_t(allreduce_sum(double(steps)));  // every rank ran the same step count
    timestep = allreduce_sum(timestep);
    ns = allreduce_sum(ns);
    if (rank != 0) return 0;
    std::vector<Row> rows;
    for (std::size_t m = 0; m < count; ++m) rows.push_back(Row::unpack(table.data() + m * Row::fields));
    // Breakdown: the lowest energy that fails; the last energy below it that holds.
    std::size_t first_fail = count;
    for (std::size_t m = 0; m < count; ++m)
        if (!rows[m].holds()) {
            first_fail = m;
            break;
        }
    const bool holds_lowest = !rows.empty() && rows[0].holds();
    const std::string what = pert.kind == PerturbationKind::mode ? "mode " + std::to_string(pert.mode) : "all modes";
    if (a.json) {
        nlohmann::json arr = nlohmann::json::array();
        for (const Row& r : rows)
            arr.push_back({{"energy_per_particle", r.energy},
                           {"kinetic_temperature", r.temperature},
                           {"harmonic_weight", r.weight},
                           {"peak_offset_bins", r.peak_offset < 1e299 ? nlohmann::json(r.peak_offset) : nlohmann::json(nullptr)},
                           {"omega_c_error", r.omega_c_error < 1e299 ? nlohmann::json(r.omega_c_error) : nlohmann::json(nullptr)},
                           {"overlap", r.overlap},
                           {"contacts_mean", r.contacts_mean},
                           {"contacts_missing_mean", r.missing},
                           {"contact_broken", r.broken != 0.0},
                           {"energy_drift", r.drift},
                           {"holds", r.holds()},
                           {"failed", r.failures()}});
        nlohmann::json j{{"file", a.file},
                         {"perturbation", to_string(pert.kind)},
                         {"mode", pert.kind == PerturbationKind::mode ? pert.mode : 0},
                         {"alpha", o.law.alpha},
                         {"sides", to_string(o.law.sides)},
                         {"n", p.size()},
                         {"n_mobile", p.mobile_count()},
                         {"periods", o.periods},
                         {"steps", steps},
                         {"timestep", timestep},
                         {"ranks", size},
                         {"seconds", seconds},
                         {"ns_per_particle_step", ns},
                         {"tolerances",
                          {{"min_harmonic_weight", min_harmonic_weight},
                           {"max_peak_offset_bins", max_peak_offset_bins},
                           {"max_omega_c_error", max_omega_c_error},
                           {"min_overlap", min_overlap},
                           {"contacts", "no MS contact opens"}}},
                         {"holds_at_lowest_energy", holds_lowest},
                         {"breakdown_energy_per_particle",
                          first_fail < count ? nlohmann::json(rows[first_fail].energy) : nlohmann::json(nullptr)},
                         {"breakdown_kinetic_temperature",
                          first_fail < count ? nlohmann::json(rows[first_fail].temperature) : nlohmann::json(nullptr)},
                         {"last_harmonic_energy_per_particle",
                          first_fail > 0 ? nlohmann::json(rows[first_fail - 1].energy) : nlohmann::json(nullptr)},
                         {"rows", arr}};
        print_json(j);
        return holds_lowest ? 0 : 1;
    }
    std::printf("validate %s: %s perturbation, alpha = %g, %s-sided, N = %zu, %zu steps of dt = %.4g per energy (%.0f periods of omega_1)\n",
                a.file.c_str(), what.c_str(), o.law.alpha, to_string(o.law.sides).c_str(), p.size(), steps, timestep, o.periods);
    std::printf("tolerances: weight >= %.2f within +-%.0f bins, peak within %.0f bin, |omega^c/omega^d - 1| <= %.2f, overlap >= %.2f, no MS contact opens\n",
                min_harmonic_weight, window_halfwidth_bins, max_peak_offset_bins, max_omega_c_error, min_overlap);
    std::printf("%11s %11s %8s %8s %10s %8s %9s %9s %10s  %s\n", "E/N", "T_kin", "weight", "peak", "omega_c", "overlap",
                "contacts", "missing", "drift", "harmonic?");
    for (const Row& r : rows)
        std::printf("%11.3e %11.3e %8.4f %8s %10s %8.4f %9.3f %9.3f %10.2e  %s\n", r.energy, r.temperature, r.weight,
                    fmt(r.peak_offset, "%.2f").c_str(), fmt(r.omega_c_error).c_str(), r.overlap, r.contacts_mean, r.missing,
                    r.drift, r.holds() ? "yes" : ("no (" + r.failures() + ")").c_str());
    if (first_fail == count)
        std::printf("the harmonic prediction holds at every energy up to E/N = %.3e (T = %.3e)\n", rows.back().energy,
                    rows.back().temperature);
    else if (first_fail == 0)
        std::printf("the harmonic prediction fails already at the lowest energy E/N = %.3e (%s)\n", rows[0].energy,
                    rows[0].failures().c_str());
    else
        std::printf("linear response breaks down between E/N = %.3e (T = %.3e) and E/N = %.3e (T = %.3e): %s\n",
                    rows[first_fail - 1].energy, rows[first_fail - 1].temperature, rows[first_fail].energy,
                    rows[first_fail].temperature, rows[first_fail].failures().c_str());
    std::printf("%.2f s, %.2f ns/particle-step\n", seconds, ns);
    return holds_lowest ? 0 : 1;
}

Registrar reg("validate",
              "Compare the measured response with the harmonic prediction over E/N; exit 0 iff it holds at the "
              "lowest energy (1 otherwise, 2 on bad input)",
              [](CLI::App& app) -> std::function<int()> {
                  auto a = std::make_shared<ValidateArgs>();
                  add_perturbation_options(app, *a, false);
                  app.add_option("--energies", a->energies, "LO:HI:COUNT log grid of E/N per mobile disk (default 1e-16:1e-6:11)");
                  add_run_options(app, *a);
                  app.footer(tolerance_text);
                  return [a, &app] {
                      a->periods_given = app.count("--periods") > 0;
                      return run_validate(*a);
                  };
              });

}  // namespace
}  // namespace jamvib::cli
