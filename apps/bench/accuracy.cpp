// jamvib-bench-accuracy: what accuracy costs in time (issue 5, item 1).
// For each knob a user sets, the error against a converged reference and the wall time,
// measured in the same run: MD timestep, record length and time origins, eigensolver
// tolerance and method (with the dense / shift-invert / slicing crossover in N), minimizer
// tolerance and precision (effect on ω_1 and the energy), covariance sampling length.
// Writes accuracy.json and accuracy.md (table) into --output-dir; apps/bench/accuracy_plot.py
// turns the JSON into Pareto plots. Every row says whether it is the library default and
// whether it lies on the measured Pareto front (no other setting is both faster and more
// accurate).
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "accuracy_rows.hpp"
#include "accuracy_user.hpp"
#include "bench_common.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/kpm.hpp"
#include "jamvib/md.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/peaks.hpp"
#include "jamvib/precision.hpp"
#include "jamvib/spectrum.hpp"
#include "jamvib/sweep.hpp"

using namespace jamvib;
using namespace jamvib::bench::accuracy;
using bench::quenched;  // solver timings where Δφ does not matter

namespace {

int run_report(int argc, char** argv) {
    CLI::App app{"jamvib-bench-accuracy: error against a converged reference and wall time for each accuracy knob"};
    bool quick = false;
    std::string out_dir = ".";
    app.add_flag("--quick", quick, "CI mode: smaller systems and fewer settings (< 1 min)");
    app.add_option("--output-dir", out_dir, "where accuracy.json and accuracy.md are written");
    std::string size = "small";
    app.add_option(
           "--size", size,
           "small: N = 16..1e4 (the toy systems, the hard cases, KPM); user: the sizes users run (N = 1e3..1e5, "
           "up to an hour on 2 cores); all: both")
        ->check(CLI::IsMember({"small", "user", "all"}))
        ->capture_default_str();
    std::size_t large_n = 100000;
    app.add_option("--large-n", large_n, "user sizes: N of the eigensolver tolerance, block and slice rows")
        ->check(CLI::Range(std::size_t(1000), std::size_t(10'000'000)))
        ->capture_default_str();
    std::string large_packing;
    app.add_option("--large-packing", large_packing,
                   "user sizes: an HDF5 packing for the eigensolver rows instead of a quench of --large-n disks");
    std::size_t slice_modes = 1000;
    app.add_option("--slice-modes", slice_modes, "user sizes: modes in the slice-size rows' range (0: no slice rows)")
        ->check(CLI::Range(std::size_t(0), std::size_t(100000)))
        ->capture_default_str();
    std::vector<std::size_t> md_sizes = {1000, 10000};
    app.add_option("--md-n", md_sizes, "user sizes: N of the MD knobs (repeatable)")
        ->check(CLI::Range(std::size_t(100), std::size_t(10'000'000)))
        ->capture_default_str();
    std::vector<std::size_t> kpm_sizes = {10000};
    app.add_option("--kpm-n", kpm_sizes, "user sizes: N of the KPM/SLQ rows (repeatable)")
        ->check(CLI::Range(std::size_t(1000), std::size_t(10'000'000)))
        ->capture_default_str();
    std::vector<std::string> kpm_packings;
    app.add_option(
        "--kpm-packing", kpm_packings,
        "user sizes: HDF5 packings for the KPM/SLQ rows (repeatable; instead of --kpm-n unless both are given)");
    double jamming_delta_phi = 1e-6;
    app.add_option("--jamming-delta-phi", jamming_delta_phi, "user sizes: delta_phi of the jamming tolerance rows")
        ->check(CLI::Range(1e-9, 0.1))
        ->capture_default_str();
    // Seed 1 at N = 1e4, delta_phi = 1e-6 is refused by the large-N route (it reaches 6.2e-5).
    std::uint64_t jamming_seed = 2;
    app.add_option("--jamming-seed", jamming_seed, "user sizes: seed of the jamming tolerance rows")
        ->check(CLI::NonNegativeNumber)
        ->capture_default_str();
    std::vector<std::string> knobs;
    const std::vector<std::string> all_knobs = {"md_timestep",
                                                "record_length",
                                                "covariance_length",
                                                "eigensolver_tolerance",
                                                "solver_method",
                                                "minimizer",
                                                "kpm",
                                                "jamming_tolerance",
                                                "hard_delta_phi",
                                                "hard_energy",
                                                "hard_degenerate",
                                                "critical_energy"};
    app.add_option("--knob", knobs, "measure only these knobs (repeatable; default all)")
        ->check(CLI::IsMember(all_knobs));
    if (const auto status = jamvib::bench::parse_command_line(app, argc, argv)) return *status;
    // CLI::Range lets NaN through (every comparison with it is false).
    JAMVIB_VERIFY(std::isfinite(jamming_delta_phi),
                  "--jamming-delta-phi must be a number in [1e-9, 0.1], got " + format_number(jamming_delta_phi));
    JAMVIB_VERIFY(large_packing.empty() || std::filesystem::is_regular_file(large_packing),
                  "--large-packing " + large_packing + " is not a file");
    // Read once here, so that a bad file is refused before the other rows are measured.
    for (const std::string& file : kpm_packings) {
        JAMVIB_VERIFY(std::filesystem::is_regular_file(file), "--kpm-packing " + file + " is not a file");
        (void)read_packing(file);
    }
    if (!kpm_packings.empty() && app.count("--kpm-n") == 0) kpm_sizes.clear();
    // Before any measurement: a missing output folder would otherwise be found an hour later.
    if (!std::filesystem::is_directory(out_dir)) {
        std::fprintf(stderr, "jamvib-bench-accuracy: error: --output-dir %s is not a directory\n", out_dir.c_str());
        return 2;
    }
    auto want = [&](const std::string& k) {
        return knobs.empty() || std::find(knobs.begin(), knobs.end(), k) != knobs.end();
    };
    JAMVIB_VERIFY(!quick || size == "small", "--quick is a subset of --size small, got --size " + size);
    const bool small = size != "user", user = size != "small";
    Session session;
    const auto t_start = clock_type::now();
    std::vector<Row> rows;
    // Long work shows where it is on a terminal; a pipe (CI, record.py) stays quiet.
    const bool terminal = isatty(fileno(stderr)) != 0;
    auto stage = [&](const std::string& what) {
        if (terminal) std::fprintf(stderr, "[%7.1f s] %s\n", since(t_start), what.c_str());
    };
    const std::size_t n_md = quick ? 16 : 32;
    const PairLaw linear{1.0, Sides::single};

    // --- 1. MD timestep: energy drift and the error of the D(ω^v) peak against ω^d. -------
    if (small && want("md_timestep")) {
        stage("md_timestep");
        const Packing p = jammed(n_md, 1e-5, 1.0);
        const Spectrum s = vibration_spectrum(p, linear);
        const std::size_t mode = s.size() / 2;
        std::vector<double> fractions =
            quick ? std::vector<double>{1.0 / 15, 1.0 / 60, 1.0 / 240}
                  : std::vector<double>{1.0 / 10, 1.0 / 15, 1.0 / 30, 1.0 / 60, 1.0 / 120, 1.0 / 240};
        for (double f : fractions) {
            MdOptions o;
            o.law = linear;
            o.dt_fraction = f;
            o.periods = 32;
            o.observe.vacf = true;
            double seconds = 0;
            const MdResult r =
                best_of(2, seconds, [&] { return vibrate(p, s, PerturbationKind::mode, mode, 1e-16, o); });
            Row row{"md_timestep", "dt = 2pi/omega_max / " + std::to_string(int(std::lround(1 / f))),
                    "energy fluctuation"};
            row.value = f;
            row.n = p.size();
            row.seconds = seconds;
            row.error = r.energy.fluctuation;
            row.is_default = std::abs(f - MdOptions{}.dt_fraction) < 1e-12;
            row.extra = {
                {"drift", r.energy.drift},
                {"peak_error_relative", std::abs(peak_omega(r) - s.frequencies[mode - 1]) / s.frequencies[mode - 1]},
                {"resolution_relative", r.vacf_resolution / s.frequencies[mode - 1]},
                {"steps", r.steps}};
            rows.push_back(row);
        }
    }
    // --- 2. Record length and time origins (segments): resolution and noise of D(ω^v). --
    // The reference is exact: an all-modes kick at E/N = 1e-16 is harmonic, every mode keeps
    // the same energy, so the converged D(ω^v) is (1/K) Σ_k δ(ω − ω^d_k). The error is the
    // Wasserstein-1 distance between the measured D(ω^v) and that line spectrum, over ω₁:
    // the mean distance spectral weight sits from where it belongs. It grows with the window
    // broadening (∝ resolution ω₁/segment_periods) and with the beat terms between modes
    // closer than the resolution (measured: none at this N, the error is the window alone).
    // The noise of D(ω^v), which averaging over time origins (segments) removes, is the
    // second objective (error2, below); a row is on the front if no other is as fast, as
    // well resolved and as quiet.
    // (The previous measure, |argmax D − ω_l| of one mode, was the distance from ω_l to the
    // nearest grid point: identical for every record length at one segment length, so it
    // could not see time origins at all.) Cost: the MD run itself.
    if (small && want("record_length")) {
        stage("record_length");
        const Packing p = jammed(n_md, 1e-5, 1.0);
        const Spectrum s = vibration_spectrum(p, linear);
        struct Setting {
            double periods, segment;
        };
        std::vector<Setting> settings;
        if (quick) settings = {{16, 16}, {64, 16}, {64, 32}, {64, 64}, {128, 32}};
        else
            for (double rec : {16.0, 32.0, 64.0, 128.0, 256.0})
                for (double seg : {4.0, 8.0, 16.0, 32.0, 64.0, 128.0})
                    if (seg <= rec) settings.push_back({rec, seg});
        const MdOptions defaults;
        bool has_default = false;
        for (const Setting& st : settings)
            has_default = has_default || (st.periods == defaults.periods && st.segment == defaults.segment_periods);
        if (!has_default) settings.push_back({defaults.periods, defaults.segment_periods});
        const double w1 = s.frequencies.front();
        for (const Setting& st : settings) {
            MdOptions o;
            o.law = linear;
            o.periods = st.periods;
            o.segment_periods = st.segment;
            o.observe.vacf = true;
            // The four runs below have the same length and cost; the row's time is the
            // fastest of them (best of 4: at ~20 ms per run the shared machine's wall
            // time otherwise varies 3x, measured, and would decide the front by luck).
            auto t0 = clock_type::now();
            const MdResult r = vibrate(p, s, PerturbationKind::all_modes, 0, 1e-16, o);
            double seconds = since(t0);
            const double w = wasserstein_to_lines(r.vacf_omega, r.vacf_density, s.frequencies);
            Row row{"record_length",
                    "periods " + std::to_string(int(st.periods)) + ", segment " + std::to_string(int(st.segment)),
                    "W1(D_v, D_d) / omega_1"};
            row.value = st.periods;
            row.n = p.size();
            row.seconds = seconds;
            row.error = w / w1;
            row.is_default = st.periods == defaults.periods && st.segment == defaults.segment_periods;
            row.extra = {{"segments", r.vacf_segments}, {"resolution_over_omega1", r.vacf_resolution / w1}};
            // A single mode through the peak finder (parabola in log D): the line position error.
            const std::size_t mode = 2;
            t0 = clock_type::now();
            const MdResult single = vibrate(p, s, PerturbationKind::mode, mode, 1e-16, o);
            seconds = std::min(seconds, since(t0));
            const auto pk = find_peaks(single.vacf_omega, single.vacf_density);
            double best = std::numeric_limits<double>::infinity();
            for (const Peak& q : pk) best = std::min(best, std::abs(q.frequency - s.frequencies[mode - 1]));
            row.extra["mode2_peak_error_relative"] = best / s.frequencies[mode - 1];
            // Noise (error2): half the L1 distance between the D(ω^v) of two random kicks
            // (seeds 1, 2) at E/N = 1e-11, on the same grid (so no resolution bias): the
            // fraction of spectral weight one run puts elsewhere than another. It falls
            // as 1/√segments (measured), which is what time origins buy.
            auto kicked = [&](std::uint64_t seed) {
                Perturbation pert;
                pert.kind = PerturbationKind::random;
                pert.energy_per_particle = 1e-11;
                pert.seed = seed;
                const auto t1 = clock_type::now();
                MdResult m = run_vibration(p, s, pert, o);
                seconds = std::min(seconds, since(t1));
                return m;
            };
            const MdResult a = kicked(1), b = kicked(2);
            double tv = 0, ta = 0, tb = 0;
            for (std::size_t i = 0; i < a.vacf_density.size(); ++i) ta += a.vacf_density[i], tb += b.vacf_density[i];
            for (std::size_t i = 0; i < a.vacf_density.size(); ++i)
                tv += std::abs(a.vacf_density[i] / ta - b.vacf_density[i] / tb);
            row.error2_name = "noise: TV(D_v seed 1, D_v seed 2)";
            row.error2 = tv / 2;
            row.seconds = seconds;
            rows.push_back(row);
        }
    }
    // --- 3. Covariance sampling length: error of ω^c against ω^d. ------------------------
    if (small && want("covariance_length")) {
        stage("covariance_length");
        const Packing p = jammed(n_md, 1e-5, 1.0);
        const Spectrum s = vibration_spectrum(p, linear);
        std::vector<double> lengths = quick ? std::vector<double>{16, 64} : std::vector<double>{16, 64, 256, 1024};
        for (double periods : lengths) {
            MdOptions o;
            o.law = linear;
            o.periods = periods;
            o.observe.covariance = true;
            double seconds = 0;
            const MdResult r = best_of(periods <= 64 ? 2 : 1, seconds,
                                       [&] { return vibrate(p, s, PerturbationKind::all_modes, 0, 1e-16, o); });
            std::vector<double> rel;
            for (std::size_t k = 0; k < std::min(s.size(), r.covariance_frequencies.size()); ++k)
                if (std::isfinite(r.covariance_frequencies[k]))
                    rel.push_back(std::abs(r.covariance_frequencies[k] - s.frequencies[k]) / s.frequencies[k]);
            std::sort(rel.begin(), rel.end());
            Row row{"covariance_length", "periods " + std::to_string(int(periods)), "median |omega_c/omega_d - 1|"};
            row.value = periods;
            row.n = p.size();
            row.seconds = seconds;
            row.error = rel.empty() ? 1.0 : rel[rel.size() / 2];
            row.is_default = periods == MdOptions{}.periods;
            row.extra = {{"max_relative", rel.empty() ? 1.0 : rel.back()}};
            rows.push_back(row);
        }
    }
    // --- 4. Eigensolver tolerance (shift-invert, lowest 10) against dense LAPACK. --------
    const std::size_t n_eig = quick ? 64 : 128;
    if (small && want("eigensolver_tolerance")) {
        stage("eigensolver_tolerance");
        const Packing p = jammed(n_eig, 1e-5, 1.0);
        SpectrumRequest dense_request;
        dense_request.solver = SolverKind::dense;
        const Spectrum dense = compute_spectrum(p, linear, dense_request);
        for (double tol : {1e-4, 1e-8, 1e-12}) {
            SpectrumRequest r;
            r.which = SpectrumRequest::Which::lowest;
            r.count = 10;
            r.solver = SolverKind::shift_invert;
            r.tolerance = tol;
            const auto t0 = clock_type::now();
            const Spectrum si = compute_spectrum(p, linear, r);
            double err = 0;
            for (std::size_t k = 0; k < si.size(); ++k)
                err = std::max(err, std::abs(si.eigenvalues[k] - dense.eigenvalues[k]) / dense.eigenvalues[k]);
            double res = 0;
            for (double x : si.residuals) res = std::max(res, x / dense.k_max);
            char name[48];
            std::snprintf(name, sizeof name, "shift-invert tol %.0e", tol);
            Row row{"eigensolver_tolerance", name, "max |k/k_dense - 1|"};
            row.value = tol;
            row.n = p.size();
            row.seconds = since(t0);
            row.error = err;
            // What the tolerance controls is the residual; the eigenvalues converge past it.
            row.error2_name = "max residual / k_max";
            row.error2 = res;
            row.error_floor = 1e-15;  // residuals and eigenvalue errors reach rounding here
            row.is_default = tol == SpectrumRequest{}.tolerance;
            row.extra = {{"max_residual_over_kmax", res}, {"dense_seconds", dense.seconds}};
            rows.push_back(row);
        }
    }
    // --- 5. Eigensolver method crossover in N (lowest 20 modes and all modes). ------------
    if (small && want("solver_method")) {
        stage("solver_method");
        {  // warm-up: the first LAPACK/PETSc call pays one-time initialisation
            SpectrumRequest w;
            w.solver = SolverKind::dense;
            (void)compute_spectrum(quenched(32, 1, 0.86), linear, w);
        }
        std::vector<std::size_t> sizes =
            quick ? std::vector<std::size_t>{64, 256} : std::vector<std::size_t>{64, 256, 1024, 2048};
        for (std::size_t n : sizes) {
            const Packing p = quenched(n, 7, 0.86);
            for (SolverKind kind : {SolverKind::dense, SolverKind::shift_invert, SolverKind::slicing}) {
                SpectrumRequest r;
                r.solver = kind;
                if (kind == SolverKind::slicing) {
                    r.which = SpectrumRequest::Which::range;
                    r.omega_min = 1e-6;
                    r.omega_max = 0.25;  // the low band the paper's D(ω) resolves
                } else {
                    r.which = SpectrumRequest::Which::lowest;
                    r.count = 20;
                }
                const auto t0 = clock_type::now();
                const Spectrum s = compute_spectrum(p, linear, r);
                const double seconds = since(t0);
                double res = 0;
                for (double x : s.residuals) res = std::max(res, x / std::max(s.k_max, 1e-300));
                Row row{"solver_method_N" + std::to_string(n), to_string(kind), "max residual / k_max"};
                row.value = double(n);
                row.n = n;
                row.seconds = seconds;
                row.error = res;
                // Dense LAPACK reaches ~1e-15 k_max: differences below are rounding.
                row.error_floor = 1e-15;
                // The automatic choice is the default: what compute_spectrum picks for lowest 20.
                SpectrumRequest automatic;
                automatic.which = SpectrumRequest::Which::lowest;
                automatic.count = 20;
                const std::size_t rows_reduced = s.n_dof;
                const bool auto_dense = rows_reduced <= 2000 || 20 * 4 >= rows_reduced;
                row.is_default = kind == (auto_dense ? SolverKind::dense : SolverKind::shift_invert);
                row.extra = {{"modes", s.size()}, {"rows", rows_reduced}};
                rows.push_back(row);
            }
        }
    }
    // --- 6. Minimizer tolerance and precision: effect on ω_1 and the energy. --------------
    if (small && want("minimizer")) {
        stage("minimizer");
        const double delta_phi = 1e-7;
        for (double alpha : {1.0, 1.5}) {
            const PairLaw law{alpha, Sides::single};
            // Reference: the library default, then extended precision.
            Packing ref = jammed(32, delta_phi, alpha);
            refine_extended(ref, law);
            const double e_ref = extended_residual(ref, law).energy;
            const double w1_ref = compute_spectrum(ref, law).frequencies.front();
            // The floor of this comparison: how close to the exact minimum's ω₁ double precision
            // can get, measured independently of the settings below. A double-precision
            // minimizer stops where the force evaluated in double is rounding noise, ~k·ulp per
            // contact; a Newton step there moves the positions by H⁻¹ times that noise, which
            // along the soft modes (λ₁ ≪ λ_max) is far more than one ulp, and ω₁ moves with it
            // (one ulp of position noise alone underestimates the spread: 3 such draws gave
            // 6e-14 at α = 1 while the default landed at 1.6e-13). So each draw starts from the
            // exact (extended-precision) minimum rounded to double and perturbed by one ulp of
            // random noise, and lets the library's Newton iterate at the floor (newton_only:
            // no FIRE, already in the basin; it keeps its best iterate there). Every result is a
            // point that double precision cannot tell from the minimum, so the largest
            // |ω₁/ω₁_ref − 1| over the draws is what double can be expected to reach; rows
            // closer than that count as equal (mark_pareto). The row of a setting is one sample
            // of the same spread, and mark_pareto calls one error better than another only
            // below half of it, so the floor is the maximum of kFloorDraws = 48 draws (≈ the
            // 98th percentile), not a typical value. Measured (N = 32, Δφ = 1e-7): 8 disjoint
            // sets of 48 draws gave floors 1.2-1.7e-13 (α = 1) and 2.5-4.3e-9 (α = 1.5), pooled
            // median 4.9e-14 / 1.1e-9; the default minimizer from 96 starts perturbed by 1e-6
            // has median 5e-14, max 1.5e-13 at α = 1, i.e. the same distribution. The maxima
            // of the two halves of the draws are reported to show the floor's stability.
            constexpr int kFloorDraws = 48;
            std::vector<double> floor_draws, residual_draws;
            for (int draw = 0; draw < kFloorDraws; ++draw) {
                Packing r = ref;
                r.position_low.clear();
                std::mt19937_64 ulp_rng(100 + std::uint64_t(draw));
                std::uniform_real_distribution<double> u(-1.0, 1.0);
                for (double& x : r.position) x += u(ulp_rng) * std::abs(x) * std::numeric_limits<double>::epsilon();
                MinimizeOptions fo;
                fo.newton_only = true;
                minimize(r, law, fo);
                const Spectrum fs = compute_spectrum(r, law);
                if (fs.frequencies.empty() || fs.n_zero_unexpected != 0)
                    numerical_error("accuracy: Newton at the floor left the reference minimum (alpha "
                                    + format_number(alpha) + ")");
                floor_draws.push_back(std::abs(fs.frequencies.front() / w1_ref - 1.0));
                residual_draws.push_back(extended_residual(r, law).relative);
            }
            const double w1_floor = *std::max_element(floor_draws.begin(), floor_draws.end());
            // The force-balance floor (error2), from the same draws: the largest residual,
            // evaluated in double-double, of a double-precision minimum at the floor.
            const double residual_floor = *std::max_element(residual_draws.begin(), residual_draws.end());
            const double w1_floor_half1 = *std::max_element(floor_draws.begin(), floor_draws.begin() + kFloorDraws / 2);
            const double w1_floor_half2 = *std::max_element(floor_draws.begin() + kFloorDraws / 2, floor_draws.end());
            std::vector<double> sorted_draws = floor_draws;
            std::sort(sorted_draws.begin(), sorted_draws.end());
            const double w1_floor_median = sorted_draws[sorted_draws.size() / 2];
            // E_c (first contact breaks) for a mode-1 kick, by the sweep's bisection to 1 %, on
            // a grid that brackets it at this Δφ (E_c/N ∝ Δφ²: ~1e-19 here); 16 t₁ per run.
            auto critical_energy = [&](const Packing& p) {
                SpectrumRequest rq;
                rq.vectors = true;
                const Spectrum sp = compute_spectrum(p, law, rq);
                SweepOptions so;
                so.perturbation.kind = PerturbationKind::mode;
                so.perturbation.mode = 1;
                so.md.law = law;
                so.md.periods = 16;
                so.energy_min = 1e-24;
                so.energy_max = 1e-14;
                so.count = 6;
                so.distribute = false;
                return run_sweep(p, sp, so).E_c;
            };
            const double ec_ref = critical_energy(ref);
            // Start every setting from the same state: the reference perturbed by 1e-6.
            Packing start = ref;
            start.position_low.clear();
            std::mt19937_64 rng(3);
            std::normal_distribution<double> g(0.0, 1e-6);
            for (double& x : start.position) x += g(rng);
            struct Setting {
                std::string name;
                double tol;
                bool newton, extended;
            };
            std::vector<Setting> settings = {{"FIRE only, tol 1e-4", 1e-4, false, false},
                                             {"FIRE only, tol 1e-7", 1e-7, false, false},
                                             {"Newton, tol 1e-10", 1e-10, true, false},
                                             {"Newton, tol 1e-13 (default)", 1e-13, true, false},
                                             {"Newton + extended precision", 1e-13, true, true}};
            if (quick) settings.erase(settings.begin() + 1);
            // Timing: one minimization at N = 32 takes ~0.5-2 ms, where single timings jitter
            // by 2× on the shared machine and a setting doing strictly more work (extended =
            // the default + refine_extended) was measured faster. So each timing is a block of
            // k identical minimizations lasting ≥ 20 ms (k calibrated per setting), the blocks
            // of all settings are taken in turn, round-robin, so that a load change on the
            // machine hits every setting alike, and each setting keeps the fastest of
            // kRounds blocks divided by k. Block-to-block jitter is then a few %, well inside
            // mark_pareto's 20 %; its absolute margin (2 ms per timing) shrinks to 2 ms / k.
            // Fewer rounds let a setting with more work (extended precision, +15 %) time
            // below the default on a machine whose single runs vary by up to 30 %.
            auto minimize_setting = [&](const Setting& st, Packing& q) {
                MinimizeOptions o;
                o.relative_force_tolerance = st.tol;
                o.use_newton = st.newton;
                minimize(q, law, o);
                if (st.extended) refine_extended(q, law);
            };
            constexpr int kRounds = 15;
            constexpr double kBlockSeconds = 0.02;
            std::vector<std::size_t> repeats(settings.size());
            std::vector<double> per_run(settings.size(), std::numeric_limits<double>::infinity());
            std::vector<Packing> results(settings.size());
            for (std::size_t i = 0; i < settings.size(); ++i) {  // calibration (also warms up)
                Packing q = start;
                const auto t0 = clock_type::now();
                minimize_setting(settings[i], q);
                repeats[i] = std::size_t(std::ceil(kBlockSeconds / std::max(since(t0), 1e-6)));
            }
            // Only blocks of ≥ kBlockSeconds count; a shorter one (the calibration run was slow)
            // re-calibrates k. Rounds go on until every setting has kRounds such blocks.
            std::vector<int> accepted(settings.size(), 0);
            for (int round = 0; *std::min_element(accepted.begin(), accepted.end()) < kRounds; ++round) {
                if (round >= 4 * kRounds) numerical_error("accuracy: minimizer timings never reached 20 ms blocks");
                for (std::size_t i = 0; i < settings.size(); ++i) {
                    std::vector<Packing> block(repeats[i], start);  // copies made outside the timing
                    const auto t0 = clock_type::now();
                    for (Packing& q : block) minimize_setting(settings[i], q);
                    const double seconds = since(t0);
                    results[i] = std::move(block.back());
                    if (seconds < kBlockSeconds) {
                        repeats[i] = std::size_t(std::ceil(double(repeats[i]) * 1.2 * kBlockSeconds / seconds));
                        continue;
                    }
                    ++accepted[i];
                    per_run[i] = std::min(per_run[i], seconds / double(block.size()));
                }
            }
            for (std::size_t i = 0; i < settings.size(); ++i) {
                const Setting& st = settings[i];
                const Packing& q = results[i];
                const double seconds = per_run[i];
                const ExtendedResidual res = extended_residual(q, law);
                const Spectrum sp = compute_spectrum(q, law);
                const double w1 = sp.frequencies.empty() ? 0.0 : sp.frequencies.front();
                Row row{std::string("minimizer_alpha") + (alpha == 1.0 ? "1" : "1.5"), st.name,
                        "|omega_1/omega_1_ref - 1|"};
                row.value = st.tol;
                row.n = q.size();
                row.seconds = seconds;
                row.error = std::abs(w1 / w1_ref - 1.0);
                row.error_floor = w1_floor;
                row.time_resolution = 2e-3 / double(repeats[i]);  // k of the last block (≥ 20 ms)
                row.is_default = st.newton && !st.extended && st.tol == MinimizeOptions{}.relative_force_tolerance;
                // The second objective is what a minimizer is for: force balance, evaluated in
                // double-double so that it is not itself rounding noise. ω₁ alone cannot tell a
                // balanced packing from one that is not: since FIRE's step respects the
                // stability limit, FIRE to 1e-4 from a 1e-6 start lands within the
                // ω₁ floor at α = 1 with a force residual 100× the default's.
                row.error2_name = "max |sum F| / <|F|> (double-double)";
                row.error2 = res.relative;
                row.error2_floor = residual_floor;
                const double ec = critical_energy(q);
                row.extra = {{"force_residual_dd", res.relative},
                             {"energy_error_relative", std::abs(res.energy - e_ref) / e_ref},
                             {"zero_modes_unexpected", sp.n_zero_unexpected},
                             {"E_c", ec},
                             {"E_c_error_relative", std::abs(ec / ec_ref - 1.0)},
                             {"omega_1_double_floor", w1_floor},
                             {"force_residual_double_floor", residual_floor},
                             {"omega_1_floor_median", w1_floor_median},
                             {"omega_1_floor_halves", {w1_floor_half1, w1_floor_half2}},
                             {"timing_repeats", repeats[i]}};
                rows.push_back(row);
            }
        }
    }
    // --- 7. Density of states from matrix-vector products (KPM and SLQ): moments and
    // probes against the exact spectrum (dense LAPACK) of the same packing. ------------
    if (small && want("kpm")) {
        stage("kpm");
        const std::vector<std::size_t> sizes =
            quick ? std::vector<std::size_t>{500} : std::vector<std::size_t>{2000, 10000};
        for (const std::size_t n : sizes) {
            const Packing p = quenched(n, 1, 0.86);
            SpectrumRequest dense_request;
            dense_request.solver = SolverKind::dense;
            const Spectrum exact = compute_spectrum(p, linear, dense_request);
            std::vector<double> w = exact.frequencies;
            std::sort(w.begin(), w.end());
            struct Setting {
                std::size_t moments, probes;
            };
            std::vector<Setting> settings = {{128, 16}, {256, 16}, {512, 4}, {512, 16}, {512, 64}, {1024, 16}};
            if (quick) settings = {{128, 16}, {256, 16}, {512, 4}};
            // KPM and SLQ at the same settings: the same probes and the same matrix-vector
            // products (moments/2 per probe), so each pair of rows compares equal budgets.
            for (const Setting& st : settings)
                for (const StochasticDosMethod method : {StochasticDosMethod::kpm, StochasticDosMethod::slq}) {
                    KpmOptions o;
                    o.method = method;
                    o.moments = st.moments;
                    o.probes = st.probes;
                    const auto t0 = clock_type::now();
                    const KpmMoments k = stochastic_dos(p, linear, o);
                    const double seconds = since(t0);
                    // W1 of the cumulative weights on 2000 bins over the expansion's range, and the
                    // fraction of modes below 0.03 ω_max (the low-frequency end of the plateau, a few
                    // kernel widths: what the moments resolve) against the exact count there.
                    const double top = kpm_omega_limit({&k});
                    std::vector<double> edges(2001);
                    for (std::size_t b = 0; b < edges.size(); ++b) edges[b] = top * double(b) / 2000.0;
                    const KpmDensity d = kpm_density({&k}, edges);
                    double c = 0, w1 = 0;
                    std::size_t below = 0;
                    for (std::size_t b = 0; b + 1 < edges.size(); ++b) {
                        const double width = edges[b + 1] - edges[b];
                        c += d.density[b] * width;
                        while (below < w.size() && w[below] <= edges[b + 1]) ++below;
                        w1 += std::abs(c - double(below) / double(w.size())) * width;
                    }
                    const double low = 0.03 * w.back();
                    const double exact_low =
                        double(std::lower_bound(w.begin(), w.end(), low) - w.begin()) / double(w.size());
                    const KpmDensity dl = kpm_density({&k}, {0.0, low});
                    char name[64];
                    std::snprintf(name, sizeof name, "N %zu, %zu moments, %zu probes", n, st.moments, st.probes);
                    // One knob for both methods: the Pareto front compares them at equal budgets.
                    Row row{"dos_matvec", to_string(method) + ", " + name, "W1(D, D_exact) / omega_max"};
                    row.value = double(st.moments);
                    row.n = n;
                    row.seconds = seconds;
                    row.error = w1 / w.back();
                    row.error2_name = "|N(omega < 0.03 omega_max) / N_exact - 1|";
                    row.error2 = std::abs(dl.density[0] * low / exact_low - 1.0);
                    row.error_floor = 1e-4;  // the 2000-bin cumulative on the expansion's range
                    row.is_default = method == KpmOptions{}.method && st.moments == KpmOptions{}.moments
                                     && st.probes == KpmOptions{}.probes;
                    row.extra = {{"method", to_string(method)},
                                 {"n", n},
                                 {"moments", st.moments},
                                 {"probes", st.probes},
                                 {"matvecs", k.matvecs},
                                 {"resolution", d.resolution},
                                 {"exact_seconds", exact.seconds},
                                 {"exact_low_fraction", exact_low},
                                 {"omega_top", top}};
                    rows.push_back(row);
                }
        }
    }
    if (small && !quick && want("critical_energy")) {
        stage("critical_energy");
        critical_energy_knob(rows);
    }
    // --- 8. Hard cases: Δφ = 1e-8, E/N = 1e-16, a degenerate spectrum. --------------------
    if (small && want("hard_delta_phi")) {
        stage("hard_delta_phi");
        hard_delta_phi(rows, quick ? 64 : 256, 1e-6, 3);
        hard_delta_phi(rows, quick ? 64 : 256, 1e-8, 3);
    }
    if (small && !quick && want("hard_energy")) {
        stage("hard_energy");
        hard_energy(rows, 2);
    }
    if (small && want("hard_degenerate")) {
        stage("hard_degenerate");
        hard_degenerate(rows, quick ? 1 : 3);
    }
    // --- 9. The sizes users run (accuracy_user.hpp). -------------------------------------
    if (user) {
        constexpr int kRepeats = 2;
        if (want("eigensolver_tolerance")) {
            const Packing p = large_packing.empty() ? quenched(large_n, 11, 0.86) : read_packing(large_packing);
            stage("eigensolver tolerance, block and slice size at N = " + std::to_string(p.size()));
            eigensolver_user(rows, p, 100, slice_modes, kRepeats);
        }
        if (want("solver_method")) {
            stage("solver crossover");
            crossover_user(rows, {1000, 2000, 5000, 10000, 20000}, 2000, kRepeats);
        }
        for (std::size_t n : md_sizes) {
            stage("MD knobs at N = " + std::to_string(n));
            md_user(rows, n, want, kRepeats);
        }
        if (want("minimizer")) {
            stage("minimizer at N = 1e4");
            minimizer_user(rows, 10000, kRepeats);
        }
        if (want("kpm")) {
            for (std::size_t n : kpm_sizes) {
                stage("KPM and SLQ at N = " + std::to_string(n));
                dos_matvec_user(rows, quenched(n, 1, 0.86), kRepeats);
            }
            for (const std::string& file : kpm_packings) {
                const Packing p = read_packing(file);
                stage("KPM and SLQ on " + file + " (N = " + std::to_string(p.size()) + ")");
                dos_matvec_user(rows, p, kRepeats);
            }
        }
        if (want("jamming_tolerance")) {
            stage("jamming protocol tolerance at N = 1e4, delta_phi = " + format_number(jamming_delta_phi));
            jamming_user(rows, 10000, jamming_delta_phi, jamming_seed);
        }
    }
    mark_pareto(rows);

    // --- Output: JSON and a Markdown table. ----------------------------------------------
    nlohmann::json j;
    j["quick"] = quick;
    j["size"] = size;
    j["seconds_total"] = since(t_start);
    j["rows"] = nlohmann::json::array();
    for (const Row& r : rows)
        j["rows"].push_back(
            {{"knob", r.knob},
             {"setting", r.setting},
             {"value", r.value},
             {"error_name", r.error_name},
             {"error", r.error},
             {"seconds", r.seconds},
             {"seconds_spread", r.seconds_spread},
             {"repeats", r.repeats},
             {"n", r.n},
             {"error2_name", r.error2_name},
             {"error2", std::isfinite(r.error2) ? nlohmann::json(r.error2) : nlohmann::json(nullptr)},
             {"error_floor", r.error_floor},
             {"error2_floor", std::isfinite(r.error2_floor) ? nlohmann::json(r.error2_floor) : nlohmann::json(nullptr)},
             {"default", r.is_default},
             {"pareto", r.pareto},
             {"extra", r.extra}});
    // Each file complete or absent: written to a temporary and renamed.
    auto write_text = [](const std::string& path, const std::string& text) {
        AtomicOutput out(path);
        {
            std::ofstream f(out.temporary_path());
            f << text;
            f.close();
            if (!f) input_error("accuracy: cannot write " + path);
        }
        out.commit();
    };
    write_text(out_dir + "/accuracy.json", j.dump(2) + "\n");
    std::ostringstream md;
    md << "| knob | setting | N | error measure | error | wall s (best) | spread s | default | on Pareto front | "
          "details "
          "|\n";
    md << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (const Row& r : rows) {
        char err[32], sec[32], spread[32];
        std::snprintf(err, sizeof err, "%.3g", r.error);
        std::snprintf(sec, sizeof sec, "%.3g", r.seconds);
        std::snprintf(spread, sizeof spread, r.repeats > 1 ? "%.2g" : "(1 run)", r.seconds_spread);
        std::string details;
        if (std::isfinite(r.error2)) {
            char buf[96];
            std::snprintf(buf, sizeof buf, "%s %.3g", r.error2_name.c_str(), r.error2);
            details = buf;
        }
        for (auto it = r.extra.begin(); it != r.extra.end(); ++it) {
            char buf[96];
            if (it->is_number_float()) std::snprintf(buf, sizeof buf, "%s %.3g", it.key().c_str(), it->get<double>());
            else if (it->is_array() && !it->empty() && it->front().is_number_float()) {
                std::string list;
                for (const auto& v : *it) {
                    char num[32];
                    std::snprintf(num, sizeof num, "%.3g", v.get<double>());
                    list += (list.empty() ? "" : ", ") + std::string(num);
                }
                std::snprintf(buf, sizeof buf, "%s [%s]", it.key().c_str(), list.c_str());
            } else std::snprintf(buf, sizeof buf, "%s %s", it.key().c_str(), it->dump().c_str());
            details += (details.empty() ? "" : "; ") + std::string(buf);
        }
        auto cell = [](std::string text) {  // a literal | would split the Markdown cell
            for (std::size_t i = text.find('|'); i != std::string::npos; i = text.find('|', i + 2))
                text.insert(i, "\\");
            return text;
        };
        md << "| " << r.knob << " | " << cell(r.setting) << " | " << r.n << " | " << cell(r.error_name) << " | " << err
           << " | " << sec << " | " << spread << " | " << (r.is_default ? "**yes**" : "") << " | "
           << (r.pareto ? "yes" : "no") << " | " << cell(details) << " |\n";
    }
    write_text(out_dir + "/accuracy.md", md.str());
    std::printf("%s\n", nlohmann::json{{"rows", rows.size()},
                                       {"seconds_total", since(t_start)},
                                       {"json", out_dir + "/accuracy.json"},
                                       {"markdown", out_dir + "/accuracy.md"}}
                            .dump()
                            .c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    // A knob that cannot run at a size (a buffer limit, a protocol that does not converge)
    // ends the report with one message and a status, never an abort.
    try {
        return run_report(argc, argv);
    } catch (const Error& e) {
        std::fprintf(stderr, "jamvib-bench-accuracy: error: %s\n", e.what());
        return e.kind() == ErrorKind::input ? 2 : 1;
    }
}
