#pragma once
// Shared by `jamvib plan` and `jamvib run`: output directory and figure scripts.
#include <cstdlib>
#include <filesystem>
#include <string>

#include "cli_config.hpp"
#include "jamvib/accuracy.hpp"
#include "jamvib/scene.hpp"

namespace jamvib::cli {

/// --accuracy LEVEL of `run` and `plan`: replaces the scene's [accuracy] table (the command
/// line wins over the file); empty keeps the scene's.
inline void apply_accuracy_flag(Scene& scene, const std::string& level) {
    if (level.empty()) return;
    SceneAccuracy a;
    a.preset = parse_accuracy(level);
    a.source = "--accuracy";
    scene.accuracy = a;
}

/// The scene outputs whose expected errors the --accuracy help of `run` and `plan` lists.
inline const std::vector<AccuracyOutput>& scene_accuracy_outputs() {
    static const std::vector<AccuracyOutput> outputs{AccuracyOutput::pressure, AccuracyOutput::frequencies,
                                                     AccuracyOutput::vacf_dos, AccuracyOutput::critical_energy};
    return outputs;
}

/// --output-dir, or jamvib-out/<scene name>[-full] in the working directory.
inline std::string scene_output_dir(const Scene& scene, const std::string& given) {
    if (!given.empty()) return given;
    return (std::filesystem::path("jamvib-out") / (scene.name + (scene.full ? "-full" : ""))).string();
}

/// The figure scripts: $JAMVIB_PLOT_DIR; else, for an installed executable, its prefix's
/// share/jamvib/plot; else apps/plot found above the scene file or the executable (a source
/// checkout or its build tree); empty if none.
inline std::string find_plot_dir(const Scene& scene) {
    if (const char* env = std::getenv("JAMVIB_PLOT_DIR")) return env;
    std::error_code ec;
    const std::filesystem::path exe_dir = std::filesystem::read_symlink("/proc/self/exe", ec).parent_path();
    // An installed executable uses its own prefix's script only, never one of a checkout
    // that happens to lie above it.
    const auto installed = (exe_dir / JAMVIB_CLI_DATA_FROM_BIN).lexically_normal();
    if (!exe_dir.empty() && std::filesystem::is_directory(installed / "scenes", ec))
        return std::filesystem::is_regular_file(installed / "plot" / "jamvib_plot.py", ec)
                   ? (installed / "plot").string()
                   : std::string();
    for (std::filesystem::path start : {std::filesystem::absolute(scene.directory, ec), exe_dir}) {
        for (auto p = start; !p.empty(); p = p.parent_path()) {
            if (std::filesystem::exists(p / "apps" / "plot" / "jamvib_plot.py")) return (p / "apps" / "plot").string();
            if (p == p.parent_path()) break;
        }
    }
    return {};
}

/// The interpreter for the figure script: $JAMVIB_PYTHON, else the one found at configure
/// time (with numpy, h5py and matplotlib); empty if none.
inline std::string find_plot_python() {
    if (const char* env = std::getenv("JAMVIB_PYTHON"); env && *env) return env;
    return JAMVIB_CLI_PYTHON;
}

}  // namespace jamvib::cli
