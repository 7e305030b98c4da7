#pragma once
// Shared by `jamvib plan` and `jamvib run`: output directory and figure scripts.
#include <cstdlib>
#include <filesystem>
#include <string>

#include "jamvib/scene.hpp"

namespace jamvib::cli {

/// --output-dir, or jamvib-out/<scene name>[-full] in the working directory.
inline std::string scene_output_dir(const Scene& scene, const std::string& given) {
    if (!given.empty()) return given;
    return (std::filesystem::path("jamvib-out") / (scene.name + (scene.full ? "-full" : ""))).string();
}

/// The figure scripts: $JAMVIB_PLOT_DIR, else apps/plot found above the scene file or the
/// executable (a source checkout); empty if none.
inline std::string find_plot_dir(const Scene& scene) {
    if (const char* env = std::getenv("JAMVIB_PLOT_DIR")) return env;
    std::error_code ec;
    for (std::filesystem::path start :
         {std::filesystem::absolute(scene.directory, ec), std::filesystem::read_symlink("/proc/self/exe", ec).parent_path()}) {
        for (auto p = start; !p.empty(); p = p.parent_path()) {
            if (std::filesystem::exists(p / "apps" / "plot" / "jamvib_plot.py")) return (p / "apps" / "plot").string();
            if (p == p.parent_path()) break;
        }
    }
    return {};
}

}  // namespace jamvib::cli
