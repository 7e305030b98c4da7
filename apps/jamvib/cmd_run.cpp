// jamvib run SCENE: runs every stage of the scene's plan that is not cached.
#include <cstdio>

#include "command.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/scene.hpp"
#include "scene_cli.hpp"

namespace jamvib::cli {
namespace {

struct RunArgs {
    std::string scene, output_dir;
    bool full = false, json = false, no_figures = false;
};

int run_scene_command(const RunArgs& a) {
    Scene scene = read_scene(a.scene, a.full);
    if (a.no_figures) scene.output.figures = false;
    Plan plan = make_plan(scene, scene_output_dir(scene, a.output_dir));
    RunOptions o;
    o.plot_dir = find_plot_dir(scene);
    Progress progress("run " + scene.name);
    o.progress = [&](std::size_t i, std::size_t n, const std::string& label) {
        progress.update("[" + std::to_string(i + 1) + "/" + std::to_string(n) + "] " + label, double(i) / double(n));
    };
    if (world_rank() != 0) o.progress = nullptr;
    RunReport r = run_plan(scene, plan, o);
    progress.done();
    // Stages ran on several ranks: count them all; only rank 0 reports.
    r.stages_run = std::size_t(allreduce_sum(double(r.stages_run)) + 0.5);
    r.stages_cached = plan.stages.size() > r.stages_run ? plan.stages.size() - r.stages_run : 0;
    if (world_rank() != 0) return 0;
    if (a.json) {
        print_json({{"scene", scene.name}, {"profile", scene.full ? "full" : "quick"}, {"output_dir", plan.output_dir},
                    {"stages_run", r.stages_run}, {"stages_cached", r.stages_cached}, {"seconds", r.seconds},
                    {"outputs", r.outputs}, {"figures", !o.plot_dir.empty() && scene.output.figures}});
    } else {
        std::printf("scene %s: %zu stages run, %zu cached, %.2f s\n", scene.name.c_str(), r.stages_run, r.stages_cached,
                    r.seconds);
        for (const auto& out : r.outputs) std::printf("  %s\n", out.c_str());
        if (o.plot_dir.empty() && scene.output.figures)
            std::printf("  (figure scripts not found: set JAMVIB_PLOT_DIR to apps/plot)\n");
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
                  app.add_flag("--json", a->json, "print a one-line JSON summary");
                  return [a] { return run_scene_command(*a); };
              });

}  // namespace
}  // namespace jamvib::cli
