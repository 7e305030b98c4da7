// One vibration run: perturb the MS packing, integrate at constant energy, observe.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>

#include "core/random_stream.hpp"
#include "jamvib/error.hpp"
#include "jamvib/md.hpp"

namespace jamvib {

std::string to_string(PerturbationKind kind) {
    switch (kind) {
        case PerturbationKind::mode:
            return "mode";
        case PerturbationKind::all_modes:
            return "all-modes";
        case PerturbationKind::random:
            return "random";
    }
    return "?";
}

namespace {

bool is_flag(const std::vector<std::int8_t>& a, std::size_t i, std::size_t n) { return a.size() == n && a[i]; }

}  // namespace

std::vector<double> perturbation_velocities(const Packing& packing, const Spectrum& spectrum,
                                            const Perturbation& pert) {
    const std::size_t n = packing.size();
    JAMVIB_VERIFY(std::isfinite(pert.energy_per_particle) && pert.energy_per_particle > 0,
                  "perturbation: --energy must be a positive energy per particle, got "
                      + format_number(pert.energy_per_particle));
    // E/N per mobile disk: fixed disks (walls, the three-disk model's frame) carry no energy.
    const double energy = double(packing.mobile_count()) * pert.energy_per_particle;
    const double delta = std::sqrt(2.0 * energy);  // δ(E) = √(2E/m) for unit-norm mass-weighted e
    std::vector<double> e(2 * n, 0.0);             // mass-weighted direction, unit norm
    if (pert.kind == PerturbationKind::mode || pert.kind == PerturbationKind::all_modes) {
        JAMVIB_VERIFY(spectrum.n == n && spectrum.eigenvectors.size() == spectrum.size() * 2 * n && spectrum.size() > 0,
                      "perturbation: the spectrum has no eigenvectors for this packing");
    }
    if (pert.kind == PerturbationKind::mode) {
        JAMVIB_VERIFY(pert.mode >= 1 && pert.mode <= spectrum.size(),
                      "perturbation: --mode " + std::to_string(pert.mode) + " is outside 1.."
                          + std::to_string(spectrum.size()) + " (1 = lowest non-trivial mode)");
        const double* vec = spectrum.vector(pert.mode - 1);
        std::copy(vec, vec + 2 * n, e.begin());
    } else if (pert.kind == PerturbationKind::all_modes) {
        // ê_all = (1/√K) Σ_k ê_k over all K = 2N′ − 2 non-trivial modes (paper Sec. II).
        const double w = 1.0 / std::sqrt(double(spectrum.size()));
        for (std::size_t k = 0; k < spectrum.size(); ++k) {
            const double* vec = spectrum.vector(k);
            for (std::size_t d = 0; d < 2 * n; ++d) e[d] += w * vec[d];
        }
    } else {
        for (std::size_t i = 0; i < n; ++i) {
            if (is_flag(packing.fixed, i, n) || is_flag(packing.rattler, i, n)) continue;
            detail::SplitMix64 g{pert.seed * 0xD1B54A32D192ED03ull ^ (std::uint64_t(i) + 1) * 0x8CB92BA72F3D8DD7ull};
            const double r = std::sqrt(-2.0 * std::log(g.uniform())), a = 2.0 * std::numbers::pi * g.uniform();
            const double sm = std::sqrt(packing.mass.size() == n ? packing.mass[i] : 1.0);
            e[2 * i] = r * std::cos(a) * sm;  // mass-weighted component √m v
            e[2 * i + 1] = r * std::sin(a) * sm;
        }
        // Zero total momentum Σ m v = Σ √m (√m v): project out the translation directions √m.
        bool any_fixed = false;
        for (std::size_t i = 0; i < n; ++i) any_fixed = any_fixed || is_flag(packing.fixed, i, n);
        if (packing.box.periodic && !any_fixed) {
            for (int c = 0; c < 2; ++c) {
                double dot = 0, norm = 0;
                for (std::size_t i = 0; i < n; ++i) {
                    if (is_flag(packing.rattler, i, n)) continue;
                    const double sm = std::sqrt(packing.mass.size() == n ? packing.mass[i] : 1.0);
                    dot += sm * e[2 * i + c];
                    norm += sm * sm;
                }
                for (std::size_t i = 0; i < n; ++i) {
                    if (is_flag(packing.rattler, i, n)) continue;
                    const double sm = std::sqrt(packing.mass.size() == n ? packing.mass[i] : 1.0);
                    e[2 * i + c] -= dot / norm * sm;
                }
            }
        }
    }
    double norm = 0;
    for (double x : e) norm += x * x;
    JAMVIB_VERIFY(norm > 0, "perturbation: the packing has no mobile non-rattler disk to perturb");
    norm = std::sqrt(norm);
    std::vector<double> v(2 * n, 0.0);
    for (std::size_t i = 0; i < n; ++i) {
        if (is_flag(packing.fixed, i, n)) continue;
        const double sm = std::sqrt(packing.mass.size() == n ? packing.mass[i] : 1.0);
        for (int c = 0; c < 2; ++c) v[2 * i + c] = delta * e[2 * i + c] / (norm * sm);
    }
    return v;
}

Spectrum vibration_spectrum(const Packing& packing, const PairLaw& law) {
    SpectrumRequest request;
    request.vectors = true;
    request.solver = SolverKind::dense;
    return dense_spectrum(packing, law, request);
}

Spectrum vibration_spectrum(const Packing& packing, const PairLaw& law, const VibrationSpectrumRequest& rq) {
    std::size_t rows = 0;
    for (std::size_t i = 0; i < packing.size(); ++i) rows += packing.is_mobile_nonrattler(i) ? 2 : 0;
    if (rows <= rq.dense_rows) return vibration_spectrum(packing, law);
    std::size_t lowest = rq.lowest;
    if (lowest == 0) {
        switch (rq.kind) {
            case PerturbationKind::mode:
                lowest = rq.covariance ? std::max<std::size_t>(rq.mode, 64) : rq.mode;
                break;
            case PerturbationKind::all_modes:
                lowest = 128;
                break;
            case PerturbationKind::random:
                lowest = rq.covariance ? 128 : 1;
                break;
        }
    }
    JAMVIB_VERIFY(rq.kind != PerturbationKind::mode || rq.mode <= lowest,
                  "vibrate: mode " + std::to_string(rq.mode) + " lies above the lowest " + std::to_string(lowest)
                      + " modes asked for");
    SpectrumRequest request;
    request.which = SpectrumRequest::Which::lowest;
    request.count = std::min(lowest, rows > 2 ? rows - 2 : rows);
    request.vectors = rq.kind != PerturbationKind::random || rq.covariance;
    request.solver = SolverKind::shift_invert;
    request.distributed = false;  // one trajectory is the calling rank's
    return compute_spectrum(packing, law, request);
}

double spectral_weight(const std::vector<double>& omega, const std::vector<double>& density, double center,
                       double halfwidth) {
    double in = 0, total = 0;
    for (std::size_t k = 0; k < omega.size() && k < density.size(); ++k) {
        total += density[k];
        if (std::abs(omega[k] - center) <= halfwidth) in += density[k];
    }
    return total > 0 ? in / total : 0.0;
}

MdResult run_vibration(const Packing& packing, const Spectrum& spectrum, const Perturbation& pert, const MdOptions& o) {
    const auto t_start = std::chrono::steady_clock::now();
    const std::size_t n = packing.size();
    JAMVIB_VERIFY(spectrum.size() > 0 && spectrum.n == n, "vibrate: the packing has no non-trivial modes");
    JAMVIB_VERIFY(o.dt_fraction > 0 && o.dt_fraction <= 0.5,
                  "vibrate: --dt-fraction must be in (0, 0.5], got " + format_number(o.dt_fraction));
    JAMVIB_VERIFY(o.periods > 0 || o.steps > 0, "vibrate: --periods must be positive");
    JAMVIB_VERIFY(o.segment_periods > 0 && o.nyquist_factor >= 1, "vibrate: bad VACF segment or Nyquist factor");
    MdResult res;
    res.perturbation = pert;
    res.law = o.law;
    res.mobile_disks = packing.mobile_count();
    res.observed = o.observe;
    res.omega_1 = spectrum.frequencies.front();
    res.spectrum_complete = spectrum.complete();
    res.spectrum_modes = spectrum.size();
    // Only the lowest modes computed: ω_max from the solver's Lanczos estimate of k_max.
    JAMVIB_VERIFY(
        res.spectrum_complete || spectrum.k_max > 0,
        "vibrate: the spectrum holds only the lowest modes and no estimate of k_max (needed for the time step)");
    res.omega_max = res.spectrum_complete ? spectrum.frequencies.back() : std::sqrt(spectrum.k_max);
    // A partial spectrum's covariance is the displacements' projected on its vectors.
    const bool projected = o.observe.covariance && !res.spectrum_complete;
    JAMVIB_VERIFY(!projected || spectrum.eigenvectors.size() == spectrum.size() * 2 * n,
                  "vibrate: the covariance on a partial spectrum needs its eigenvectors");
    JAMVIB_VERIFY(res.omega_1 > 0 && std::isfinite(res.omega_max),
                  "vibrate: the lowest mode frequency is " + format_number(res.omega_1)
                      + " (unstable or zero mode left); the packing is not mechanically stable under this law");
    res.t1 = 2.0 * std::numbers::pi / res.omega_1;
    const double dt = o.timestep > 0 ? o.timestep : o.dt_fraction * 2.0 * std::numbers::pi / res.omega_max;
    res.timestep = dt;
    const std::size_t stride =
        std::max<std::size_t>(1, std::size_t(std::floor(std::numbers::pi / (o.nyquist_factor * res.omega_max * dt))));
    res.sample_interval_steps = stride;
    // Round the run to whole sample intervals.
    std::size_t total = o.steps > 0 ? o.steps : std::size_t(std::ceil((1.0 + o.periods) * res.t1 / dt));
    total = std::max<std::size_t>(stride, (total + stride - 1) / stride * stride);
    std::size_t observe_from = std::size_t(std::ceil(res.t1 / dt));
    observe_from = std::min(observe_from, total / 2) / stride * stride;
    res.steps = total;
    res.observed_from_step = observe_from;

    JAMVIB_VERIFY(o.trajectory_every == 0 || o.trajectory, "vibrate: a trajectory interval of "
                                                               + std::to_string(o.trajectory_every)
                                                               + " steps was given without a trajectory writer");
    NveIntegrator md(packing, o.law, dt, o.skin, false, o.threads);
    md.reset(perturbation_velocities(packing, spectrum, pert));

    // Trajectory frames (MdOptions::trajectory): one O(N) buffer, handed over and reused.
    std::vector<double> frame_position;
    auto emit_frame = [&] {
        const auto& u = md.displacement();
        frame_position.resize(u.size());
        for (std::size_t d = 0; d < u.size(); ++d) frame_position[d] = packing.position[d] + u[d];
        o.trajectory(TrajectoryFrame{md.steps_done(), md.time(), frame_position, md.velocity()});
    };
    if (o.trajectory_every > 0) emit_frame();
    // Advances `steps`, stopping at each trajectory frame on the way.
    auto advance = [&](std::size_t steps) {
        if (o.trajectory_every == 0) {
            md.advance(steps);
            return;
        }
        const std::size_t end = md.steps_done() + steps, every = o.trajectory_every;
        while (md.steps_done() < end) {
            const std::size_t next = std::min(end, (md.steps_done() / every + 1) * every);
            md.advance(next - md.steps_done());
            if (md.steps_done() % every == 0 || md.steps_done() == total) emit_frame();
        }
    };

    // Observation degrees of freedom: mobile non-rattlers (the harmonic problem's DOFs).
    std::vector<std::size_t> dof;
    std::vector<double> sqrt_mass;
    bool any_fixed = false;
    for (std::size_t i = 0; i < n; ++i) {
        any_fixed = any_fixed || packing.is_fixed(i);
        if (!packing.is_mobile_nonrattler(i)) continue;
        const double sm = std::sqrt(packing.mass.size() == n ? packing.mass[i] : 1.0);
        for (int c = 0; c < 2; ++c) {
            dof.push_back(2 * i + std::size_t(c));
            sqrt_mass.push_back(sm);
        }
    }
    const std::size_t window_samples = (total - observe_from) / stride;
    std::optional<VacfAccumulator> vacf;
    std::optional<CovarianceAccumulator> cov;
    if (o.observe.vacf) {
        const std::size_t seg =
            std::min(window_samples, std::size_t(std::llround(o.segment_periods * res.t1 / (double(stride) * dt))));
        JAMVIB_VERIFY(seg >= 8, "vibrate: the observation window holds only " + std::to_string(window_samples)
                                    + " samples; run longer (--periods/--steps)");
        vacf.emplace(dof.size(), seg, double(stride) * dt, o.threads);
    }
    if (o.observe.covariance) cov.emplace(projected ? spectrum.size() : dof.size());
    std::vector<double> sample(dof.size()), modal(projected ? spectrum.size() : 0);
    // The projection costs 2N′ per mode and sample: sample it only as often as the highest
    // projected mode needs (4 samples per period of 2 ω_K, the fastest product of two modes),
    // not at the VACF's rate set by ω_max.
    const std::size_t cov_every =
        projected ? std::max<std::size_t>(
            1, std::size_t(std::floor(std::numbers::pi / (4.0 * spectrum.frequencies.back() * double(stride) * dt))))
                  : 1;

    const double e_ref = double(packing.mobile_count()) * pert.energy_per_particle;
    res.energy.reference = e_ref;
    const std::size_t chunks = total / stride;
    const std::size_t energy_every = std::max<std::size_t>(1, chunks / 4000);
    // Streaming least squares of E(t): sums of t, E, t², tE.
    double st = 0, se = 0, stt = 0, ste = 0, e0 = 0, es0 = 0, max_dev = 0, sp = 0, stp = 0;
    std::size_t ne = 0;
    double k_sum = 0, k_count_weight = 0;
    std::size_t k_count = 0;
    double nc_sum = 0, miss_sum = 0;
    std::size_t nc_count = 0;
    res.contacts_initial = md.reference_contacts();
    res.contacts_min_reference = res.contacts_initial;
    auto sample_energy = [&]() {
        const double plain = md.kinetic_energy() + md.excess_potential_energy();
        // Shadow Hamiltonian of kick-drift-kick Verlet to O(dt²) (Hairer, Lubich & Wanner,
        // Geometric Numerical Integration, IX.3): H + dt²/24 V''(v,v) − dt²/12 ∇Vᵀ M⁻¹ ∇V.
        double e = plain + dt * dt / 24.0 * md.hessian_velocity_form() - dt * dt / 12.0 * md.force_norm2();
        const double t = md.time();
        if (ne == 0) {
            e0 = plain;
            es0 = e;
        }
        max_dev = std::max(max_dev, std::abs(plain - e0));
        e -= es0;  // regress the change, so the sums do not cancel
        st += t;
        se += e;
        stt += t * t;
        ste += t * e;
        sp += plain - e0;
        stp += t * (plain - e0);
        ++ne;
    };
    sample_energy();
    std::size_t next_progress = 0;
    for (std::size_t c = 0; c < chunks; ++c) {
        advance(stride);
        const bool observing = (c + 1) * stride > observe_from;
        if ((c + 1) % energy_every == 0 || c + 1 == chunks) sample_energy();
        if (o.observe.contacts) {
            const auto cc = md.count_contacts();
            res.contacts_min_reference = std::min(res.contacts_min_reference, cc.of_reference);
            if (observing) {
                nc_sum += double(cc.total);
                miss_sum += double(res.contacts_initial - cc.of_reference);
                ++nc_count;
            }
        }
        if (!observing) continue;
        if (vacf) {
            const auto& v = md.velocity();
            for (std::size_t d = 0; d < dof.size(); ++d) sample[d] = v[dof[d]];
            vacf->add(sample.data());
        }
        // Hann weight over the observation window for the time averages of C and K.
        const double phase =
            (double((c + 1) * stride - observe_from) - 0.5 * double(stride)) / double(total - observe_from);
        const double weight = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * phase);
        if (cov && !projected) {
            const auto& u = md.displacement();
            for (std::size_t d = 0; d < dof.size(); ++d) sample[d] = sqrt_mass[d] * u[dof[d]];
            cov->add(sample.data(), weight);
        }
        if (cov && projected && (c + 1) % cov_every == 0) {
            // q_k = e_kᵀ √m u: the normal coordinates of the computed modes.
            const auto& u = md.displacement();
            for (std::size_t k = 0; k < modal.size(); ++k) {
                const double* e = spectrum.vector(k);
                double q = 0;
                for (std::size_t d = 0; d < dof.size(); ++d) q += e[dof[d]] * sqrt_mass[d] * u[dof[d]];
                modal[k] = q;
            }
            cov->add(modal.data(), weight);
        }
        if (cov || (c + 1) % energy_every == 0) {
            k_sum += weight * md.kinetic_energy();
            k_count_weight += weight;
            ++k_count;
        }
        if (o.progress && c >= next_progress) {
            o.progress(double(c) / double(chunks));
            next_progress = c + std::max<std::size_t>(1, chunks / 100);
        }
    }
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
    res.seconds = seconds;
    res.ns_per_particle_step = 1e9 * seconds / (double(n) * double(total));
    res.rebuilds = md.rebuild_count();
    res.pairs = md.pair_count();

