// Energy sweeps over MPI ranks with per-point checkpoints, E_c by bisection and E_1.
#include "jamvib/sweep.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <sstream>

#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib {

std::vector<double> log_grid(double lo, double hi, std::size_t count) {
    JAMVIB_VERIFY(lo > 0 && hi >= lo && std::isfinite(hi),
                  "--energies: expected 0 < LO <= HI, got " + format_number(lo) + ":" + format_number(hi));
    JAMVIB_VERIFY(count >= 1, "--energies: COUNT must be at least 1");
    std::vector<double> g(count);
    for (std::size_t k = 0; k < count; ++k)
        g[k] = count == 1 ? lo : std::exp(std::log(lo) + (std::log(hi) - std::log(lo)) * double(k) / double(count - 1));
    return g;
}

namespace {

const double nan = std::numeric_limits<double>::quiet_NaN();

/// What must match for a finished point on disk to be reused.
std::string point_key(const Packing& p, const Spectrum& s, const SweepOptions& o) {
    std::ostringstream k;
    k.precision(17);
    k << "n=" << p.size() << ";omega1=" << s.frequencies.front() << ";omegamax=" << s.frequencies.back()
      << ";kind=" << to_string(o.perturbation.kind) << ";mode=" << o.perturbation.mode
      << ";seed=" << o.perturbation.seed << ";alpha=" << o.md.law.alpha << ";sides=" << to_string(o.md.law.sides)
      << ";eps=" << o.md.law.epsilon << ";dtf=" << o.md.dt_fraction << ";dt=" << o.md.timestep
      << ";periods=" << o.md.periods << ";steps=" << o.md.steps << ";skin=" << o.md.skin
      << ";seg=" << o.md.segment_periods << ";nyq=" << o.md.nyquist_factor;
    return k.str();
}

struct Point {
    std::vector<double> omega, density;
    double contacts_mean = 0, missing = 0, drift = 0, temperature = 0, broken = 0;
    double timestep = 0, steps = 0, resolution = 0, seconds = 0, particle_steps = 0;
};

std::string point_path(const std::string& dir, std::size_t k) { return dir + "/point_" + std::to_string(k) + ".h5"; }

void save_point(const std::string& path, const std::string& key, double energy, const Point& pt) {
    AtomicOutput out(path);
    {
        auto f = h5md::create_file(out.temporary_path());
        f.write("/omega", pt.omega, {hsize_t(pt.omega.size())}, h5md::unit::frequency);
        f.write("/density", pt.density, {hsize_t(pt.density.size())}, h5md::unit::per_frequency);
        f.write_attribute("/", "key", key);
        f.write_attribute("/", "energy_per_particle", energy);
        const std::pair<const char*, double> scalars[] = {{"contacts_mean", pt.contacts_mean},
                                                          {"contacts_missing", pt.missing},
                                                          {"energy_drift", pt.drift},
                                                          {"kinetic_temperature", pt.temperature},
                                                          {"contact_broken", pt.broken},
                                                          {"timestep", pt.timestep},
                                                          {"steps", pt.steps},
                                                          {"vacf_resolution", pt.resolution},
                                                          {"seconds", pt.seconds},
                                                          {"particle_steps", pt.particle_steps}};
        for (const auto& [name, value] : scalars) f.write_attribute("/", name, value);
        f.close();
    }
    out.commit();
}

bool load_point(const std::string& path, const std::string& key, double energy, Point& pt) {
    if (!std::filesystem::exists(path)) return false;
    try {
        auto f = h5::File::open_read(path);
        if (f.read_attribute_string("/", "key") != key) return false;
        if (f.read_attribute_double("/", "energy_per_particle") != energy) return false;
        pt.omega = f.read_double("/omega");
        pt.density = f.read_double("/density");
        if (pt.density.empty() || pt.omega.size() != pt.density.size()) return false;  // damaged: recomputed
        pt.contacts_mean = f.read_attribute_double("/", "contacts_mean");
        pt.missing = f.read_attribute_double("/", "contacts_missing");
        pt.drift = f.read_attribute_double("/", "energy_drift");
        pt.temperature = f.read_attribute_double("/", "kinetic_temperature");
        pt.broken = f.read_attribute_double("/", "contact_broken");
        pt.timestep = f.read_attribute_double("/", "timestep");
        pt.steps = f.read_attribute_double("/", "steps");
        pt.resolution = f.read_attribute_double("/", "vacf_resolution");
        pt.seconds = f.read_attribute_double("/", "seconds");
        pt.particle_steps = f.read_attribute_double("/", "particle_steps");
        return true;
    } catch (const Error&) {
        return false;  // a damaged checkpoint is recomputed
    }
}

}  // namespace

