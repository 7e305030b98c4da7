// jamvib-bench-md: cost and accuracy of the NVE integrator (issue 6), with LAMMPS on the
// same configurations in the same run.
//
// Packings: make_jammed_packing (Δφ = 1e-4) for N ≤ 128; for larger N, random positions at
// φ = 0.86 quenched with jamvib::minimize (FIRE only, relative force residual 1e-8): an
// over-compressed MS-like state with the same contact density, enough for timing. The Hertz
// rows run on the Hertz re-minimization of the same packing (N = 32: its own jammed packing).
// Every timing uses random velocities (zero momentum) of E/N = 1e-12 and the timestep
// dt = (1/60)·2π/ω_max of the N = 32 packing (the stiffness scale ε/σ² is the same for all N),
// and is the best of five repeats (the 2-core machine is shared).
// Energy drift: least-squares slope × run length of velocity Verlet's O(dt²) shadow
// Hamiltonian (MdResult::energy.drift) and of the plain K + V (energy.plain_drift), and the
// largest excursion max |E(t) − E(0)|/E (energy.fluctuation).
//
// Every timing is repeated for each thread count of --threads (NveIntegrator's threads; the
// integrator runs on one thread below its threaded size whatever is asked, and the row
// records the count it ran on; --threaded-from 1 lifts that floor, to measure where threads
// start to pay).
//
// Usage: jamvib-bench-md [--sizes 32,128,1024,10000] [--threads 1,2] [--drift-steps 1000000]
//                        [--timings-only] [--no-lammps] [--json]
#include <unistd.h>
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <sstream>

#include "bench_common.hpp"
#include "core/process.hpp"
#include "core/thread_policy.hpp"
#include "jamvib/jamvib.hpp"

using namespace jamvib;

