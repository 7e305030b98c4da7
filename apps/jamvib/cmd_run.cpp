// jamvib run SCENE: runs every stage of the scene's plan that is not cached.
#include <unistd.h>

#include <cmath>
#include <cstdio>

#include "accuracy_cli.hpp"
#include "checks.hpp"
#include "command.hpp"
#include "io/h5file.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/peaks.hpp"
#include "jamvib/scene.hpp"
#include "scene_cli.hpp"

namespace jamvib::cli {
namespace {

struct RunArgs {
    std::string scene, output_dir, accuracy;
    bool full = false, json = false, no_figures = false;
};

/// The labelled peaks of every MD run in the result file (groups listed in its
/// `peak_groups` attribute): one entry per run with at least one peak, each peak with its
/// label kind, the integers of n1·ω_mode1 + sign·n2·ω_mode2 and the ω_l they refer to.
// Generated seeds of the ensemble whose jamming did not converge (replaced by spare seeds),
// over every delta_phi, as the result file counts them (this run's and cached stages alike).
std::int64_t seeds_failed_jamming(const std::string& result_path) {
    const h5::File f = h5::File::open_read(result_path);
    if (!f.exists("/packings_failed_jamming")) return 0;
    std::int64_t n = 0;
    for (std::int64_t c : f.read_int64("/packings_failed_jamming")) n += c;
    return n;
}

nlohmann::json peaks_json(const std::string& result_path) {
    nlohmann::json out = nlohmann::json::array();
    const h5::File f = h5::File::open_read(result_path);
    if (!f.has_attribute("/", "peak_groups")) return out;
    auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
    for (const std::string& pg : f.read_attribute_strings("/", "peak_groups")) {
        const auto freq = f.read_double(pg + "/frequency");
        if (freq.empty()) continue;
        // pg = <md group>/peaks/<run index>; the eigenfrequencies live in the md group.
        const std::string group = pg.substr(0, pg.rfind("/peaks/"));
        const auto omega = f.read_double(group + "/eigenfrequencies");
        const auto height = f.read_double(pg + "/height"), predicted = f.read_double(pg + "/predicted"),
                   error = f.read_double(pg + "/error"), width = f.read_double(pg + "/width"),
                   tolerance = f.read_double(pg + "/tolerance"),
                   measured = f.read_double(pg + "/fundamental_frequency");
        const auto order = f.read_int64(pg + "/order");
        const auto kind = f.read_int64(pg + "/kind"), n1 = f.read_int64(pg + "/n1"),
                   mode1 = f.read_int64(pg + "/mode1"), sign = f.read_int64(pg + "/sign"),
                   n2 = f.read_int64(pg + "/n2"), mode2 = f.read_int64(pg + "/mode2");
        const auto text = f.read_attribute_strings(pg, "labels");
        auto omega_of = [&](std::int64_t mode) {
            return mode >= 1 && std::size_t(mode) <= omega.size() ? nlohmann::json(omega[std::size_t(mode - 1)])
                                                                  : nlohmann::json(nullptr);
        };
        // The measured line Ω a harmonic or beat was predicted from (null: none measured).
        auto measured_of = [&](std::int64_t mode) {
            return mode >= 1 && std::size_t(mode) <= measured.size() ? number(measured[std::size_t(mode - 1)])
                                                                     : nlohmann::json(nullptr);
        };
        nlohmann::json list = nlohmann::json::array();
        for (std::size_t i = 0; i < freq.size(); ++i) {
            const auto k = static_cast<PeakKind>(kind[i]);
            nlohmann::json p = {{"frequency", freq[i]},
                                {"width", width[i]},
                                {"height", height[i]},
                                {"kind", to_string(k)},
                                {"label", i < text.size() ? text[i] : "?"}};
            if (k != PeakKind::unidentified) {
                p["order"] = order[i];
                p["n1"] = n1[i];
                p["mode1"] = mode1[i];
                p["omega_mode1"] = omega_of(mode1[i]);
                p["measured_mode1"] = measured_of(mode1[i]);
                if (k == PeakKind::beat) {
                    p["sign"] = sign[i];
                    p["n2"] = n2[i];
                    p["mode2"] = mode2[i];
                    p["omega_mode2"] = omega_of(mode2[i]);
                    p["measured_mode2"] = measured_of(mode2[i]);
                }
                p["predicted"] = number(predicted[i]);
                p["error"] = number(error[i]);
                p["tolerance"] = number(tolerance[i]);
            }
            list.push_back(p);
        }
        out.push_back({{"group", group},
                       {"run", std::stoul(pg.substr(pg.rfind('/') + 1))},
                       {"energy_per_particle", f.read_attribute_double(pg, "energy_per_particle")},
                       {"resolution", f.read_attribute_double(pg, "vacf_resolution")},
                       {"peaks", list}});
    }
    return out;
}

int run_scene_command(const RunArgs& a) {
    if (!a.output_dir.empty()) check_directory_option(a.output_dir, "--output-dir");
    Scene scene = read_scene(a.scene, a.full);
    if (a.no_figures) scene.output.figures = false;
    apply_accuracy_flag(scene, a.accuracy);
    Plan plan = make_plan(scene, scene_output_dir(scene, a.output_dir));
    RunOptions o;
    o.plot_dir = find_plot_dir(scene);
    o.python = find_plot_python();
    // A path given in JAMVIB_PYTHON must name a program, checked before any work is done.
    if (const char* env = std::getenv("JAMVIB_PYTHON"); env && *env && scene.output.figures
                                                        && std::string(env).find('/') != std::string::npos
                                                        && ::access(env, X_OK) != 0)
        input_error(std::string("JAMVIB_PYTHON: '") + env + "' is not an executable file");
    if (o.python.empty()) o.plot_dir.clear();  // no interpreter: the result file only
    Progress progress("run " + scene.name);
    o.progress = [&](std::size_t i, std::size_t n, const std::string& label) {
        progress.update("[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + label, double(i) / double(n));
    };
    if (world_rank() != 0) o.progress = nullptr;
    o.before_results = [] { refuse_unused_petsc_options(OptionRanks::every_rank); };
    RunReport r = run_plan(scene, plan, o);
    progress.done();
    // Stages ran on several ranks: count them all; only rank 0 reports.
    r.stages_run = std::size_t(allreduce_sum(double(r.stages_run)) + 0.5);
    r.stages_cached = plan.stages.size() > r.stages_run ? plan.stages.size() - r.stages_run : 0;
    if (world_rank() != 0) return 0;
    const std::int64_t unjammed = seeds_failed_jamming(plan.result_path);
    if (a.json) {
        print_json({{"scene", scene.name},
                    {"profile", scene.full ? "full" : "quick"},
                    {"output_dir", plan.output_dir},
                    {"stages_run", r.stages_run},
                    {"stages_cached", r.stages_cached},
                    {"accuracy", to_string(plan.accuracy.level)},
                    {"expected_error", {{to_string(plan.accuracy.headline), plan.accuracy.expected_error}}},
                    {"predicted_seconds", plan.predicted_seconds},
                    {"seconds", r.seconds},
                    {"seeds_failed_jamming", unjammed},
                    {"outputs", r.outputs},
                    {"figures", !o.plot_dir.empty() && scene.output.figures},
                    {"peaks", scene.peaks ? peaks_json(plan.result_path) : nlohmann::json::array()}});
    } else {
        std::printf("scene %s: %zu stages run, %zu cached, %.2f s\n", scene.name.c_str(), r.stages_run, r.stages_cached,
                    r.seconds);
        for (const auto& out : r.outputs) std::printf("  %s\n", out.c_str());
        if (unjammed > 0)
            std::printf("  %lld seed%s did not jam and %s replaced by spare seeds (/packings_failed_jamming)\n",
                        (long long)unjammed, unjammed == 1 ? "" : "s", unjammed == 1 ? "was" : "were");
        if (o.plot_dir.empty() && scene.output.figures)
            std::printf(o.python.empty() ? "  (no figures: no Python with numpy, h5py, matplotlib; set JAMVIB_PYTHON)\n"
                                         : "  (no figures: plot script not found; set JAMVIB_PLOT_DIR)\n");
    }
    return 0;
}

Registrar reg("run", "Run a scene: compute what it asks for, reusing every cached stage",
              [](CLI::App& app) -> std::function<int()> {
                  auto a = std::make_shared<RunArgs>();
                  app.add_option("scene", a->scene, "scene file (TOML)")->required();
                  app.add_option("--output-dir", a->output_dir, "results directory (default jamvib-out/<name>)");
                  app.add_flag("--full", a->full, "apply the scene's [full] table (the paper's statistics)");
                  app.add_flag("--no-figures", a->no_figures, "write the HDF5 result only");
                  add_accuracy_option(app, a->accuracy,
                                      "every stage's settings, replacing the scene's [accuracy] table (default: the "
                                      "scene's, else default); the scene's own periods and segment_periods win",
                                      scene_accuracy_outputs());
                  app.add_flag("--json", a->json, "print a one-line JSON summary");
                  return [a] { return run_scene_command(*a); };
              });

}  // namespace
}  // namespace jamvib::cli