EnergyBisection bisect_energy(const Packing& packing, const Spectrum& spectrum, const Perturbation& perturbation,
                              const MdOptions& md, const std::function<double(const MdResult&)>& measure, double target,
                              double lo, double hi, double tolerance, double value_tolerance) {
    JAMVIB_VERIFY(lo > 0 && hi > lo && std::isfinite(hi),
                  "energy bisection: expected 0 < E_lo < E_hi, got " + format_number(lo) + ", " + format_number(hi));
    JAMVIB_VERIFY(tolerance > 0, "energy bisection: the tolerance must be positive");
    MdOptions probe = md;
    probe.observe.contacts = true;
    probe.progress = nullptr;
    EnergyBisection out;
    out.energy = out.energy_value = nan;
    double closest = nan, closest_value = nan;
    auto value_at = [&](double e) {
        Perturbation p = perturbation;
        p.energy_per_particle = e;
        ++out.runs;
        const double v = measure(run_vibration(packing, spectrum, p, probe));
        if (std::isnan(closest) || std::abs(v - target) < std::abs(closest_value - target)) {
            closest = e;
            closest_value = v;
        }
        return v;
    };
    auto in_band = [&](double v) { return value_tolerance > 0 && std::abs(v - target) <= value_tolerance; };
    constexpr double floor_energy = 1e-30, ceiling_energy = 1.0;
    double v_lo = value_at(lo), v_hi = nan;
    while (v_lo >= target && !in_band(v_lo) && lo > floor_energy) {
        hi = lo;
        v_hi = v_lo;
        lo = std::max(floor_energy, lo / 10.0);
        v_lo = value_at(lo);
    }
    if (std::isnan(v_hi)) v_hi = value_at(hi);
    while (v_hi < target && !in_band(v_hi) && hi < ceiling_energy) {
        lo = hi;
        v_lo = v_hi;
        hi = std::min(ceiling_energy, hi * 10.0);
        v_hi = value_at(hi);
    }
    // An energy whose value lies in the band ends the search there.
    auto found_at = [&](double e, double v) {
        out.bracket = {lo, hi};
        out.value = {v_lo, v_hi};
        out.energy = e;
        out.energy_value = v;
        out.found = true;
        return out;
    };
    for (const auto& [e, v] : {std::pair{lo, v_lo}, std::pair{hi, v_hi}})
        if (in_band(v)) return found_at(e, v);
    if (v_lo >= target || v_hi < target) {
        out.bracket = {lo, hi};
        out.value = {v_lo, v_hi};
        return out;
    }
    // The cap and the rounding test end the loop even for a tolerance below what doubles
    // resolve: 200 halvings of log E exceed any double range.
    for (int iteration = 0; iteration < 200 && hi / lo - 1.0 > tolerance; ++iteration) {
        const double mid = std::sqrt(lo * hi);
        if (!(mid > lo && mid < hi)) break;
        const double v = value_at(mid);
        if (in_band(v)) return found_at(mid, v);
        if (v >= target) {
            hi = mid;
            v_hi = v;
        } else {
            lo = mid;
            v_lo = v;
        }
    }
    out.bracket = {lo, hi};
    out.value = {v_lo, v_hi};
    out.found = true;
    if (value_tolerance > 0) {
        // No run fell in the band (the measure jumps across it): the run closest to it.
        out.energy = closest;
        out.energy_value = closest_value;
    } else {
        out.energy = std::sqrt(lo * hi);
    }
    return out;
}

