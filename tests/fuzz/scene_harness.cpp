#include "fuzz/scene_harness.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <new>

#include "jamvib/error.hpp"
#include "jamvib/scene.hpp"

namespace jamvib::fuzz {

namespace {

[[noreturn]] void broken(const std::string& source, const std::string& what) {
    std::fprintf(stderr, "fuzz: %s: %s\n", source.c_str(), what.c_str());
    std::fflush(stderr);
    std::abort();
}

bool inside(const std::string& path, const std::string& dir) {
    const std::string p = std::filesystem::path(path).lexically_normal().string();
    const std::string d = std::filesystem::path(dir).lexically_normal().string();
    return p.size() > d.size() + 1 && p.compare(0, d.size(), d) == 0 && p[d.size()] == '/';
}

void check_plan(const std::string& source, const Scene& scene, const Plan& plan, const std::string& output_dir) {
    if (plan.stages.empty()) broken(source, "accepted with an empty plan");
    for (std::size_t i = 0; i < plan.stages.size(); ++i) {
        const Stage& s = plan.stages[i];
        for (std::size_t in : s.inputs)
            if (in >= i)
                broken(source,
                       "stage " + std::to_string(i) + " reads stage " + std::to_string(in) + ", not run before it");
        if (s.cached) broken(source, "stage '" + s.label + "' is cached in an empty output directory");
        if (!inside(s.cache_path, output_dir))
            broken(source, "stage '" + s.label + "' writes '" + s.cache_path + "', outside the output directory");
    }
    if (!inside(plan.result_path, output_dir))
        broken(source, "the result file '" + plan.result_path + "' is outside the output directory");
    if (scene.law_list().empty()) broken(source, "accepted with no pair law");
}

enum class Step { parsed, planned, refused };

// One profile: parse, then plan what parsed. A refusal must be an input error naming the source.
Step one_profile(const std::string& text, const std::string& source, const std::string& directory,
                 const std::string& output_dir, bool full) {
    Step step = Step::refused;
    try {
        const Scene scene = parse_scene(text, source, directory, full);
        step = Step::parsed;
        const Plan plan = make_plan(scene, output_dir);
        check_plan(source, scene, plan, output_dir);
        return Step::planned;
    } catch (const Error& e) {
        const std::string msg = e.what();
        if (e.kind() != ErrorKind::input) broken(source, "an error that is not an input error: " + msg);
        if (msg.rfind(source + ":", 0) != 0) broken(source, "a message that does not start with the source: " + msg);
    } catch (const std::bad_alloc&) {
        broken(source, std::string("std::bad_alloc while ") + (step == Step::parsed ? "planning" : "parsing")
                           + (full ? " (full)" : " (quick)") + ": an allocation the scene's size does not justify");
    } catch (const std::exception& e) {
        broken(source, std::string("exception other than jamvib::Error: ") + e.what());
    } catch (...) {
        broken(source, "non-standard exception");
    }
    return step;
}

}  // namespace

SceneOutcome parse_and_check(const std::string& text, const std::string& source, const std::string& directory,
                             const std::string& output_dir) {
    const Step quick = one_profile(text, source, directory, output_dir, false);
    const Step full = one_profile(text, source, directory, output_dir, true);
    // [full] is validated in both profiles, so a scene the quick profile reads, the full one reads too.
    if (quick != Step::refused && full == Step::refused) broken(source, "read quick, refused with [full] applied");
    return quick == Step::planned ? SceneOutcome::accepted : SceneOutcome::refused;
}

}  // namespace jamvib::fuzz
