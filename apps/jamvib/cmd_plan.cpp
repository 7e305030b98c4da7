// jamvib plan SCENE: the stages a scene needs, why, and which are already cached.
#include <cstdio>

#include <cmath>

#include "accuracy_cli.hpp"
#include "checks.hpp"
#include "command.hpp"
#include "jamvib/scene.hpp"
#include "scene_cli.hpp"

namespace jamvib::cli {
namespace {

struct PlanArgs {
    std::string scene, output_dir, accuracy;
    bool full = false, json = false, verbose = false;
};

int run_plan_command(const PlanArgs& a) {
    if (!a.output_dir.empty()) check_directory_option(a.output_dir, "--output-dir");
    Scene scene = read_scene(a.scene, a.full);
    apply_accuracy_flag(scene, a.accuracy);
    const Plan plan = make_plan(scene, scene_output_dir(scene, a.output_dir));
    const AccuracySettings& acc = accuracy_settings(plan.accuracy.level);
    const nlohmann::json settings = {{"delta_phi_tolerance", acc.delta_phi_tolerance},
                                     {"relative_force_tolerance", acc.relative_force_tolerance},
                                     {"extended_precision", acc.extended_precision},
                                     {"eigensolver_tolerance", acc.eigensolver_tolerance},
                                     {"dt_fraction", acc.dt_fraction},
                                     {"periods", acc.periods},
                                     {"segment_periods", acc.segment_periods},
                                     {"bisection_tolerance", acc.bisection_tolerance}};
    if (a.json) {
        nlohmann::json stages = nlohmann::json::array();
        for (const auto& s : plan.stages)
            stages.push_back({{"kind", to_string(s.kind)},
                              {"label", s.label},
                              {"reason", s.reason},
                              {"key", s.key},
                              {"cached", s.cached},
                              {"predicted_seconds", s.predicted_seconds},
                              {"cache_path", s.cache_path},
                              {"inputs", s.inputs}});
        print_json({{"scene", scene.name},
                    {"profile", scene.full ? "full" : "quick"},
                    {"output_dir", plan.output_dir},
                    {"result", plan.result_path},
                    {"stages", stages},
                    {"accuracy",
                     {{"level", to_string(plan.accuracy.level)},
                      {"reason", plan.accuracy.reason},
                      {"headline", to_string(plan.accuracy.headline)},
                      {"expected_error", plan.accuracy.expected_error},
                      {"target", std::isfinite(plan.accuracy.target) ? nlohmann::json(plan.accuracy.target)
                                                                     : nlohmann::json(nullptr)},
                      {"settings", settings}}},
                    {"predicted_seconds", plan.predicted_seconds},
                    {"to_run", plan.stages.size() - plan.cached_count()},
                    {"cached", plan.cached_count()}});
        return 0;
    }
    std::printf("scene %s (%s): %s\n", scene.name.c_str(), scene.full ? "full" : "quick", scene.description.c_str());
    std::printf("output %s\n", plan.output_dir.c_str());
    std::printf("accuracy %s (%s)\n", to_string(plan.accuracy.level).c_str(), plan.accuracy.reason.c_str());
    std::printf(
        "  settings: delta_phi tolerance %g, force tolerance %g%s, eigensolver tolerance %g, dt = "
        "2pi/omega_max / %g, periods %g, segment %g (a scene's own periods and segment_periods win), "
        "bisection %g\n",
        acc.delta_phi_tolerance, acc.relative_force_tolerance, acc.extended_precision ? " + extended precision" : "",
        acc.eigensolver_tolerance, 1 / acc.dt_fraction, acc.periods, acc.segment_periods, acc.bisection_tolerance);
    std::printf(
        "  expected relative error of %s: %g%s\n", to_string(plan.accuracy.headline).c_str(),
        plan.accuracy.expected_error,
        std::isfinite(plan.accuracy.target) ? (" (target " + format_number(plan.accuracy.target) + ")").c_str() : "");
    std::printf("  predicted time of the stages to run: %.3g s (one idle core)\n", plan.predicted_seconds);
    // Group identical kinds so an 800-packing plan stays readable; -v lists every stage.
    for (std::size_t i = 0; i < plan.stages.size(); ++i) {
        const Stage& s = plan.stages[i];
        if (!a.verbose) {
            std::size_t j = i, cached = 0;
            while (j < plan.stages.size() && plan.stages[j].kind == s.kind) cached += plan.stages[j++].cached;
            const std::size_t n = j - i;
            if (n > 3) {
                std::printf("  %-10s x%-5zu %s .. %s\n             why: %s\n             %zu cached, %zu to run\n",
                            to_string(s.kind).c_str(), n, s.label.c_str(), plan.stages[j - 1].label.c_str(),
                            s.reason.c_str(), cached, n - cached);
                i = j - 1;
                continue;
            }
        }
        std::printf("  %-10s %s  [%s]\n             why: %s\n", to_string(s.kind).c_str(), s.label.c_str(),
                    s.cached ? "cached" : "run", s.reason.c_str());
    }
    std::printf("%zu stages: %zu cached, %zu to run\n", plan.stages.size(), plan.cached_count(),
                plan.stages.size() - plan.cached_count());
    return 0;
}

Registrar reg("plan", "Print the stages a scene needs, why each runs, and which are cached",
              [](CLI::App& app) -> std::function<int()> {
                  auto a = std::make_shared<PlanArgs>();
                  app.add_option("scene", a->scene, "scene file (TOML)")->required();
                  app.add_option("--output-dir", a->output_dir, "results directory (default jamvib-out/<name>)");
                  app.add_flag("--full", a->full, "apply the scene's [full] table (the paper's statistics)");
                  app.add_flag("-v,--verbose", a->verbose, "list every stage");
                  add_accuracy_option(app, a->accuracy,
                                      "the settings planned, replacing the scene's [accuracy] table (as run does)",
                                      scene_accuracy_outputs());
                  app.add_flag("--json", a->json, "print the plan as one JSON object");
                  return [a] { return run_plan_command(*a); };
              });

}  // namespace
}  // namespace jamvib::cli
