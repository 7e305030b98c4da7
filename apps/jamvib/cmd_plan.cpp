// jamvib plan SCENE: the stages a scene needs, why, and which are already cached.
#include <cstdio>

#include "checks.hpp"
#include "command.hpp"
#include "jamvib/scene.hpp"
#include "scene_cli.hpp"

namespace jamvib::cli {
namespace {

struct PlanArgs {
    std::string scene, output_dir;
    bool full = false, json = false, verbose = false;
};

int run_plan_command(const PlanArgs& a) {
    if (!a.output_dir.empty()) check_directory_option(a.output_dir, "--output-dir");
    const Scene scene = read_scene(a.scene, a.full);
    const Plan plan = make_plan(scene, scene_output_dir(scene, a.output_dir));
    if (a.json) {
        nlohmann::json stages = nlohmann::json::array();
        for (const auto& s : plan.stages)
            stages.push_back({{"kind", to_string(s.kind)},
                              {"label", s.label},
                              {"reason", s.reason},
                              {"key", s.key},
                              {"cached", s.cached},
                              {"cache_path", s.cache_path},
                              {"inputs", s.inputs}});
        print_json({{"scene", scene.name},
                    {"profile", scene.full ? "full" : "quick"},
                    {"output_dir", plan.output_dir},
                    {"result", plan.result_path},
                    {"stages", stages},
                    {"to_run", plan.stages.size() - plan.cached_count()},
                    {"cached", plan.cached_count()}});
        return 0;
    }
    std::printf("scene %s (%s): %s\n", scene.name.c_str(), scene.full ? "full" : "quick", scene.description.c_str());
    std::printf("output %s\n", plan.output_dir.c_str());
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
                  app.add_flag("--json", a->json, "print the plan as one JSON object");
                  return [a] { return run_plan_command(*a); };
              });

}  // namespace
}  // namespace jamvib::cli