    const double duration = md.time();
    const double denom = double(ne) * stt - st * st;
    const double slope = denom > 0 ? (double(ne) * ste - st * se) / denom : 0.0;
    res.energy.drift = slope * duration / e_ref;
    const double plain_slope = denom > 0 ? (double(ne) * stp - st * sp) / denom : 0.0;
    res.energy.plain_drift = plain_slope * duration / e_ref;
    res.energy.fluctuation = max_dev / e_ref;
    res.energy.samples = ne;
    res.energy.mean_kinetic = k_count && k_count_weight > 0 ? k_sum / k_count_weight : 0.0;
    const std::size_t nontrivial = dof.size() >= 2 ? dof.size() - ((packing.box.periodic && !any_fixed) ? 2 : 0) : 1;
    res.kinetic_temperature = 2.0 * res.energy.mean_kinetic / double(std::max<std::size_t>(1, nontrivial));

    if (vacf) {
        res.vacf_omega = vacf->omega();
        res.vacf_density = vacf->density();
        res.vacf_segments = vacf->segments();
        res.vacf_resolution = vacf->resolution();
    }
    if (cov) {
        std::vector<std::vector<double>> constraints;  // the modes are orthogonal to the translations
        if (packing.box.periodic && !any_fixed && !projected) {
            for (int c = 0; c < 2; ++c) {
                std::vector<double> t(dof.size(), 0.0);
                double norm = 0;
                for (std::size_t d = 0; d < dof.size(); ++d)
                    if (int(dof[d] % 2) == c) {
                        t[d] = sqrt_mass[d];
                        norm += sqrt_mass[d] * sqrt_mass[d];
                    }
                for (double& x : t) x /= std::sqrt(norm);
                constraints.push_back(std::move(t));
            }
        }
        res.covariance_eigenvalues = cov->eigenvalues(constraints);
        // The kinetic energy per excited mode: one mode; all computed modes (the all-modes
        // kick); every non-trivial mode (a random kick, equipartition).
        const double excited = pert.kind == PerturbationKind::mode        ? 1.0
                               : pert.kind == PerturbationKind::all_modes ? double(spectrum.size())
                                                                          : double(nontrivial);
        const double t_mode = 2.0 * res.energy.mean_kinetic / excited;
        for (double c : res.covariance_eigenvalues)
            res.covariance_frequencies.push_back(c > 0 ? std::sqrt(t_mode / c)
                                                       : std::numeric_limits<double>::quiet_NaN());
    }
    if (o.observe.contacts) {
        res.contacts_mean = nc_count ? nc_sum / double(nc_count) : double(res.contacts_initial);
        res.contacts_missing_mean = nc_count ? miss_sum / double(nc_count) : 0.0;
        res.contact_broken = res.contacts_min_reference < res.contacts_initial;
    }
    if (o.progress) o.progress(1.0);
    return res;
}

}  // namespace jamvib
