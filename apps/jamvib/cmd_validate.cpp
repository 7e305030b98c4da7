// jamvib validate: the paper's question in one command. At each E/N of a log grid, perturb
// the MS packing, integrate at constant energy and compare what the packing does with the
// harmonic prediction of its dense eigenmodes; report where linear response breaks down.
// --random (any N; without --dense-rows no dense spectrum: omega_1 by shift-invert, omega_max
// from Lanczos): the whole D(omega^v) of an equipartition kick against D(omega^d) from KPM or
// SLQ, bin by bin within the two error bars.
#include <cstdio>

#include <cmath>
#include <memory>
#include <numbers>

#include "checks.hpp"
#include "command.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/kpm.hpp"
#include "jamvib/linear_response.hpp"
#include "jamvib/md.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/sweep.hpp"
#include "md_common.hpp"

namespace jamvib::cli {
namespace {

const char* tolerance_text =
    "The harmonic prediction holds at an energy when all of: (1) D(omega^v) holds >= 95% of its "
    "weight within +-3 native bins of the predicted frequencies (omega_l, or every omega_k for "
    "--all-modes); (2) its peak (for --all-modes: the local peak of every mode isolated by >= 8 "
    "bins) lies within 1 native bin of the predicted frequency; (3) omega^c matches omega^d to 1% "
    "(mode L: the dominant covariance eigenvalue against omega_l; all modes: every k); (4) the "
    "overlap int min(D_v, D_d) domega >= 0.90, where D_d is the harmonic prediction seen through "
    "the same Hann-windowed estimator (each omega_k spread by the window's power response) on the "
    "VACF grid, both normalized to int D domega = 1; (5) no contact of the MS network opened "
    "during the run. Linear response breaks down at the lowest energy that fails any of them. "
    "--random: an equipartition kick; D(omega^v) from the VACF against D(omega^d) from --dos-method (kpm or slq, "
    "no eigenpairs) on --bins bins over [0, omega_top]; a bin differs when |D_v - D_d| > 3 sigma, sigma^2 = the "
    "probes' variance + the kick's 2 D/(bin width 2N'); the prediction holds when chi^2/bins <= 1 + 4 sqrt(2/bins) "
    "and no MS contact opened. The run length (without --steps/--periods) gives a VACF resolution of 0.22 bins.";

struct ValidateArgs : MdArgs {
    std::string energies = "1e-16:1e-6:11";
    bool periods_given = false, steps_given = false, segment_given = false, dense_rows_given = false;
    std::string random_only_flag;  // a --random flag given without --random
    // --random: the stochastic D(omega^d)
    std::string dos_method = "kpm";
    KpmOptions kpm;
    std::size_t bins = 40;
    std::string output;
};

std::string fmt(double v, const char* f = "%.3e") {
    if (v >= 1e299) return "inf";
    char b[64];
    std::snprintf(b, sizeof b, f, v);
    return b;
}

// --random: the equipartition kick against the stochastic D(omega^d).
int run_validate_dos(const ValidateArgs& a, const Packing& p) {
    JAMVIB_VERIFY(a.dos_method == "kpm" || a.dos_method == "slq",
                  "--dos-method: expected kpm or slq, got '" + a.dos_method + "'");
    JAMVIB_VERIFY(a.kpm.moments % 2 == 0, "--moments: must be even, got " + std::to_string(a.kpm.moments));
    std::unique_ptr<AtomicOutput> check;
    if (!a.output.empty()) check = check_output(a.output, {a.file});  // before the work
    DosValidationOptions v;
    v.perturbation = md_perturbation(a, true, "validate");
    v.md = md_options(p, a);
    double lo = 0, hi = 0;
    std::size_t count = 0;
    parse_energy_grid(a.energies, lo, hi, count);
    v.energies = log_grid(lo, hi, count);
    KpmOptions ko = a.kpm;
    ko.method = a.dos_method == "slq" ? StochasticDosMethod::slq : StochasticDosMethod::kpm;
    Progress progress("validate");
    progress.update(a.dos_method + " D(omega)", 0.0);
    const HarmonicDos h = harmonic_dos(p, v.md.law, a.bins, ko);  // collective: K over every rank
    // A random kick needs omega_1 (t1) and omega_max (dt) only: no dense spectrum unless asked.
    VibrationSpectrumRequest rq = spectrum_request(a, v.perturbation, ObserverSelection{});
    if (!a.dense_rows_given) rq.dense_rows = 0;
    const Spectrum s = vibration_spectrum(p, v.md.law, rq);
    JAMVIB_VERIFY(s.size() > 0, "validate: " + a.file + " has no non-trivial modes");
    const double omega_max = s.complete() ? s.frequencies.back() : std::sqrt(s.k_max);
    const double dt = v.md.dt_fraction * 2.0 * std::numbers::pi / omega_max;
    const DosRunLength run = dos_comparison_run(h, s.frequencies.front(), dt);
    if (!a.steps_given && !a.periods_given) v.md.steps = run.steps;
    if (!a.segment_given) v.md.segment_periods = run.segment_periods;
    v.progress = [&](std::size_t done, std::size_t total) {
        progress.update("energies", double(done) / double(total));
    };
    // The spectra were the last PETSc work: refused before the MD, so before the output.
    refuse_unused_petsc_options(OptionRanks::every_rank);
    const DosValidationResult r = validate_dos(p, s, h, v);
    progress.done();
    if (world_rank() != 0) return 0;
    DosValidationRecord rec{a.file, v.md.law, p.size(), p.mobile_count(), v.perturbation.seed, v.tolerances};
    if (!a.output.empty()) write_dos_validation(a.output, rec, h, r);
    const std::size_t nb = h.density.size();
    const double chi2_bound = 1.0 + v.tolerances.chi2_sigmas * std::sqrt(2.0 / double(nb));
    if (a.json) {
        nlohmann::json rows = nlohmann::json::array();
        for (const DosComparison& c : r.rows) {
            nlohmann::json bins = nlohmann::json::array();
            for (std::size_t b : c.exceeding)
                bins.push_back({{"bin", b}, {"omega_lo", h.edges[b]}, {"omega_hi", h.edges[b + 1]}});
            rows.push_back({{"energy_per_particle", c.energy_per_particle},
                            {"kinetic_temperature", c.kinetic_temperature},
                            {"wasserstein", c.wasserstein},
                            {"chi2_per_bin", c.chi2_per_bin},
                            {"exceeding_bins", bins},
                            {"contacts_missing_mean", c.contacts_missing_mean},
                            {"contact_broken", c.contact_broken},
                            {"energy_drift", c.energy_drift},
                            {"spectrum_holds", c.spectrum_holds(v.tolerances)},
                            {"holds", c.holds(v.tolerances)}});
        }
        print_json(
            {{"file", a.file},
             {"output", a.output.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.output)},
             {"perturbation", "random"},
             {"seed", v.perturbation.seed},
             {"alpha", v.md.law.alpha},
             {"sides", to_string(v.md.law.sides)},
             {"n", p.size()},
             {"n_mobile", p.mobile_count()},
             {"dos_method", a.dos_method},
             {"moments", h.moments},
             {"probes", h.probes},
             {"matvecs", h.matvecs},
             {"dos_seconds", h.seconds},
             {"bins", nb},
             {"omega_top", h.edges.back()},
             {"steps", r.steps},
             {"timestep", r.timestep},
             {"vacf_resolution", r.vacf_resolution},
             {"ranks", world_size()},
             {"seconds", r.seconds},
             {"ns_per_particle_step", r.ns_per_particle_step},
             {"tolerances",
              {{"sigmas", v.tolerances.sigmas}, {"chi2_per_bin_max", chi2_bound}, {"contacts", "no MS contact opens"}}},
             {"holds_at_lowest_energy", r.holds_at_lowest_energy},
             {"breakdown_energy_per_particle", r.breakdown < r.rows.size()
                                                   ? nlohmann::json(r.rows[r.breakdown].energy_per_particle)
                                                   : nlohmann::json(nullptr)},
             {"rows", rows}});
        return r.holds_at_lowest_energy ? 0 : 1;
    }
    std::printf(
        "validate %s: random kick (seed %llu) against the %s D(omega) (%zu moments, %zu probes, %zu matvecs, %.2f s), "
        "alpha = %g, %s-sided, N = %zu, %zu bins over [0, %.4g], %zu steps of dt = %.4g per energy, VACF resolution "
        "%.3g\n",
        a.file.c_str(), (unsigned long long)v.perturbation.seed, a.dos_method.c_str(), h.moments, h.probes, h.matvecs,
        h.seconds, v.md.law.alpha, to_string(v.md.law.sides).c_str(), p.size(), nb, h.edges.back(), r.steps, r.timestep,
        r.vacf_resolution);
    std::printf("tolerances: a bin differs beyond %.0f sigma; holds when chi^2/bins <= %.3f and no MS contact opens\n",
                v.tolerances.sigmas, chi2_bound);
    std::printf("%11s %11s %10s %9s %9s %9s %10s  %s\n", "E/N", "T_kin", "W1/w_top", "chi2/bin", "differ", "missing",
                "drift", "harmonic?");
    for (const DosComparison& c : r.rows)
        std::printf("%11.3e %11.3e %10.3e %9.3f %9zu %9.3f %10.2e  %s\n", c.energy_per_particle, c.kinetic_temperature,
                    c.wasserstein, c.chi2_per_bin, c.exceeding.size(), c.contacts_missing_mean, c.energy_drift,
                    c.holds(v.tolerances)            ? "yes"
                    : c.spectrum_holds(v.tolerances) ? "no (contacts; D(omega) holds)"
                                                     : "no (D(omega))");
    for (const DosComparison& c : r.rows) {
        if (c.exceeding.empty()) continue;
        std::string list;
        for (std::size_t b : c.exceeding)
            list += (list.empty() ? "" : ", ") + fmt(h.edges[b], "%.3g") + "-" + fmt(h.edges[b + 1], "%.3g");
        std::printf("  E/N = %.3e: D differs beyond the error bars at omega in %s\n", c.energy_per_particle,
                    list.c_str());
    }
    if (!a.output.empty()) std::printf("wrote %s\n", a.output.c_str());
    std::printf("%.2f s, %.2f ns/particle-step\n", r.seconds, r.ns_per_particle_step);
    return r.holds_at_lowest_energy ? 0 : 1;
}

int run_validate(const ValidateArgs& a) {
    const Packing p = read_packing(a.file);
    if (a.random) return run_validate_dos(a, p);
    JAMVIB_VERIFY(a.random_only_flag.empty(), a.random_only_flag + " applies to --random only (the comparison with "
                                                                   "D(omega) of an equipartition kick)");
    MdArgs margs = a;
    if (margs.mode == 0 && !margs.all_modes) margs.mode = 1;  // default: the lowest mode
    LinearResponseOptions lr;
    lr.perturbation = md_perturbation(margs, false, "validate");
    const Perturbation& pert = lr.perturbation;
    lr.md = md_options(p, margs);
    // The criteria read every observer; the covariance also sizes the spectrum request.
    lr.md.observe = ObserverSelection{true, true, true};
    const MdOptions& o = lr.md;
    double lo = 0, hi = 0;
    std::size_t count = 0;
    parse_energy_grid(a.energies, lo, hi, count);
    const Spectrum s = vibration_spectrum(p, o.law, spectrum_request(margs, pert, o.observe));
    JAMVIB_VERIFY(s.size() > 0, "validate: " + a.file + " has no non-trivial modes");
    JAMVIB_VERIFY(pert.kind != PerturbationKind::mode || pert.mode <= s.size(),
                  "validate: --mode " + std::to_string(pert.mode) + " is outside 1.." + std::to_string(s.size()));
    if (pert.kind == PerturbationKind::all_modes && !a.periods_given) lr.md.periods = all_modes_periods(s);
    lr.energies = log_grid(lo, hi, count);
    const int size = world_size();
    Progress progress("validate");
    lr.progress = [&](std::size_t done, std::size_t total) {
        progress.update("energies", double(done) / double(total));
    };
    const LinearResponseResult res = validate_linear_response(p, s, lr);
    progress.done();
    if (world_rank() != 0) return 0;
    const HarmonicTolerances& tol = lr.tolerances;
    const std::vector<HarmonicComparison>& rows = res.rows;
    const std::size_t first_fail = res.breakdown;
    const bool holds_lowest = res.holds_at_lowest_energy;
    const std::size_t steps = res.steps;
    const double timestep = res.timestep, seconds = res.seconds, ns = res.ns_per_particle_step;
    const std::string what = pert.kind == PerturbationKind::mode ? "mode " + std::to_string(pert.mode) : "all modes";
    if (a.json) {
        nlohmann::json arr = nlohmann::json::array();
        for (const HarmonicComparison& r : rows)
            arr.push_back(
                {{"energy_per_particle", r.energy_per_particle},
                 {"kinetic_temperature", r.kinetic_temperature},
                 {"harmonic_weight", r.harmonic_weight},
                 {"peak_offset_bins",
                  r.peak_offset_bins < 1e299 ? nlohmann::json(r.peak_offset_bins) : nlohmann::json(nullptr)},
                 {"omega_c_error", r.omega_c_error < 1e299 ? nlohmann::json(r.omega_c_error) : nlohmann::json(nullptr)},
                 {"overlap", r.overlap},
                 {"contacts_mean", r.contacts_mean},
                 {"contacts_missing_mean", r.contacts_missing_mean},
                 {"contact_broken", r.contact_broken},
                 {"energy_drift", r.energy_drift},
                 {"holds", r.holds(tol)},
                 {"failed", r.failures(tol)}});
        nlohmann::json j{
            {"file", a.file},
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
             {{"min_harmonic_weight", tol.min_weight},
              {"max_peak_offset_bins", tol.max_peak_offset_bins},
              {"max_omega_c_error", tol.max_omega_c_error},
              {"min_overlap", tol.min_overlap},
              {"contacts", "no MS contact opens"}}},
            {"holds_at_lowest_energy", holds_lowest},
            {"breakdown_energy_per_particle",
             first_fail < count ? nlohmann::json(rows[first_fail].energy_per_particle) : nlohmann::json(nullptr)},
            {"breakdown_kinetic_temperature",
             first_fail < count ? nlohmann::json(rows[first_fail].kinetic_temperature) : nlohmann::json(nullptr)},
            {"last_harmonic_energy_per_particle",
             first_fail > 0 ? nlohmann::json(rows[first_fail - 1].energy_per_particle) : nlohmann::json(nullptr)},
            {"rows", arr}};
        print_json(j);
        return holds_lowest ? 0 : 1;
    }
    std::printf(
        "validate %s: %s perturbation, alpha = %g, %s-sided, N = %zu, %zu steps of dt = %.4g per energy (%.0f periods "
        "of omega_1)\n",
        a.file.c_str(), what.c_str(), o.law.alpha, to_string(o.law.sides).c_str(), p.size(), steps, timestep,
        o.periods);
    std::printf(
        "tolerances: weight >= %.2f within +-%.0f bins, peak within %.0f bin, |omega^c/omega^d - 1| <= %.2f, overlap "
        ">= %.2f, no MS contact opens\n",
        tol.min_weight, tol.window_halfwidth_bins, tol.max_peak_offset_bins, tol.max_omega_c_error, tol.min_overlap);
    std::printf("%11s %11s %8s %8s %10s %8s %9s %9s %10s  %s\n", "E/N", "T_kin", "weight", "peak", "omega_c", "overlap",
                "contacts", "missing", "drift", "harmonic?");
    for (const HarmonicComparison& r : rows)
        std::printf("%11.3e %11.3e %8.4f %8s %10s %8.4f %9.3f %9.3f %10.2e  %s\n", r.energy_per_particle,
                    r.kinetic_temperature, r.harmonic_weight, fmt(r.peak_offset_bins, "%.2f").c_str(),
                    fmt(r.omega_c_error).c_str(), r.overlap, r.contacts_mean, r.contacts_missing_mean, r.energy_drift,
                    r.holds(tol) ? "yes" : ("no (" + r.failures(tol) + ")").c_str());
    if (first_fail == count)
        std::printf("the harmonic prediction holds at every energy up to E/N = %.3e (T = %.3e)\n",
                    rows.back().energy_per_particle, rows.back().kinetic_temperature);
    else if (first_fail == 0)
        std::printf("the harmonic prediction fails already at the lowest energy E/N = %.3e (%s)\n",
                    rows[0].energy_per_particle, rows[0].failures(tol).c_str());
    else
        std::printf("linear response breaks down between E/N = %.3e (T = %.3e) and E/N = %.3e (T = %.3e): %s\n",
                    rows[first_fail - 1].energy_per_particle, rows[first_fail - 1].kinetic_temperature,
                    rows[first_fail].energy_per_particle, rows[first_fail].kinetic_temperature,
                    rows[first_fail].failures(tol).c_str());
    std::printf("%.2f s, %.2f ns/particle-step\n", seconds, ns);
    return holds_lowest ? 0 : 1;
}