SweepResult run_sweep(const Packing& packing, const Spectrum& input_spectrum, const SweepOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    // Every rank uses rank 0's modes: LAPACK results can differ in the last bit between
    // processes (threaded BLAS), and chaotic runs above E_c would amplify that.
    Spectrum spectrum = input_spectrum;
    if (o.distribute) {
        broadcast(spectrum.frequencies);
        broadcast(spectrum.eigenvectors);
    }
    auto sum = [&](std::vector<double>& v) {
        if (o.distribute) allreduce_sum(v);
    };
    const std::vector<double> grid = log_grid(o.energy_min, o.energy_max, o.count);
    const std::size_t m = grid.size();
    const int rank = o.distribute ? world_rank() : 0, size = o.distribute ? world_size() : 1;
    MdOptions md = o.md;
    md.observe.vacf = true;
    md.observe.contacts = true;
    md.progress = nullptr;
    const std::string key = point_key(packing, spectrum, o);
    if (!o.checkpoint_dir.empty() && rank == 0) std::filesystem::create_directories(o.checkpoint_dir);
    if (o.distribute) allreduce_sum(0.0);  // the folder exists before anyone writes

    std::vector<Point> mine(m);
    std::vector<char> have(m, 0);
    double computed = 0, resumed = 0, stopped = 0, seconds = 0, particle_steps = 0;
    std::size_t new_points = 0;
    // A point that fails on one rank must stop every rank before the gather below, with that
    // point's own message, instead of leaving the others blocked in it.
    std::exception_ptr failure;
    for (std::size_t k = 0; k < m; ++k) {
        if (int(k % std::size_t(size)) != rank) continue;
        try {
            Point pt;
            const std::string path = o.checkpoint_dir.empty() ? std::string() : point_path(o.checkpoint_dir, k);
            if (o.resume && !path.empty() && load_point(path, key, grid[k], pt)) {
                resumed += 1;
            } else {
                if (o.stop_after > 0 && new_points >= o.stop_after) {
                    stopped = 1;
                    continue;
                }
                Perturbation pert = o.perturbation;
                pert.energy_per_particle = grid[k];
                const MdResult r = run_vibration(packing, spectrum, pert, md);
                pt.omega = r.vacf_omega;
                pt.density = r.vacf_density;
                pt.contacts_mean = r.contacts_mean;
                pt.missing = r.contacts_missing_mean;
                pt.drift = r.energy.drift;
                pt.temperature = r.kinetic_temperature;
                pt.broken = r.contact_broken ? 1.0 : 0.0;
                pt.timestep = r.timestep;
                pt.steps = double(r.steps);
                pt.resolution = r.vacf_resolution;
                pt.seconds = r.seconds;
                pt.particle_steps = double(r.steps) * double(packing.size());
                if (!path.empty()) save_point(path, key, grid[k], pt);
                computed += 1;
                ++new_points;
            }
            seconds += pt.seconds;
            particle_steps += pt.particle_steps;
            mine[k] = std::move(pt);
            have[k] = 1;
            if (o.progress && rank == 0) o.progress(k + 1, m);
        } catch (...) {
            failure = std::current_exception();
            break;
        }
    }

    if (o.distribute) throw_if_any_rank_failed(failure);
    else if (failure) std::rethrow_exception(failure);

    // Gather: every point lives on exactly one rank, so a sum over ranks assembles it. Every
    // point must have the same D(omega) length: a resumed checkpoint of another run (another
    // window or grid) would otherwise be copied past the end of its row.
    std::size_t f_len = 0, f_min = SIZE_MAX, f_max = 0;
    for (std::size_t k = 0; k < m; ++k)
        if (have[k]) {
            f_len = mine[k].density.size();
            f_min = std::min(f_min, f_len);
            f_max = std::max(f_max, f_len);
        }
    const double f_sq = double(f_len) * double(f_len);
    const double local_mismatch = f_max > 0 && f_min != f_max ? 1.0 : 0.0;
    std::vector<double> meta{double(f_len), computed, resumed, stopped, seconds, particle_steps, f_sq, local_mismatch};
    sum(meta);
    {
        // Ranks with points: all of them hold one length f iff sum(f)^2 = n sum(f^2).
        const double n_with = double(std::min<std::size_t>(m, std::size_t(size)));
        if (meta[7] > 0 || std::abs(meta[0] * meta[0] - n_with * meta[6]) > 0.5)
            input_error("sweep: the points in " + o.checkpoint_dir + " have D(omega) grids of different lengths (a "
                        "checkpoint of another run?); remove the folder or rerun without --resume");
    }
    SweepResult res;
    res.computed = std::size_t(meta[1]);
    res.resumed = std::size_t(meta[2]);
    res.complete = meta[3] == 0;
    res.energy_per_particle = grid;
    const std::size_t ranks_with_points = std::min<std::size_t>(m, std::size_t(size));
    const std::size_t f = std::size_t(std::llround(meta[0] / double(ranks_with_points)));
    // per point: density [f], omega [f], 9 scalars
    const std::size_t stride = 2 * f + 9;
    std::vector<double> all(m * stride, 0.0);
    for (std::size_t k = 0; k < m; ++k) {
        if (!have[k]) continue;
        const Point& pt = mine[k];
        JAMVIB_ASSERT(pt.density.size() == f);
        double* row = all.data() + k * stride;
        std::copy(pt.density.begin(), pt.density.end(), row);
        std::copy(pt.omega.begin(), pt.omega.end(), row + f);
        const double s[] = {pt.contacts_mean, pt.missing,    pt.drift, pt.temperature, pt.broken, pt.timestep,
                            pt.steps,         pt.resolution, 1.0};
        std::copy(std::begin(s), std::end(s), row + 2 * f);
    }
    sum(all);
    res.density.assign(m * f, 0.0);
    for (std::size_t k = 0; k < m; ++k) {
        const double* row = all.data() + k * stride;
        std::copy(row, row + f, res.density.begin() + std::ptrdiff_t(k * f));
        if (res.omega.empty() && row[2 * f + 8] == 1.0) res.omega.assign(row + f, row + 2 * f);
        res.contacts_mean.push_back(row[2 * f]);
        res.contacts_missing.push_back(row[2 * f + 1]);
        res.energy_drift.push_back(row[2 * f + 2]);
        res.kinetic_temperature.push_back(row[2 * f + 3]);
        res.contact_broken.push_back(std::int8_t(row[2 * f + 4] > 0.5));
        if (row[2 * f + 8] == 1.0) {
            res.timestep = row[2 * f + 5];
            res.steps = std::size_t(row[2 * f + 6]);
            res.vacf_resolution = row[2 * f + 7];
        }
    }
    res.omega_1 = spectrum.frequencies.front();
    res.omega_max = spectrum.frequencies.back();
    {
        NveIntegrator probe(packing, o.md.law, 1.0, o.md.skin, false, 1);  // (counts only)
        res.contacts_initial = probe.reference_contacts();
    }
    res.E_c = nan;
    res.E_c_bracket = {nan, nan};
    res.E_1 = nan;
    if (!res.complete) {
        res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        return res;
    }
    // E_1: first crossing of ⟨missing⟩ = 1, linear in log E between grid points.
    for (std::size_t k = 0; k < m; ++k) {
        if (res.contacts_missing[k] >= 1.0) {
            if (k == 0) break;
            const double a = res.contacts_missing[k - 1], b = res.contacts_missing[k];
            const double x = (1.0 - a) / (b - a);
            res.E_1 = std::exp(std::log(grid[k - 1]) + x * (std::log(grid[k]) - std::log(grid[k - 1])));
            break;
        }
    }
    // E_c: bracket on the grid, then bisection in log E with contact-only runs on rank 0
    // (a fixed sequence of energies, so the result does not depend on the rank count).
    std::size_t first = m;
    for (std::size_t k = 0; k < m; ++k)
        if (res.contact_broken[k]) {
            first = k;
            break;
        }
    if (first > 0 && first < m) {
        std::vector<double> bracket{grid[first - 1], grid[first], 0.0};
        if (rank == 0 && o.bisection_tolerance > 0 && bracket[1] / bracket[0] - 1.0 > o.bisection_tolerance) {
            MdOptions probe = o.md;
            probe.observe = ObserverSelection{};
            // The grid's runs give the bracket's end values; the bisection reruns them (two
            // runs) rather than trusting that a bracket passed in needs no check.
            const EnergyBisection b = bisect_energy(
                packing, spectrum, o.perturbation, probe,
                [](const MdResult& r) { return r.contact_broken ? 1.0 : 0.0; }, 0.5, bracket[0], bracket[1],
                o.bisection_tolerance);
            if (b.found) bracket = {b.bracket[0], b.bracket[1], double(b.runs)};
        }
        if (o.distribute) broadcast(bracket);
        res.E_c = std::sqrt(bracket[0] * bracket[1]);
        res.E_c_bracket = {bracket[0], bracket[1]};
        res.bisection_runs = std::size_t(bracket[2]);
    }
    res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    res.ns_per_particle_step = meta[5] > 0 ? 1e9 * meta[4] / meta[5] : 0.0;
    return res;
}

}  // namespace jamvib
