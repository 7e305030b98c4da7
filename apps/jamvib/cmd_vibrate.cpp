// jamvib vibrate: perturb an MS packing, integrate at constant energy, measure the response.
#include <cstdio>
#include <optional>

#include "checks.hpp"
#include "command.hpp"
#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "io/trajectory.hpp"
#include "jamvib/io.hpp"
#include "jamvib/md.hpp"
#include "jamvib/parallel.hpp"
#include "md_common.hpp"

namespace jamvib::cli {
namespace {

struct VibrateArgs : MdArgs {
    double energy = 0;
    std::string observe = "vacf,covariance,contacts";
    std::string output;
    std::size_t trajectory = 0;  // frame interval in steps, 0 = no trajectory
};

// The run's results, into the open output file (which may already hold the trajectory).
void write_vibration(h5::File& f, const std::string& source, const Spectrum& s, const MdResult& r,
                     std::size_t trajectory_every, const AccuracySettings& accuracy) {
    {
        const auto vec = [](const std::vector<double>& v) { return std::vector<hsize_t>{hsize_t(v.size())}; };
        f.make_group("/modes");
        f.write("/modes/frequencies", s.frequencies, vec(s.frequencies), h5md::unit::frequency);
        if (r.observed.vacf) {
            f.make_group("/vacf");
            f.write("/vacf/omega", r.vacf_omega, vec(r.vacf_omega), h5md::unit::frequency);
            f.write("/vacf/density", r.vacf_density, vec(r.vacf_density), h5md::unit::per_frequency);
            f.write_attribute("/vacf", "segments", std::int64_t(r.vacf_segments));
            f.write_attribute("/vacf", "resolution", r.vacf_resolution);
        }
        if (r.observed.covariance) {
            f.make_group("/covariance");
            f.write("/covariance/frequencies", r.covariance_frequencies, vec(r.covariance_frequencies),
                    h5md::unit::frequency);
            f.write("/covariance/eigenvalues", r.covariance_eigenvalues, vec(r.covariance_eigenvalues),
                    h5md::unit::mass_length2);
        }
        if (r.observed.contacts) {
            f.make_group("/contacts");
            f.write("/contacts/mean", std::vector<double>{r.contacts_mean}, {1}, h5md::unit::dimensionless);
            f.write("/contacts/initial", std::vector<std::int64_t>{std::int64_t(r.contacts_initial)}, {1});
            f.write("/contacts/missing_mean", std::vector<double>{r.contacts_missing_mean}, {1},
                    h5md::unit::dimensionless);
            f.write("/contacts/min_reference", std::vector<std::int64_t>{std::int64_t(r.contacts_min_reference)}, {1});
        }
        f.write_attribute("/", "source", source);
        f.write_attribute("/", "perturbation", to_string(r.perturbation.kind));
        f.write_attribute("/", "mode",
                          std::int64_t(r.perturbation.kind == PerturbationKind::mode ? r.perturbation.mode : 0));
        f.write_attribute("/", "seed", std::int64_t(r.perturbation.seed));
        f.write_attribute("/", "energy_per_particle", r.perturbation.energy_per_particle);  // per mobile disk
        f.write_attribute("/", "n_mobile", std::int64_t(r.mobile_disks));
        f.write_attribute("/", "alpha", r.law.alpha);
        f.write_attribute("/", "sides", to_string(r.law.sides));
        f.write_attribute("/", "timestep", r.timestep);
        f.write_attribute("/", "steps", std::int64_t(r.steps));
        f.write_attribute("/", "observed_from_step", std::int64_t(r.observed_from_step));
        f.write_attribute("/", "sample_interval_steps", std::int64_t(r.sample_interval_steps));
        f.write_attribute("/", "omega_1", r.omega_1);
        f.write_attribute("/", "omega_max", r.omega_max);
        f.write_attribute("/", "energy_drift", r.energy.drift);
        f.write_attribute("/", "energy_plain_drift", r.energy.plain_drift);
        f.write_attribute("/", "energy_fluctuation", r.energy.fluctuation);
        f.write_attribute("/", "kinetic_temperature", r.kinetic_temperature);
        f.write_attribute("/", "ns_per_particle_step", r.ns_per_particle_step);
        f.write_attribute("/", "observers", r.observed.to_string());
        // Which spectrum the run used (md.hpp, VibrationSpectrumRequest): every mode, or the
        // lowest spectrum_modes (all-modes kick and covariance restricted to them).
        f.write_attribute("/", "spectrum_complete", std::int64_t(r.spectrum_complete ? 1 : 0));
        f.write_attribute("/", "spectrum_modes", std::int64_t(r.spectrum_modes));
        f.write_attribute("/", "spectrum_solver", s.solver);
        f.write_attribute("/", "trajectory_every", std::int64_t(trajectory_every));
        write_accuracy_attributes(f, accuracy, md_accuracy_outputs());
    }
}

int run_vibrate(const VibrateArgs& a) {
    // One trajectory is serial work: under mpirun rank 0 runs it and the other ranks wait
    // (main agrees on the outcome, so an error is still reported once and ends every rank).
    if (world_rank() != 0) return 0;
    JAMVIB_VERIFY(!a.output.empty(), "vibrate: --output FILE is required");
    const auto check = check_output(a.output, {a.file});  // before the run
    const Packing p = read_packing(a.file);
    Perturbation pert = md_perturbation(a, true, "vibrate");
    pert.energy_per_particle = a.energy;
    MdOptions o = md_options(p, a);
    o.observe = ObserverSelection::parse(a.observe);
    Progress progress("vibrate");
    o.progress = [&](double f) { progress.update("integrating", f); };
    progress.update("eigenmodes", 0.0);
    const Spectrum s = vibration_spectrum(p, o.law, spectrum_request(a, pert, o.observe));
    JAMVIB_VERIFY(s.size() > 0,
                  "vibrate: " + a.file + " has no non-trivial modes (all disks rattlers or fixed, or N <= 3)");
    JAMVIB_VERIFY(pert.kind != PerturbationKind::mode || pert.mode <= s.size(),
                  "--mode " + std::to_string(pert.mode) + " is outside 1.." + std::to_string(s.size())
                      + " (the non-trivial modes of " + a.file + ")");
    // The spectrum was the last PETSc work, and the output below is streamed from the start.
    refuse_unused_petsc_options(OptionRanks::this_rank);  // the other ranks wait: rank 0's reads are all
    // The output is written from the start when it streams the trajectory, always under a
    // temporary name (AtomicOutput): a run that fails or is killed leaves nothing at a.output.
    AtomicOutput out(a.output);
    h5::File f = h5md::create_file(out.temporary_path());
    std::optional<h5md::TrajectoryWriter> trajectory;
    if (a.trajectory > 0) {
        trajectory.emplace(f, p);
        o.trajectory_every = a.trajectory;
        o.trajectory = [&](const TrajectoryFrame& frame) { trajectory->append(frame); };
    }
    const MdResult r = run_vibration(p, s, pert, o);
    progress.done();
    write_vibration(f, a.file, s, r, a.trajectory, md_accuracy(a));
    const std::size_t frames = trajectory ? trajectory->frames() : 0;
    trajectory.reset();  // its datasets are closed before the file
    f.close();
    out.commit();
    if (a.json) {
        nlohmann::json j{{"file", a.file},
                         {"output", a.output},
                         {"perturbation", to_string(pert.kind)},
                         {"mode", pert.kind == PerturbationKind::mode ? pert.mode : 0},
                         {"energy_per_particle", pert.energy_per_particle},
                         {"n_mobile", p.mobile_count()},
                         {"alpha", r.law.alpha},
                         {"sides", to_string(r.law.sides)},
                         {"n", p.size()},
                         {"timestep", r.timestep},
                         {"steps", r.steps},
                         {"omega_1", r.omega_1},
                         {"omega_max", r.omega_max},
                         {"energy_drift", r.energy.drift},
                         {"energy_plain_drift", r.energy.plain_drift},
                         {"energy_fluctuation", r.energy.fluctuation},
                         {"kinetic_temperature", r.kinetic_temperature},
                         {"rebuilds", r.rebuilds},
                         {"seconds", r.seconds},
                         {"ns_per_particle_step", r.ns_per_particle_step},
                         {"observers", r.observed.to_string()},
                         {"spectrum_complete", r.spectrum_complete},
                         {"spectrum_modes", r.spectrum_modes},
                         {"spectrum_solver", s.solver},
                         {"trajectory_every", a.trajectory},
                         {"trajectory_frames", frames}};
        if (r.observed.contacts) {
            j["contacts_initial"] = r.contacts_initial;
            j["contacts_mean"] = r.contacts_mean;
            j["contacts_missing_mean"] = r.contacts_missing_mean;
            j["contact_broken"] = r.contact_broken;
        }
        if (r.observed.vacf) {
            j["vacf_resolution"] = r.vacf_resolution;
            j["vacf_segments"] = r.vacf_segments;
            if (pert.kind == PerturbationKind::mode) {
                const double w = s.frequencies[pert.mode - 1];
                j["omega_mode"] = w;
                j["weight_at_mode"] = spectral_weight(r.vacf_omega, r.vacf_density, w, 3 * r.vacf_resolution);
            }
        }
        print_json(j);
        return 0;
    }
    std::printf("wrote %s: %s perturbation, E/N = %.3e per mobile disk (N = %zu), alpha = %g, %s-sided\n",
                a.output.c_str(), to_string(pert.kind).c_str(), pert.energy_per_particle, p.mobile_count(), r.law.alpha,
                to_string(r.law.sides).c_str());
    std::printf("  %zu steps of dt = %.4g (omega_1 = %.5g, omega_max = %.5g), %.3f s, %.2f ns/particle-step\n", r.steps,
                r.timestep, r.omega_1, r.omega_max, r.seconds, r.ns_per_particle_step);
    if (a.trajectory > 0)
        std::printf("  trajectory: %zu frames (every %zu steps) in %s:/particles/all\n", frames, a.trajectory,
                    a.output.c_str());
    if (!r.spectrum_complete)
        std::printf("  spectrum: the lowest %zu modes (%s); omega_max from the Lanczos k_max estimate%s%s\n",
                    r.spectrum_modes, s.solver.c_str(),
                    pert.kind == PerturbationKind::all_modes ? "; the kick superposes these modes" : "",
                    r.observed.covariance ? "; covariance projected on them" : "");
    std::printf("  energy drift %.2e, fluctuation %.2e, T = %.3e\n", r.energy.drift, r.energy.fluctuation,
                r.kinetic_temperature);
    if (r.observed.contacts)
        std::printf("  contacts: initial %zu, mean %.3f, missing %.3f%s\n", r.contacts_initial, r.contacts_mean,
                    r.contacts_missing_mean, r.contact_broken ? " (a contact broke)" : "");
    return 0;
}

Registrar reg("vibrate",
              "Perturb a packing and integrate at constant energy (VACF, covariance, contacts). Under mpirun the "
              "run is done once, by rank 0 (one trajectory is serial; use sweep to spread energies over ranks)",
              [](CLI::App& app) -> std::function<int()> {
                  auto a = std::make_shared<VibrateArgs>();
                  add_perturbation_options(app, *a, true);
                  app.add_option("--energy", a->energy,
                                 "perturbation energy per mobile disk E/N (fixed disks not counted)")
                      ->required()
                      ->check(positive_number());
                  add_run_options(app, *a);
                  add_accuracy_option(app, a->accuracy, "--dt-fraction, --periods and --segment-periods",
                                      md_accuracy_outputs());
                  app.add_option("--observe", a->observe, "vacf,covariance,contacts (any subset) or none");

                  app.add_option("--output,-o", a->output, "output file (HDF5, layout in data/README.md)");
                  app.add_option("--trajectory", a->trajectory,
                                 "also write the trajectory into the output file: positions (unwrapped) and "
                                 "velocities every EVERY steps, at step 0 and at the last step (H5MD "
                                 "/particles/all/{position,velocity}/{value,step,time}); frames = steps/EVERY + 2 "
                                 "at most, each 32 N bytes before compression (default: none)")
                      ->check(count_in(1, 1'000'000'000'000ULL))
                      ->type_name("EVERY");
                  return [a] { return run_vibrate(*a); };
              });

}  // namespace
}  // namespace jamvib::cli