namespace {

double now() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

Packing make_packing(std::size_t n) {
    if (n <= 128) {
        JammingOptions o;
        o.n = n;
        o.delta_phi = 1e-4;
        o.seed = 1;
        return make_jammed_packing(o);
    }
    // Random bidisperse disks (half 1.0, half 1.4) at φ = 0.86, quenched (FIRE only).
    JammingOptions jo;
    jo.n = n;
    jo.seed = 12345;
    MinimizeOptions mo;
    mo.use_newton = false;
    mo.relative_force_tolerance = 1e-8;
    mo.max_fire_steps = 200000;
    return quenched_packing(jo, 0.86, mo);
}

struct Timing {
    double ns_per_particle_step = 0, steps_per_second = 0;
    std::size_t steps = 0, rebuilds = 0, pairs = 0;
    bool vector_kernel = false;
    unsigned threads = 1;
};

Timing time_nve(const Packing& p, const PairLaw& law, double dt, double target_seconds, unsigned threads = 1) {
    Perturbation pert;
    pert.kind = PerturbationKind::random;
    pert.energy_per_particle = 1e-12;
    const std::vector<double> v = perturbation_velocities(p, Spectrum{}, pert);
    NveIntegrator md(p, law, dt, 0.0, false, threads);
    md.reset(v);
    md.advance(200);  // warm up
    std::size_t steps = 1000;
    double t = 0;
    for (;;) {
        md.reset(v);
        const double t0 = now();
        md.advance(steps);
        t = now() - t0;
        if (t > target_seconds || steps > 100000000) break;
        steps = std::size_t(double(steps) * std::min(10.0, 1.2 * target_seconds / std::max(t, 1e-6)));
    }
    // The machine is shared: report the best of five repeats of the calibrated block, the
    // cost of the kernel when it has the core to itself.
    for (int rep = 0; rep < 5; ++rep) {
        md.reset(v);
        const double t0 = now();
        md.advance(steps);
        t = std::min(t, now() - t0);
    }
    Timing r;
    r.steps = steps;
    r.ns_per_particle_step = 1e9 * t / (double(steps) * double(p.size()));
    r.steps_per_second = double(steps) / t;
    r.rebuilds = md.rebuild_count();
    r.pairs = md.pair_count();
    r.vector_kernel = md.vector_kernel();
    r.threads = md.threads();
    return r;
}

// ---------------------------------------------------------------------------------------
// LAMMPS: the same configuration, pair_style table for the law, NVE, serial.
struct LammpsTiming {
    bool ran = false;
    double ns_per_particle_step = 0, loop_seconds = 0;
    std::size_t steps = 0;
    std::string note;
};

void write_table(std::ostream& out, const std::string& key, double sigma, double alpha) {
    // Tabulated law: E = ε/(α+1) (1 − r/σ)^(α+1), F = −dE/dr = (ε/σ)(1 − r/σ)^α for r < σ.
    const int points = 2000;
    const double lo = 0.5 * sigma;
    out << key << "\nN " << points << " R " << lo << " " << sigma << "\n\n";
    char line[200];
    for (int k = 0; k < points; ++k) {
        const double r = lo + (sigma - lo) * double(k) / double(points - 1);
        const double d = std::max(0.0, 1.0 - r / sigma);
        std::snprintf(line, sizeof line, "%d %.17g %.17g %.17g\n", k + 1, r, std::pow(d, alpha + 1) / (alpha + 1),
                      std::pow(d, alpha) / sigma);
        out << line;
    }
    out << "\n";
}

LammpsTiming run_lammps(const Packing& p, double alpha, double dt, std::size_t steps, const std::string& dir) {
    LammpsTiming r;
    if (!detail::program_available("lmp")) {
        r.note = "lmp not found (Debian package lammps); LAMMPS comparison skipped";
        return r;
    }
    std::filesystem::create_directories(dir);
    const std::size_t n = p.size();
    std::map<double, int> types;
    for (double d : p.diameter) types.emplace(d, 0);
    int t = 0;
    for (auto& [d, id] : types) id = ++t;
    Perturbation pert;
    pert.kind = PerturbationKind::random;
    pert.energy_per_particle = 1e-12;
    const std::vector<double> v = perturbation_velocities(p, Spectrum{}, pert);
    {
        std::ofstream data(dir + "/data.lmp");
        data.precision(17);
        data << "jamvib packing N=" << n << "\n\n" << n << " atoms\n" << types.size() << " atom types\n\n";
        data << "0 " << p.box.edges[0] << " xlo xhi\n0 " << p.box.edges[1]
             << " ylo yhi\n-0.5 0.5 zlo zhi\n\nMasses\n\n";
        for (auto& [d, id] : types) data << id << " 1.0\n";
        data << "\nAtoms # atomic\n\n";
        for (std::size_t i = 0; i < n; ++i) {
            double x = p.position[2 * i], y = p.position[2 * i + 1];
            x -= p.box.edges[0] * std::floor(x / p.box.edges[0]);
            y -= p.box.edges[1] * std::floor(y / p.box.edges[1]);
            data << i + 1 << " " << types[p.diameter[i]] << " " << x << " " << y << " 0.0\n";
        }
        data << "\nVelocities\n\n";
        for (std::size_t i = 0; i < n; ++i) data << i + 1 << " " << v[2 * i] << " " << v[2 * i + 1] << " 0.0\n";
    }
    {
        std::ofstream table(dir + "/law.table");
        for (auto& [di, a] : types)
            for (auto& [dj, b] : types)
                if (a <= b)
                    write_table(table, "P" + std::to_string(a) + "_" + std::to_string(b), 0.5 * (di + dj), alpha);
    }
    {
        std::ofstream in(dir + "/in.lmp");
        in << "units lj\ndimension 2\nboundary p p p\natom_style atomic\natom_modify map array\n"
           << "read_data " << dir << "/data.lmp\n"
           << "pair_style table linear 2000\n";
        for (auto& [di, a] : types)
            for (auto& [dj, b] : types)
                if (a <= b)
                    in << "pair_coeff " << a << " " << b << " " << dir << "/law.table P" << a << "_" << b << " "
                       << 0.5 * (di + dj) << "\n";
        in << "neighbor 0.1 bin\nneigh_modify every 1 delay 0 check yes\n"
           << "fix 1 all nve\nfix 2 all enforce2d\n"
           << "timestep " << dt << "\nthermo 0\nrun " << steps << "\n";
    }
    detail::ProcessOptions po;
    po.environment = {{"OMP_NUM_THREADS", "1"}};
    po.capture = true;
    const detail::ProcessResult run =
        detail::run_process({"lmp", "-in", dir + "/in.lmp", "-log", "none", "-echo", "none"}, po);
    if (!run.started) {
        r.note = "could not start lmp: " + run.error;
        return r;
    }
    const std::string& output = run.output;
    const int status = run.status;
    const auto pos = output.find("Loop time of ");
    if (status != 0 || pos == std::string::npos) {
        r.note = "lmp failed: " + output.substr(output.size() > 400 ? output.size() - 400 : 0);
        return r;
    }
    double loop = 0;
    int procs = 0;
    unsigned long long s = 0, atoms = 0;
    if (std::sscanf(output.c_str() + pos, "Loop time of %lf on %d procs for %llu steps with %llu atoms", &loop, &procs,
                    &s, &atoms)
            != 4
        || atoms != n) {
        r.note = "could not parse LAMMPS loop time";
        return r;
    }
    r.ran = true;
    r.loop_seconds = loop;
    r.steps = s;
    r.ns_per_particle_step = 1e9 * loop / (double(s) * double(n));
    return r;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"Benchmark of the NVE integrator (ns per particle-step, energy drift, timestep sweep) with LAMMPS"};
    std::vector<std::size_t> sizes{32, 128, 1024, 10000};
    std::size_t drift_steps = 1000000;
    std::vector<unsigned> thread_counts{1};
    bool json = false, no_lammps = false, timings_only = false;
    double seconds_per_timing = 0.4;
    app.add_option("--sizes", sizes, "numbers of disks")->delimiter(',');
    app.add_option("--threads", thread_counts, "thread counts of the timings")
        ->delimiter(',')
        ->check(CLI::Range(1u, 4096u));
    app.add_flag("--timings-only", timings_only, "only the cost table (no energy-drift runs, no timestep sweep)");
    std::size_t threaded_from = 0;
    app.add_option("--threaded-from", threaded_from,
                   "disks from which the threaded loops use their threads (0: the library's sizes)");
    app.add_option("--drift-steps", drift_steps, "steps of the energy-drift runs");
    app.add_option("--seconds", seconds_per_timing, "target duration of one timing");
    app.add_flag("--no-lammps", no_lammps, "skip the LAMMPS comparison");
    app.add_flag("--json", json, "print one JSON object");
    if (const auto status = jamvib::bench::parse_command_line(app, argc, argv)) return *status;
    const detail::ThreadedFromOverride floor(threaded_from);
    try {
        nlohmann::json out;
        const Packing p32 = make_packing(32);
        const Spectrum s32 = vibration_spectrum(p32, PairLaw{1.0, Sides::single, 1.0});
        // The Hertz packing of the drift and timestep sections (built once, used by both).
        const Packing p32h = [] {
            JammingOptions o;
            o.n = 32;
            o.delta_phi = 1e-4;
            o.alpha = 1.5;
            o.seed = 1;
            return make_jammed_packing(o);
        }();
        const Spectrum s32h = vibration_spectrum(p32h, PairLaw{1.5, Sides::single, 1.0});
        const double dt_default = MdOptions{}.dt_fraction * 2 * std::numbers::pi / s32.frequencies.back();
        const std::string tmp =
            (std::filesystem::temp_directory_path() / ("jamvib-bench-md-" + std::to_string(getpid()))).string();

        // 1. ns per particle-step, both laws and sidednesses, and LAMMPS (single-sided).
        if (!json) {
            std::printf("NVE cost (random kicks E/N = 1e-12, dt = %.4g = (1/60) 2pi/omega_max of the N = 32 packing)\n",
                        dt_default);
            std::printf("%7s %6s %7s %7s %12s %12s %9s %12s %8s\n", "N", "alpha", "sides", "threads", "ns/(p*step)",
                        "steps/s", "rebuilds", "LAMMPS ns", "ratio");
        }
        nlohmann::json timings = nlohmann::json::array();
        for (std::size_t n : sizes) {
            const double t0 = now();
            const Packing p_linear = n == 32 ? p32 : make_packing(n);
            // Each law on its own mechanically stable state: the linear packing re-minimized
            // with Hertz at the same phi (otherwise the Hertz run starts off balance, drifts
            // and rebuilds its list, which no user's run does).
            const Packing p_hertz = n == 32 ? p32h : reminimize_with_law(p_linear, PairLaw{1.5}, nullptr);
            const double prep = now() - t0;
            for (double alpha : {1.0, 1.5}) {
                const Packing& p = alpha == 1.0 ? p_linear : p_hertz;
                for (Sides sides : {Sides::single, Sides::double_sided}) {
                    for (std::size_t ti = 0; ti < thread_counts.size(); ++ti) {
                        const Timing tm =
                            time_nve(p, PairLaw{alpha, sides, 1.0}, dt_default, seconds_per_timing, thread_counts[ti]);
                        LammpsTiming lt;
                        if (sides == Sides::single && !no_lammps && ti == 0) {
                            const std::size_t steps = std::max<std::size_t>(200, std::size_t(2e7 / double(n)));
                            lt = run_lammps(p, alpha, dt_default, steps, tmp + "/n" + std::to_string(n));
                        }
                        nlohmann::json j{{"n", n},
                                         {"alpha", alpha},
                                         {"sides", to_string(sides)},
                                         {"ns_per_particle_step", tm.ns_per_particle_step},
                                         {"steps_per_second", tm.steps_per_second},
                                         {"steps", tm.steps},
                                         {"rebuilds", tm.rebuilds},
                                         {"pairs", tm.pairs},
                                         {"ns_per_pair_step", tm.ns_per_particle_step * double(n)
                                                                  / double(std::max<std::size_t>(1, tm.pairs))},
                                         {"avx512_kernel", tm.vector_kernel},
                                         {"threads_requested", thread_counts[ti]},
                                         {"threads", tm.threads},
                                         {"packing_seconds", prep}};
                        if (lt.ran) {
                            j["lammps_ns_per_particle_step"] = lt.ns_per_particle_step;
                            j["lammps_steps"] = lt.steps;
                            j["ratio_lammps_over_jamvib"] = lt.ns_per_particle_step / tm.ns_per_particle_step;
                        } else if (!lt.note.empty()) {
                            j["lammps_note"] = lt.note;
                        }
                        if (!json) {
                            std::printf("%7zu %6.1f %7s %7u %12.2f %12.3g %9zu %12s %8s\n", n, alpha,
                                        to_string(sides).c_str(), tm.threads, tm.ns_per_particle_step,
                                        tm.steps_per_second, tm.rebuilds,
                                        lt.ran ? std::to_string(lt.ns_per_particle_step).substr(0, 6).c_str() : "-",
                                        lt.ran ? std::to_string(lt.ns_per_particle_step / tm.ns_per_particle_step)
                                                     .substr(0, 5)
                                                     .c_str()
                                               : "-");
                            if (!lt.ran && !lt.note.empty()) std::printf("        LAMMPS: %s\n", lt.note.c_str());
                        }
                        timings.push_back(j);
                    }
                }
            }
        }
        out["timings"] = timings;
        out["lammps_pair_style"] =
            "table linear 2000 (the law tabulated on [sigma/2, sigma]), fix nve + enforce2d, neighbor 0.1 bin every 1 "
            "check yes";
        if (timings_only) {
            std::filesystem::remove_all(tmp);
            if (json) std::printf("%s\n", out.dump().c_str());
            return 0;
        }

        // 2. Energy drift over drift_steps at the default timestep (all-modes kick, E/N = 1e-16, N = 32).
        nlohmann::json drifts = nlohmann::json::array();
        if (!json)
            std::printf(
                "\nRelative energy drift over %zu steps at the default dt (all-modes kick, E/N = 1e-16, N = 32)\n",
                drift_steps);
        for (double alpha : {1.0, 1.5}) {
            const Packing& pa = alpha == 1.0 ? p32 : p32h;
            const Spectrum& sa = alpha == 1.0 ? s32 : s32h;
            for (Sides sides : {Sides::single, Sides::double_sided}) {
                Perturbation pert;
                pert.kind = PerturbationKind::all_modes;
                pert.energy_per_particle = 1e-16;
                MdOptions o;
                o.law = PairLaw{alpha, sides, 1.0};
                o.steps = drift_steps;
                const MdResult r = run_vibration(pa, sa, pert, o);
                drifts.push_back({{"alpha", alpha},
                                  {"sides", to_string(sides)},
                                  {"steps", r.steps},
                                  {"drift", r.energy.drift},
                                  {"plain_drift", r.energy.plain_drift},
                                  {"fluctuation", r.energy.fluctuation},
                                  {"ns_per_particle_step", r.ns_per_particle_step}});
                if (!json)
                    std::printf(
                        "  alpha %.1f %-6s shadow drift %10.2e  plain drift %10.2e  fluctuation %9.2e  (%.2f "
                        "ns/particle-step incl. energy sampling)\n",
                        alpha, to_string(sides).c_str(), r.energy.drift, r.energy.plain_drift, r.energy.fluctuation,
                        r.ns_per_particle_step);
            }
        }
        out["drift"] = drifts;

        // 3. Timestep sweep: accuracy against cost (both laws, single-sided, N = 32).
        nlohmann::json sweep = nlohmann::json::array();
        if (!json)
            std::printf(
                "\nTimestep sweep (single-sided, N = 32, all-modes E/N = 1e-16, 200 periods of omega_1)\n"
                "  %5s %9s %11s %11s %11s %11s %12s\n",
                "alpha", "dt_frac", "drift", "plain", "fluct", "omega_c err", "ns/(p*step)");
        for (double alpha : {1.0, 1.5}) {
            const Packing& pk = alpha == 1.0 ? p32 : p32h;
            const Spectrum& sk = alpha == 1.0 ? s32 : s32h;
            for (double frac : {1.0 / 10, 1.0 / 20, 1.0 / 30, 1.0 / 60, 1.0 / 120, 1.0 / 240}) {
                Perturbation pert;
                pert.kind = PerturbationKind::all_modes;
                pert.energy_per_particle = 1e-16;
                MdOptions o;
                o.law = PairLaw{alpha, Sides::single, 1.0};
                o.dt_fraction = frac;
                o.periods = 200;
                o.observe.covariance = true;
                const MdResult r = run_vibration(pk, sk, pert, o);
                double cerr = 0;
                for (std::size_t k = 0; k < sk.size() && k < r.covariance_frequencies.size(); ++k)
                    cerr = std::max(cerr, std::abs(r.covariance_frequencies[k] / sk.frequencies[k] - 1));
                const double dtk = frac * 2 * std::numbers::pi / sk.frequencies.back();
                const Timing tm = time_nve(pk, o.law, dtk, 0.1);
                sweep.push_back({{"alpha", alpha},
                                 {"dt_fraction", frac},
                                 {"steps", r.steps},
                                 {"drift", r.energy.drift},
                                 {"plain_drift", r.energy.plain_drift},
                                 {"fluctuation", r.energy.fluctuation},
                                 {"omega_c_max_error", cerr},
                                 {"ns_per_particle_step", tm.ns_per_particle_step},
                                 {"ns_per_unit_time_per_particle", tm.ns_per_particle_step / dtk}});
                if (!json)
                    std::printf("  %5.1f 1/%-7.0f %11.2e %11.2e %11.2e %11.2e %12.2f\n", alpha, 1 / frac,
                                r.energy.drift, r.energy.plain_drift, r.energy.fluctuation, cerr,
                                tm.ns_per_particle_step);
            }
        }
        out["timestep_sweep"] = sweep;
        std::filesystem::remove_all(tmp);
        if (json) std::printf("%s\n", out.dump().c_str());
    } catch (const std::exception& e) {
        std::fprintf(stderr, "jamvib-bench-md: %s\n", e.what());
        return 1;
    }
    return 0;
}