Registrar reg("validate",
              "Compare the measured response with the harmonic prediction over E/N; exit 0 iff it holds at the "
              "lowest energy (1 otherwise, 2 on bad input)",
              [](CLI::App& app) -> std::function<int()> {
                  auto a = std::make_shared<ValidateArgs>();
                  add_perturbation_options(app, *a, true);
                  app.add_option("--energies", a->energies,
                                 "LO:HI:COUNT log grid of E/N per mobile disk (default 1e-16:1e-6:11)");
                  add_run_options(app, *a);
                  app.add_option("--dos-method", a->dos_method,
                                 "--random: D(omega^d) by kpm (kernel polynomial method) or slq (stochastic Lanczos "
                                 "quadrature)")
                      ->capture_default_str();
                  app.add_option("--moments", a->kpm.moments,
                                 "--random: Chebyshev moments (slq: moments/2 Lanczos steps)")
                      ->check(count_in(2, 1'000'000))
                      ->capture_default_str();
                  app.add_option("--probes", a->kpm.probes, "--random: probe vectors of D(omega^d)")
                      ->check(count_in(1, 100'000))
                      ->capture_default_str();
                  app.add_option("--bins", a->bins, "--random: bins of the comparison over [0, omega_top]")
                      ->check(count_in(1, 100'000))
                      ->capture_default_str();
                  app.add_option("--output,-o", a->output,
                                 "--random: also write the comparison (HDF5, /dos_validation, data/README.md)");
                  app.footer(tolerance_text);
                  return [a, &app] {
                      a->periods_given = app.count("--periods") > 0;
                      a->steps_given = app.count("--steps") > 0;
                      a->segment_given = app.count("--segment-periods") > 0;
                      a->dense_rows_given = app.count("--dense-rows") > 0;
                      for (const char* f : {"--dos-method", "--moments", "--probes", "--bins", "--output", "--seed"})
                          if (app.count(f) > 0 && a->random_only_flag.empty()) a->random_only_flag = f;
                      return run_validate(*a);
                  };
              });

}  // namespace
}  // namespace jamvib::cli
