#pragma once
// jamvib-bench-accuracy at the sizes users run (--size user) and the hard cases: the same
// knobs as the small-size report, each row at N ≥ 1e3 timed as the best of repeats with the
// spread recorded, and its error against a converged reference computed in the same run on
// what a user reads (ω₁ and the lowest eigenvalues, D(ω^v), ω^c, the pressure).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "accuracy_rows.hpp"
#include "bench_common.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/kpm.hpp"
#include "jamvib/md.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/peaks.hpp"
#include "jamvib/precision.hpp"
#include "jamvib/spectrum.hpp"
#include "jamvib/sweep.hpp"

namespace jamvib::bench::accuracy {

/// "N 1e5" style names for knob suffixes.
inline std::string size_tag(std::size_t n) {
    char b[32];
    const int e = int(std::floor(std::log10(double(n)) + 1e-9));
    const double m = double(n) / std::pow(10.0, e);
    if (std::abs(m - 1.0) < 1e-9) std::snprintf(b, sizeof b, "N1e%d", e);
    else std::snprintf(b, sizeof b, "N%ge%d", m, e);
    return b;
}

/// The lowest \p k non-trivial modes by shift-invert on this rank.
inline Spectrum lowest_modes(const Packing& p, const PairLaw& law, std::size_t k, double tolerance,
                             std::size_t block = SolverTuning::automatic_block) {
    SpectrumRequest r;
    r.which = SpectrumRequest::Which::lowest;
    r.count = k;
    r.solver = SolverKind::shift_invert;
    r.tolerance = tolerance;
    r.tuning.block = block;
    return compute_spectrum(p, law, r);
}

/// max_k |k_k / k_ref,k − 1| over the lowest \p count modes (0: all of \p ref); 1 if \p s
/// lacks any of them.
inline double eigenvalue_error(const Spectrum& s, const Spectrum& ref, std::size_t count = 0) {
    const std::size_t k = count ? std::min(count, ref.size()) : ref.size();
    double e = 0;
    for (std::size_t i = 0; i < std::min(k, s.size()); ++i)
        e = std::max(e, std::abs(s.eigenvalues[i] / ref.eigenvalues[i] - 1.0));
    return s.size() < k ? std::max(e, 1.0) : e;
}

/// The relative error of the lowest eigenvalue that rounding alone leaves: a residual of
/// a few ε·k_max is the best any solver reaches, and it shifts k₁ by as much.
inline double rounding_floor(const Spectrum& ref) {
    return ref.size() ? 10 * std::numeric_limits<double>::epsilon() * ref.k_max / ref.eigenvalues.front() : 1e-13;
}

/// Eigensolver tolerance, block size and slice size on \p p: the lowest \p lowest modes
/// (tolerance, block) and the range holding about \p slice_modes modes (slice size; 0: no
/// slice rows), against a reference solved at tolerance 1e-14 in the same run.
inline void eigensolver_user(std::vector<Row>& rows, const Packing& p, std::size_t lowest, std::size_t slice_modes,
                             int repeats) {
    const PairLaw linear{1.0, Sides::single};
    const std::size_t n = p.size();
    const Spectrum ref = lowest_modes(p, linear, lowest, 1e-14);
    const double floor = rounding_floor(ref);
    const std::string tag = size_tag(n);
    for (double tol : {1e-4, 1e-6, 1e-8, 1e-10, 1e-12}) {
        Timing t;
        const Spectrum s = timed(repeats, t, [&] { return lowest_modes(p, linear, lowest, tol); });
        char name[64];
        std::snprintf(name, sizeof name, "lowest %zu, tol %.0e", lowest, tol);
        Row row{"eigensolver_tolerance_" + tag, name, "max |k/k_ref - 1|"};
        row.n = n;
        row.value = tol;
        set_timing(row, t);
        row.error = eigenvalue_error(s, ref);
        row.error_floor = floor;
        row.error2_name = "|omega_1/omega_1_ref - 1|";
        row.error2 = std::abs(s.frequencies.front() / ref.frequencies.front() - 1.0);
        row.is_default = tol == SpectrumRequest{}.tolerance;
        double res = 0;
        for (double x : s.residuals) res = std::max(res, x / s.k_max);
        row.extra = {{"max_residual_over_kmax", res}, {"reference_seconds", ref.seconds}};
        rows.push_back(row);
    }
    for (std::size_t block : {std::size_t(0), std::size_t(4), std::size_t(8), std::size_t(16)}) {
        Timing t;
        const Spectrum s =
            timed(repeats, t, [&] { return lowest_modes(p, linear, lowest, SpectrumRequest{}.tolerance, block); });
        const std::string name =
            "lowest " + std::to_string(lowest) + ", " + (block ? "block " + std::to_string(block) : "SLEPc (block 0)");
        Row row{"eigensolver_block_" + tag, name, "max |k/k_ref - 1|"};
        row.n = n;
        row.value = double(block);
        set_timing(row, t);
        row.error = eigenvalue_error(s, ref);
        row.error_floor = floor;
        // The automatic block is 8 below 500 wanted pairs (SolverTuning::block).
        row.is_default = block == 8;
        rows.push_back(row);
    }
    if (slice_modes == 0) return;
    // The range [ω₁/2, ω_hi] with ω_hi from a Debye count (∝ ω²) scaled from the lowest
    // `lowest`: about slice_modes modes; every setting solves the same range.
    const double hi = ref.frequencies.back() * std::sqrt(double(slice_modes) / double(lowest));
    std::size_t count_default = 0;
    std::vector<Row> slice_rows;
    for (std::size_t block : {std::size_t(50), std::size_t(100), std::size_t(200)}) {
        SpectrumRequest r;
        r.which = SpectrumRequest::Which::range;
        r.solver = SolverKind::slicing;
        r.omega_min = 0.5 * ref.frequencies.front();
        r.omega_max = hi;
        r.tuning.slice_block = block;
        Timing t;
        const Spectrum s = timed(repeats, t, [&] { return compute_spectrum(p, linear, r); });
        Row row{"slice_size_" + tag, "range to omega " + format_number(hi) + ", slices of " + std::to_string(block),
                "max |k/k_ref - 1| (lowest " + std::to_string(lowest) + ")"};
        row.n = n;
        row.value = double(block);
        set_timing(row, t);
        row.error = eigenvalue_error(s, ref);
        row.error_floor = floor;
        row.is_default = block == SolverTuning{}.slice_block;
        if (row.is_default) count_default = s.size();
        row.extra = {{"modes", s.size()}, {"slices", s.slices}};
        slice_rows.push_back(row);
    }
    for (Row& row : slice_rows) {
        // Every slice size must find the same modes: a different count is a wrong answer.
        row.error2_name = "|modes - modes(default)|";
        row.error2 = std::abs(double(row.extra["modes"].get<std::size_t>()) - double(count_default));
        row.error2_floor = 0.5;
        rows.push_back(row);
    }
}

/// Dense against shift-invert (lowest 20) and slicing (a band of about 200 modes) at the
/// sizes of the crossover. Dense is skipped above \p dense_max_n: its cost grows as N³, so the
/// size where it is still affordable bounds the crossover rows (the report has no dense row there).
inline void crossover_user(std::vector<Row>& rows, const std::vector<std::size_t>& sizes, std::size_t dense_max_n,
                           int repeats) {
    const PairLaw linear{1.0, Sides::single};
    for (std::size_t n : sizes) {
        const Packing p = quenched(n, 7, 0.86);
        const Spectrum ref = lowest_modes(p, linear, 20, 1e-14);
        const double hi = ref.frequencies.back() * std::sqrt(10.0);
        for (SolverKind kind : {SolverKind::dense, SolverKind::shift_invert, SolverKind::slicing}) {
            if (kind == SolverKind::dense && n > dense_max_n) continue;
            SpectrumRequest r;
            r.solver = kind;
            if (kind == SolverKind::slicing) {
                r.which = SpectrumRequest::Which::range;
                r.omega_min = 0.5 * ref.frequencies.front();
                r.omega_max = hi;
            } else {
                r.which = SpectrumRequest::Which::lowest;
                r.count = 20;
            }
            Timing t;
            const Spectrum s = timed(repeats, t, [&] { return compute_spectrum(p, linear, r); });
            Row row{"solver_method_" + size_tag(n), to_string(kind), "max |k/k_ref - 1| (lowest 20)"};
            row.n = n;
            row.value = double(n);
            set_timing(row, t);
            row.error = eigenvalue_error(s, ref);
            row.error_floor = rounding_floor(ref);
            const bool auto_dense = s.n_dof <= 2000 || 20 * 4 >= s.n_dof;
            row.is_default = kind == (auto_dense ? SolverKind::dense : SolverKind::shift_invert);
            row.extra = {{"modes", s.size()}, {"rows", s.n_dof}};
            if (kind == SolverKind::slicing) row.extra["omega_max"] = hi;
            rows.push_back(row);
        }
    }
}

/// The spectrum MD at user sizes needs: dense up to 6000 rows, else the lowest \p lowest.
inline Spectrum md_spectrum(const Packing& p, const PairLaw& law, PerturbationKind kind, bool covariance,
                            std::size_t lowest) {
    VibrationSpectrumRequest rq;
    rq.kind = kind;
    rq.mode = 1;
    rq.covariance = covariance;
    rq.lowest = lowest;
    return vibration_spectrum(p, law, rq);
}

/// MD timestep, record length and covariance length at N = \p n.
inline void md_user(std::vector<Row>& rows, std::size_t n, const std::function<bool(const std::string&)>& want,
                    int repeats) {
    const PairLaw linear{1.0, Sides::single};
    const Packing p = quenched(n, 5, 0.86);
    const std::string tag = size_tag(n);
    if (want("md_timestep")) {
        const Spectrum s = md_spectrum(p, linear, PerturbationKind::mode, false, 1);
        // The error is what the timestep costs in energy: the bounded oscillation of K + V
        // relative to the kick (exact reference: E is conserved), and the drift.
        // No observer: the energy is sampled by every run, and a VACF buffer (2N components x
        // the window's samples) would be work and memory the knob does not measure. Above
        // 2000 disks one t1 holds ~3e4 steps of dt/60, so the run is 2 periods long.
        const double periods = n > 2000 ? 2 : 4;
        for (double f : {1.0 / 15, 1.0 / 30, 1.0 / 60, 1.0 / 120}) {
            MdOptions o;
            o.law = linear;
            o.dt_fraction = f;
            o.periods = periods;
            Timing t;
            const MdResult r = timed(repeats, t, [&] { return vibrate(p, s, PerturbationKind::mode, 1, 1e-16, o); });
            Row row{"md_timestep_" + tag, "dt = 2pi/omega_max / " + std::to_string(int(std::lround(1 / f))),
                    "energy fluctuation"};
            row.n = n;
            row.value = f;
            set_timing(row, t);
            row.error = r.energy.fluctuation;
            row.error2_name = "|drift|";
            row.error2 = std::abs(r.energy.drift);
            row.error2_floor = 1e-12;
            row.is_default = std::abs(f - MdOptions{}.dt_fraction) < 1e-12;
            row.extra = {{"steps", r.steps}, {"periods", o.periods}};
            rows.push_back(row);
        }
    }
    if (want("record_length")) {
        // All-modes kick at E/N = 1e-16 (harmonic): the converged D(ω^v) is the line spectrum
        // of the kicked modes (every mode below 6000 rows, else the lowest 128).
        const Spectrum s = md_spectrum(p, linear, PerturbationKind::all_modes, false, 128);
        struct Setting {
            double periods, segment, nyquist;
        };
        // The VACF buffer holds 2N′ components x the samples of one segment and is refused
        // above 1.2 GB: at the default Nyquist (4 omega_max) one t1 is ~4600 samples at
        // N = 1e4, so only segments up to ~1.6 t1 fit. A harmonic run has no content above
        // omega_max, and Nyquist = omega_max (nyquist_factor 1) is alias-free there and holds
        // segments 4x as long in the same memory.
        std::vector<Setting> settings = {{16, 4, 4}, {16, 16, 4}, {64, 16, 4}, {64, 64, 4}};
        if (n > 2000) settings = {{4, 1, 4}, {4, 4, 1}, {8, 4, 1}};
        for (const Setting& st : settings) {
            MdOptions o;
            o.law = linear;
            o.periods = st.periods;
            o.segment_periods = st.segment;
            o.nyquist_factor = st.nyquist;
            o.observe.vacf = true;
            Timing t;
            const MdResult r =
                timed(repeats, t, [&] { return vibrate(p, s, PerturbationKind::all_modes, 0, 1e-16, o); });
            std::string name = "periods " + std::to_string(int(st.periods)) + ", segment " + format_number(st.segment);
            if (st.nyquist != MdOptions{}.nyquist_factor)
                name += ", Nyquist " + format_number(st.nyquist) + " omega_max";
            Row row{"record_length_" + tag, name, "W1(D_v, D_d) / omega_1"};
            row.n = n;
            row.value = st.periods;
            set_timing(row, t);
            row.error = wasserstein_to_lines(r.vacf_omega, r.vacf_density, s.frequencies) / s.frequencies.front();
            row.is_default = st.periods == MdOptions{}.periods && st.segment == MdOptions{}.segment_periods
                             && st.nyquist == MdOptions{}.nyquist_factor;
            row.extra = {{"segments", r.vacf_segments},
                         {"modes_kicked", s.size()},
                         {"resolution_over_omega_1", r.vacf_resolution / s.frequencies.front()}};
            rows.push_back(row);
        }
    }
    if (want("covariance_length")) {
        // The covariance projected on the lowest 64 modes (what runs above 6000 rows); at
        // N = 1e3 every mode is dense, and the error is taken over the same lowest 64.
        const Spectrum s = md_spectrum(p, linear, PerturbationKind::all_modes, true, 64);
        // Above 2000 disks a t1 costs ~3e4 steps of 2N: windows of 4-16 t1 keep the group
        // within a quarter hour on two cores.
        std::vector<double> lengths = {16, 64, 256};
        if (n > 2000) lengths = {4, 8, 16};
        for (double periods : lengths) {
            MdOptions o;
            o.law = linear;
            o.periods = periods;
            o.observe.covariance = true;
            Timing t;
            const MdResult r =
                timed(repeats, t, [&] { return vibrate(p, s, PerturbationKind::all_modes, 0, 1e-16, o); });
            std::vector<double> rel;
            for (std::size_t k = 0; k < std::min<std::size_t>({64, s.size(), r.covariance_frequencies.size()}); ++k)
                if (std::isfinite(r.covariance_frequencies[k]))
                    rel.push_back(std::abs(r.covariance_frequencies[k] / s.frequencies[k] - 1.0));
            std::sort(rel.begin(), rel.end());
            Row row{"covariance_length_" + tag, "periods " + std::to_string(int(periods)),
                    "median |omega_c/omega_d - 1| (lowest 64)"};
            row.n = n;
            row.value = periods;
            set_timing(row, t);
            row.error = rel.empty() ? 1.0 : rel[rel.size() / 2];
            row.is_default = periods == MdOptions{}.periods;
            row.extra = {{"max_relative", rel.empty() ? 1.0 : rel.back()}, {"modes_compared", rel.size()}};
            rows.push_back(row);
        }
    }
}

/// KPM and SLQ (moments, probes) on \p p, where no dense spectrum is affordable: the error is
/// that of the low-frequency count a user reads off D(ω), the weight below ω_cut, against the
/// exact count there. ω_cut lies halfway between modes K and K + 1 of a lowest-(K + 1)
/// shift-invert solve (inertia-certified), so exactly K non-trivial modes lie below it; the
/// first error takes K = 400, the second K = 100. From 5e5 disks the reference is the lowest
/// 101 (K = 100 and 20: the lowest 401 of 1e6 disks need ~10 GB) and the settings stop at 1024
/// moments × 16 probes or 256 × 64, so that the group stays within half an hour on two cores.
inline void dos_matvec_user(std::vector<Row>& rows, const Packing& p, int repeats) {
    const PairLaw linear{1.0, Sides::single};
    const std::size_t n = p.size();
    const bool huge = n >= 500000;
    const std::size_t count_high = huge ? 100 : 400, count_low = huge ? 20 : 100;
    const Spectrum ref = lowest_modes(p, linear, count_high + 1, 1e-10);
    JAMVIB_VERIFY(ref.size() == count_high + 1,
                  "accuracy: dos_matvec reference has " + std::to_string(ref.size()) + " modes");
    auto cut = [&](std::size_t k) { return 0.5 * (ref.frequencies[k - 1] + ref.frequencies[k]); };
    const double cut_high = cut(count_high), cut_low = cut(count_low);
    struct Setting {
        std::size_t moments, probes;
    };
    std::vector<Setting> settings = {{256, 16}, {1024, 16}, {4096, 16}, {256, 64}, {1024, 64}};
    if (huge) settings = {{256, 16}, {1024, 16}, {256, 64}};
    for (const Setting& st : settings)
        for (const StochasticDosMethod method : {StochasticDosMethod::kpm, StochasticDosMethod::slq}) {
            // SLQ's quadrature diagonalizes a tridiagonal of moments/2 per probe, (moments/2)³
            // work that dominates its matrix-vector products beyond ~1000 moments.
            if (method == StochasticDosMethod::slq && st.moments > 1024) continue;
            KpmOptions o;
            o.method = method;
            o.moments = st.moments;
            o.probes = st.probes;
            Timing t;
            const KpmMoments k = timed(repeats, t, [&] { return stochastic_dos(p, linear, o); });
            // The count below a cut: D'·∫₀^cut D dω (kpm_density integrates each bin exactly).
            const KpmDensity d = kpm_density({&k}, {0.0, cut_low, cut_high});
            const double dim = double(k.dimension);
            const double below_low = d.density[0] * cut_low * dim;
            const double below_high = below_low + d.density[1] * (cut_high - cut_low) * dim;
            char name[64];
            std::snprintf(name, sizeof name, "%zu moments, %zu probes", st.moments, st.probes);
            Row row{"dos_matvec_" + size_tag(n), to_string(method) + ", " + name,
                    "|N(omega < omega_cut) / " + std::to_string(count_high) + " - 1|"};
            row.n = n;
            row.value = double(st.moments);
            set_timing(row, t);
            row.error = std::abs(below_high / double(count_high) - 1.0);
            row.error2_name = "|N(omega < omega_cut) / " + std::to_string(count_low) + " - 1|";
            row.error2 = std::abs(below_low / double(count_low) - 1.0);
            // A count is resolved to a fraction of one mode at best.
            row.error_floor = 0.5 / double(count_high);
            row.error2_floor = 0.5 / double(count_low);
            row.is_default =
                method == KpmOptions{}.method && st.moments == KpmOptions{}.moments && st.probes == KpmOptions{}.probes;
            row.extra = {{"omega_cut", cut_high},
                         {"omega_cut_low", cut_low},
                         {"resolution_over_omega_cut", d.resolution / cut_high},
                         {"count", below_high},
                         {"count_low", below_low},
                         {"matvecs", k.matvecs},
                         {"reference_seconds", ref.seconds}};
            rows.push_back(row);
        }
}

/// Minimizer tolerance, Newton polish and extended precision at N = \p n, from the same
/// start (an extended-precision minimum perturbed by 1e-6); the error is that of ω₁ against
/// the extended-precision minimum, the second that of force balance (double-double).
inline void minimizer_user(std::vector<Row>& rows, std::size_t n, int repeats) {
    const PairLaw linear{1.0, Sides::single};
    Packing ref = quenched(n, 3, 0.86);
    refine_extended(ref, linear);
    const Spectrum sref = lowest_modes(ref, linear, 1, 1e-14);
    const double w1_ref = sref.frequencies.front();
    const double p_ref = summarize(ref, linear).pressure;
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
    const std::vector<Setting> settings = {{"FIRE only, tol 1e-4", 1e-4, false, false},
                                           {"FIRE only, tol 1e-7", 1e-7, false, false},
                                           {"Newton, tol 1e-10", 1e-10, true, false},
                                           {"Newton, tol 1e-13 (default)", 1e-13, true, false},
                                           {"Newton + extended precision", 1e-13, true, true}};
    for (const Setting& st : settings) {
        Timing t;
        const Packing q = timed(repeats, t, [&] {
            Packing r = start;
            MinimizeOptions o;
            o.relative_force_tolerance = st.tol;
            o.use_newton = st.newton;
            minimize(r, linear, o);
            if (st.extended) refine_extended(r, linear);
            return r;
        });
        const Spectrum s = lowest_modes(q, linear, 1, 1e-14);
        Row row{"minimizer_" + size_tag(n), st.name, "|omega_1/omega_1_ref - 1|"};
        row.n = n;
        row.value = st.tol;
        set_timing(row, t);
        row.error = s.size() ? std::abs(s.frequencies.front() / w1_ref - 1.0) : 1.0;
        row.error_floor = rounding_floor(sref);
        row.error2_name = "max |sum F| / <|F|> (double-double)";
        row.error2 = extended_residual(q, linear).relative;
        row.error2_floor = 1e-15;
        row.is_default = st.newton && !st.extended && st.tol == MinimizeOptions{}.relative_force_tolerance;
        row.extra = {{"pressure_error_relative", std::abs(summarize(q, linear).pressure / p_ref - 1.0)},
                     {"zero_modes_unexpected", s.n_zero_unexpected}};
        rows.push_back(row);
    }
}

/// The jamming protocol's Δφ tolerance at N = \p n, Δφ = \p delta_phi, seed \p seed: the error
/// of the pressure and ω₁ against the protocol at a tolerance 10× tighter than the tightest row.
inline void jamming_user(std::vector<Row>& rows, std::size_t n, double delta_phi, std::uint64_t seed) {
    const PairLaw linear{1.0, Sides::single};
    auto pack = [&](double tol) {
        JammingOptions o;
        o.n = n;
        o.delta_phi = delta_phi;
        o.seed = seed;
        o.delta_phi_tolerance = tol;
        return make_jammed_packing(o);
    };
    // From JammingOptions::large_n on a pack costs minutes on two cores: two rows there.
    const std::vector<double> tolerances =
        n >= JammingOptions{}.large_n ? std::vector<double>{1e-2, 1e-3} : std::vector<double>{1e-2, 1e-3, 1e-4};
    const double ref_tolerance = tolerances.back() / 10;
    const Packing ref = pack(ref_tolerance);
    const PackingSummary ref_summary = summarize(ref, linear);
    const double p_ref = ref_summary.pressure;
    const double w1_ref = lowest_modes(ref, linear, 1, 1e-14).frequencies.front();
    for (double tol : tolerances) {
        Timing t;
        const Packing q = timed(1, t, [&] { return pack(tol); });
        const PackingSummary s = summarize(q, linear);
        char name[64];
        std::snprintf(name, sizeof name, "delta_phi tolerance %.0e", tol);
        Row row{"jamming_tolerance_" + size_tag(n), name, "|P/P_ref - 1|"};
        row.n = n;
        row.value = tol;
        set_timing(row, t);
        row.error = std::abs(s.pressure / p_ref - 1.0);
        row.error2_name = "|omega_1/omega_1_ref - 1|";
        row.error2 = std::abs(lowest_modes(q, linear, 1, 1e-14).frequencies.front() / w1_ref - 1.0);
        row.is_default = tol == JammingOptions{}.delta_phi_tolerance;
        row.extra = {{"delta_phi", s.delta_phi},
                     {"delta_phi_error_relative", std::abs(s.delta_phi / delta_phi - 1.0)},
                     {"reference_tolerance", ref_tolerance},
                     {"reference_delta_phi_error_relative", std::abs(ref_summary.delta_phi / delta_phi - 1.0)},
                     {"seed", seed}};
        rows.push_back(row);
    }
}

/// E_c of a sweep (mode 12 of a jammed N = 32 packing, Δφ = 1e-4, the paper's Fig. 3) against
/// the bisection tolerance and the timestep; the reference bisects to 1e-4 at dt/4.
inline void critical_energy_knob(std::vector<Row>& rows) {
    const PairLaw linear{1.0, Sides::single};
    const Packing p = jammed(32, 1e-4, 1.0);
    SpectrumRequest rq;
    rq.vectors = true;
    const Spectrum sp = compute_spectrum(p, linear, rq);
    auto sweep = [&](double dt_fraction, double tol) {
        SweepOptions so;
        so.perturbation.kind = PerturbationKind::mode;
        so.perturbation.mode = std::min<std::size_t>(12, sp.size());
        so.md.law = linear;
        so.md.dt_fraction = dt_fraction;
        so.md.periods = 32;
        so.energy_min = 1e-16;
        so.energy_max = 1e-5;
        so.count = 16;
        so.bisection_tolerance = tol;
        so.distribute = false;
        return run_sweep(p, sp, so);
    };
    const double ec_ref = sweep(1.0 / 240, 1e-4).E_c;
    struct Setting {
        double dt_fraction, tol;
    };
    std::vector<Setting> settings = {
        {1.0 / 30, 0.03}, {1.0 / 30, 0.01}, {1.0 / 60, 0.01}, {1.0 / 60, 0.001}, {1.0 / 120, 0.001}};
    for (const Setting& st : settings) {
        Timing t;
        const SweepResult r = timed(2, t, [&] { return sweep(st.dt_fraction, st.tol); });
        char name[80];
        std::snprintf(name, sizeof name, "bisection %g, dt = 2pi/omega_max / %d", st.tol,
                      int(std::lround(1 / st.dt_fraction)));
        Row row{"critical_energy", name, "|E_c/E_c_ref - 1|"};
        row.n = p.size();
        row.value = st.tol;
        set_timing(row, t);
        row.error = std::abs(r.E_c / ec_ref - 1.0);
        row.error_floor = 1e-5;  // the reference's own bracket (1e-4 wide, midpoint)
        row.is_default =
            st.tol == SweepOptions{}.bisection_tolerance && std::abs(st.dt_fraction - MdOptions{}.dt_fraction) < 1e-12;
        row.extra = {{"E_c", r.E_c}, {"E_c_reference", ec_ref}, {"bisection_runs", r.bisection_runs}};
        rows.push_back(row);
    }
}

// --- Hard cases -----------------------------------------------------------------------

/// Δφ = \p delta_phi at N = \p n: the jamming protocol with the default minimizer, and
/// with extended precision after it. The error is force balance in double-double (what
/// fails first near onset), the second that of ω₁ against the extended-precision packing.
inline void hard_delta_phi(std::vector<Row>& rows, std::size_t n, double delta_phi, int repeats) {
    const PairLaw linear{1.0, Sides::single};
    char knob[48];
    std::snprintf(knob, sizeof knob, "hard_delta_phi%.0e", delta_phi);
    SpectrumRequest dense;
    dense.solver = SolverKind::dense;
    std::vector<Row> out;
    std::vector<Packing> results;
    for (int extended = 0; extended < 2; ++extended) {
        Timing t;
        results.push_back(timed(repeats, t, [&] {
            Packing r = jammed(n, delta_phi, 1.0);
            if (extended) refine_extended(r, linear);
            return r;
        }));
        Row row{knob, extended ? "protocol + extended precision" : "protocol, Newton tol 1e-13 (default)",
                "max |sum F| / <|F|> (double-double)"};
        row.n = n;
        row.value = delta_phi;
        set_timing(row, t);
        row.error = extended_residual(results.back(), linear).relative;
        row.error_floor = 1e-15;
        row.is_default = extended == 0;
        out.push_back(row);
    }
    const double w1_ref = compute_spectrum(results.back(), linear, dense).frequencies.front();
    for (std::size_t i = 0; i < out.size(); ++i) {
        out[i].error2_name = "|omega_1/omega_1_ref - 1|";
        out[i].error2 = std::abs(compute_spectrum(results[i], linear, dense).frequencies.front() / w1_ref - 1.0);
        out[i].error2_floor = 1e-13;
        rows.push_back(out[i]);
    }
}

/// E/N = 1e-16 against 1e-12 (both harmonic): the mode-1 line's position from the peak
/// finder against ω₁, and the energy fluctuation, at two timesteps.
inline void hard_energy(std::vector<Row>& rows, int repeats) {
    const PairLaw linear{1.0, Sides::single};
    const Packing p = jammed(32, 1e-5, 1.0);
    const Spectrum s = vibration_spectrum(p, linear);
    for (double e : {1e-12, 1e-16, 1e-20})
        for (double f : {1.0 / 60, 1.0 / 240}) {
            MdOptions o;
            o.law = linear;
            o.dt_fraction = f;
            o.periods = 64;
            o.observe.vacf = true;
            Timing t;
            const MdResult r = timed(repeats, t, [&] { return vibrate(p, s, PerturbationKind::mode, 1, e, o); });
            double best = 1.0;
            for (const Peak& q : find_peaks(r.vacf_omega, r.vacf_density))
                best = std::min(best, std::abs(q.frequency / s.frequencies.front() - 1.0));
            char name[64];
            std::snprintf(name, sizeof name, "E/N %.0e, dt = 2pi/omega_max / %d", e, int(std::lround(1 / f)));
            char knob[40];
            std::snprintf(knob, sizeof knob, "hard_energy%.0e", e);
            Row row{knob, name, "energy fluctuation"};
            row.n = 32;
            row.value = f;
            set_timing(row, t);
            row.error = r.energy.fluctuation;
            row.error2_name = "|omega_peak/omega_1 - 1|";
            row.error2 = best;
            row.is_default = std::abs(f - MdOptions{}.dt_fraction) < 1e-12;
            row.extra = {{"drift", r.energy.drift}, {"resolution_relative", r.vacf_resolution / s.frequencies.front()}};
            rows.push_back(row);
        }
}

/// A triangular crystal of \p side × \p side disks of diameter 1, compressed so that the
/// nearest neighbours overlap by \p overlap: a spectrum of exact degeneracies (the lattice's
/// symmetry folds equal |q| together).
inline Packing triangular_crystal(std::size_t side, double overlap) {
    Packing p;
    const double a = 1.0 - overlap;
    p.box.edges = {a * double(side), a * std::sqrt(3.0) / 2 * double(side)};
    for (std::size_t r = 0; r < side; ++r)
        for (std::size_t c = 0; c < side; ++c) {
            p.position.push_back(a * (double(c) + 0.5 * double(r % 2)));
            p.position.push_back(a * std::sqrt(3.0) / 2 * double(r));
            p.diameter.push_back(1.0);
        }
    p.parameters.diameter_ratio = 1.0;
    p.validate("triangular crystal");
    refresh_network(p);
    return p;
}

/// Degenerate spectrum: shift-invert's lowest 40 against dense LAPACK on a triangular
/// crystal; the second error counts dense eigenvalues (with multiplicity) that the
/// iterative solver missed, which a tolerance alone does not reveal.
inline void hard_degenerate(std::vector<Row>& rows, int repeats) {
    const PairLaw linear{1.0, Sides::single};
    const std::size_t side = 16;  // even: the periodic box closes the lattice
    const Packing p = triangular_crystal(side, 1e-3);
    SpectrumRequest dense;
    dense.solver = SolverKind::dense;
    const Spectrum ref = compute_spectrum(p, linear, dense);
    const std::size_t k = 40;
    for (double tol : {1e-4, 1e-8, 1e-12}) {
        Timing t;
        const Spectrum s = timed(repeats, t, [&] { return lowest_modes(p, linear, k, tol); });
        std::size_t missed = 0;
        for (std::size_t i = 0; i < std::min(k, ref.size()); ++i)
            missed += i >= s.size() || std::abs(s.eigenvalues[i] / ref.eigenvalues[i] - 1.0) > 1e-6;
        char name[48];
        std::snprintf(name, sizeof name, "lowest %zu, tol %.0e", k, tol);
        Row row{"hard_degenerate_crystal", name, "max |k/k_dense - 1|"};
        row.n = p.size();
        row.value = tol;
        set_timing(row, t);
        row.error = eigenvalue_error(s, ref, k);
        row.error_floor = 1e-14;
        row.error2_name = "eigenvalues missed (of " + std::to_string(k) + ")";
        row.error2 = double(missed);
        row.error2_floor = 0.5;
        row.is_default = tol == SpectrumRequest{}.tolerance;
        // Multiplicities among the lowest k (dense): what makes the case hard.
        std::size_t largest = 1, run = 1;
        for (std::size_t i = 1; i < std::min(k, ref.size()); ++i) {
            run = std::abs(ref.eigenvalues[i] / ref.eigenvalues[i - 1] - 1.0) < 1e-9 ? run + 1 : 1;
            largest = std::max(largest, run);
        }
        row.extra = {{"largest_multiplicity", largest}, {"dense_seconds", ref.seconds}};
        rows.push_back(row);
    }
}

}  // namespace jamvib::bench::accuracy
