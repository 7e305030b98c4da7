// jamvib sweep: one perturbation at every E/N of a log grid (the paper's Figs. 3-4).
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <cfloat>

#include "checks.hpp"
#include "command.hpp"
#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/sweep.hpp"
#include "md_common.hpp"

namespace jamvib::cli {
namespace {

struct SweepArgs : MdArgs {
    std::string energies = "1e-16:1e-6:40";
    std::string output, checkpoints;
    bool resume = false, keep_points = false;
    std::size_t stop_after = 0;
    double bisection = 0.01;
    bool bisection_given = false;
};

/// What a sweep reports, with the expected errors --accuracy states for them.
const std::vector<AccuracyOutput> sweep_outputs{AccuracyOutput::critical_energy, AccuracyOutput::energy,
                                                AccuracyOutput::vacf_dos};

constexpr double min_bisection_tolerance = 1e3 * DBL_EPSILON;

nlohmann::json finite_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

void write_sweep(const std::string& path, const std::string& source, const Spectrum& s, const SweepOptions& o,
                 const SweepResult& r, const AccuracySettings& accuracy) {
    AtomicOutput out(path);
    {
        auto f = h5md::create_file(out.temporary_path());
        const hsize_t m = r.energy_per_particle.size(), nf = r.omega.size();
        f.make_group("/modes");
        f.write("/modes/frequencies", s.frequencies, {hsize_t(s.frequencies.size())}, h5md::unit::frequency);
        f.make_group("/sweep");
        f.write("/sweep/energy_per_particle", r.energy_per_particle, {m}, h5md::unit::energy);  // per mobile disk
        f.write("/sweep/omega", r.omega, {nf}, h5md::unit::frequency);
        f.write("/sweep/density", r.density, {m, nf}, h5md::unit::per_frequency);
        f.write("/sweep/contacts_mean", r.contacts_mean, {m}, h5md::unit::dimensionless);
        f.write("/sweep/contacts_missing", r.contacts_missing, {m}, h5md::unit::dimensionless);
        f.write("/sweep/energy_drift", r.energy_drift, {m}, h5md::unit::dimensionless);
        f.write("/sweep/kinetic_temperature", r.kinetic_temperature, {m}, h5md::unit::energy);
        f.write("/sweep/contact_broken", r.contact_broken, {m});
        for (const std::string obj : {"/", "/sweep"}) {
            f.write_attribute(obj, "E_c", r.E_c);
            f.write_attribute(obj, "E_1", r.E_1);
        }
        f.write("/sweep/E_c_bracket", std::vector<double>(r.E_c_bracket.begin(), r.E_c_bracket.end()), {2},
                h5md::unit::energy);
        f.write_attribute("/sweep", "contacts_initial", std::int64_t(r.contacts_initial));
        f.write_attribute("/", "source", source);
        f.write_attribute("/", "perturbation", to_string(o.perturbation.kind));
        f.write_attribute("/", "mode",
                          std::int64_t(o.perturbation.kind == PerturbationKind::mode ? o.perturbation.mode : 0));
        f.write_attribute("/", "alpha", o.md.law.alpha);
        f.write_attribute("/", "sides", to_string(o.md.law.sides));
        f.write_attribute("/", "timestep", r.timestep);
        f.write_attribute("/", "steps", std::int64_t(r.steps));
        f.write_attribute("/", "omega_1", r.omega_1);
        f.write_attribute("/", "omega_max", r.omega_max);
        f.write_attribute("/", "vacf_resolution", r.vacf_resolution);
        f.write_attribute("/", "bisection_tolerance", o.bisection_tolerance);
        write_accuracy_attributes(f, accuracy, sweep_outputs);
        f.close();
    }
    out.commit();
}

int run_sweep_command(const SweepArgs& a) {
    JAMVIB_VERIFY(!a.output.empty(), "sweep: --output FILE is required");
    const AccuracySettings& accuracy = md_accuracy(a);
    const double bisection = a.bisection_given ? a.bisection : accuracy.bisection_tolerance;
    // Below ~1e3 ulp the bracket [E, E(1 + tol)] cannot shrink further in double precision
    // (the geometric midpoint rounds onto an end), so the bisection would never stop.
    JAMVIB_VERIFY(bisection == 0 || bisection >= min_bisection_tolerance,
                  "--bisection-tolerance: " + format_number(bisection) + " is below what double precision resolves (use 0 "
                  "for the grid only, or >= " + format_number(min_bisection_tolerance) + ")");
    const auto check = check_output(a.output, {a.file});  // before the points folder and the runs
    if (!a.checkpoints.empty()) check_directory_option(a.checkpoints, "--checkpoints");
    const Packing p = read_packing(a.file);
    SweepOptions o;
    o.perturbation = md_perturbation(a, false, "sweep");
    o.md = md_options(p, a);
    parse_energy_grid(a.energies, o.energy_min, o.energy_max, o.count);
    o.bisection_tolerance = bisection;
    o.checkpoint_dir = a.checkpoints.empty() ? a.output + ".points" : a.checkpoints;
    o.resume = a.resume;
    o.stop_after = a.stop_after;
    Progress progress("sweep");
    o.progress = [&](std::size_t done, std::size_t total) {
        progress.update(std::to_string(done) + "/" + std::to_string(total) + " energies", double(done) / double(total));
    };
    const Spectrum s = vibration_spectrum(p, o.md.law, spectrum_request(a, o.perturbation, o.md.observe));
    JAMVIB_VERIFY(s.size() > 0,
                  "sweep: " + a.file + " has no non-trivial modes (all disks rattlers or fixed, or N <= 3)");
    JAMVIB_VERIFY(o.perturbation.kind != PerturbationKind::mode || o.perturbation.mode <= s.size(),
                  "--mode " + std::to_string(o.perturbation.mode) + " is outside 1.." + std::to_string(s.size())
                      + " (the non-trivial modes of " + a.file + ")");
    // The spectrum was the last PETSc work; the checkpoints below are outputs too.
    refuse_unused_petsc_options(OptionRanks::every_rank);
    // A failed sweep leaves no empty points folder behind (one it created itself).
    std::error_code ec;
    const bool folder_existed = std::filesystem::exists(o.checkpoint_dir, ec);
    SweepResult r;
    try {
        r = run_sweep(p, s, o);
    } catch (...) {
        if (!folder_existed && world_rank() == 0 && std::filesystem::is_empty(o.checkpoint_dir, ec) && !ec)
            std::filesystem::remove(o.checkpoint_dir, ec);
        throw;
    }
    progress.done();
    const bool root = world_rank() == 0;
    if (r.complete && root) {
        write_sweep(a.output, a.file, s, o, r, accuracy);
        if (!a.keep_points) std::filesystem::remove_all(o.checkpoint_dir);
    }
    if (!root) return 0;
    if (a.json) {
        print_json({{"file", a.file},
                    {"output", r.complete ? nlohmann::json(a.output) : nlohmann::json(nullptr)},
                    {"complete", r.complete},
                    {"perturbation", to_string(o.perturbation.kind)},
                    {"mode", o.perturbation.kind == PerturbationKind::mode ? o.perturbation.mode : 0},
                    {"alpha", o.md.law.alpha},
                    {"sides", to_string(o.md.law.sides)},
                    {"n", p.size()},
                    {"n_mobile", p.mobile_count()},
                    {"energies", r.energy_per_particle.size()},
                    {"computed", r.computed},
                    {"resumed", r.resumed},
                    {"ranks", world_size()},
                    {"E_c", finite_or_null(r.E_c)},
                    {"E_c_bracket", {finite_or_null(r.E_c_bracket[0]), finite_or_null(r.E_c_bracket[1])}},
                    {"E_1", finite_or_null(r.E_1)},
                    {"bisection_runs", r.bisection_runs},
                    {"contacts_initial", r.contacts_initial},
                    {"timestep", r.timestep},
                    {"steps", r.steps},
                    {"seconds", r.seconds},
                    {"ns_per_particle_step", r.ns_per_particle_step}});
        return 0;
    }
    if (!r.complete) {
        std::printf("stopped after %zu new points (%zu resumed); finished points are in %s, rerun with --resume\n",
                    r.computed, r.resumed, o.checkpoint_dir.c_str());
        return 0;
    }
    std::printf("wrote %s: %zu energies %.2e..%.2e (%zu computed, %zu resumed) on %d ranks, %.2f s\n", a.output.c_str(),
                r.energy_per_particle.size(), o.energy_min, o.energy_max, r.computed, r.resumed, world_size(),
                r.seconds);
    std::printf(
        "  per mobile disk: E_c/N = %.4e (%zu bisection runs), E_1/N = %.4e, %zu steps per point, %.2f "
        "ns/particle-step\n",
        r.E_c, r.bisection_runs, r.E_1, r.steps, r.ns_per_particle_step);
    return 0;
}

Registrar reg(
    "sweep", "Sweep a perturbation over a log grid of E/N: heat map of D(omega^v), N_c(E), E_c, E_1",
    [](CLI::App& app) -> std::function<int()> {
        auto a = std::make_shared<SweepArgs>();
        add_perturbation_options(app, *a, false);
        app.add_option("--energies", a->energies,
                       "LO:HI:COUNT log grid of E/N per mobile disk (default 1e-16:1e-6:40)");
        add_run_options(app, *a);
        app.add_option("--output,-o", a->output, "output file (HDF5, layout in data/README.md)");
        app.add_flag("--resume", a->resume, "reuse finished points from the checkpoint folder");
        app.add_option("--checkpoints", a->checkpoints, "checkpoint folder (default OUTPUT.points)");
        app.add_flag("--keep-points", a->keep_points, "keep the checkpoint folder after success");
        app.add_option(
               "--stop-after", a->stop_after,
               "compute at most K new points per rank, then stop (staged runs; finish with --resume); 0: no limit")
            ->check(count_in(0, 1'000'000'000));
        app.add_option("--bisection-tolerance", a->bisection,
                       "relative bracket width for E_c, 0 = grid only, else >= 2.2e-13; --accuracy fast sets "
                           + format_number(accuracy_settings(Accuracy::fast).bisection_tolerance) + ", paper "
                           + format_number(accuracy_settings(Accuracy::paper).bisection_tolerance))
            ->check(nonnegative_number())
            ->capture_default_str()
            ->each([a](const std::string&) { a->bisection_given = true; });
        add_accuracy_option(app, a->accuracy, "--dt-fraction, --periods, --segment-periods and --bisection-tolerance",
                            sweep_outputs);
        return [a] { return run_sweep_command(*a); };
    });

}  // namespace
}  // namespace jamvib::cli
