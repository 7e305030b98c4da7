// Scene validation (a corpus of broken scenes, each with its expected message) and the
// planner (which stages for which requests, cache hits after a rerun).
#include <gtest/gtest.h>

#include <unistd.h>
#include <filesystem>
#include <fstream>

#include <limits>

#include "jamvib/accuracy.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/models.hpp"
#include "jamvib/scene.hpp"

namespace jamvib {
namespace {

// CMake compiles with absolute source paths, so __FILE__ locates the corpus and data/.
const std::string here = std::filesystem::path(__FILE__).parent_path().string();
const std::string corpus = here + "/broken/";

struct Broken {
    const char* file;
    const char* expected;  // substring of the message, after "FILE:LINE:COLUMN: "
    int line;
};

TEST(SceneValidation, BrokenCorpusGivesFileLineAndKey) {
    const Broken cases[] = {
        {"unknown_key.toml", "[system] unknown key 'nn'", 5},
        {"wrong_type.toml", "[system] n: expected an integer, got a string", 5},
        {"out_of_range.toml", "[system] delta_phi: value 0.5 out of range [1e-09, 0.2]", 5},
        {"bad_choice.toml", "[system] kind: 'crystal' is not one of 'generate', 'files', 'three-disk'", 4},
        {"sweep_order.toml", "[sweep] energy_max: must be larger than energy_min", 7},
        {"bad_full.toml", "[system] count: value -3 out of range [1, 100000]", 6},
        {"angles_sum.toml", "[system] angles: bond angles must sum to 360 degrees", 5},
        {"bad_name.toml", "[scene] name: 'x y' must be 1-64 characters", 2},
        {"vibrate_no_energies.toml", "[vibrate] missing key 'energies'", 5},
        {"vibrate_both_energy_keys.toml", "[vibrate] missing_contacts: cannot be given with 'energies'", 7},
        {"missing_contacts_range.toml", "[vibrate] missing_contacts: value 0.99 out of range [0, 0.95]", 6},
        {"force_map_not_three_disk.toml", "[force_map] needs [system] kind = \"three-disk\"", 5},
        {"bad_sides.toml", "[law] sides: 'both' is not one of 'single', 'double'", 6},
        {"syntax.toml", "TOML syntax error", 3},
        {"missing_file.toml", "[system] files: packing file", 5},
        {"validate_accuracy.toml", "[accuracy] does not apply to [validate]", 1},
    };
    for (const Broken& c : cases) {
        const std::string path = corpus + c.file;
        try {
            (void)read_scene(path);
            ADD_FAILURE() << c.file << " was accepted";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::input) << c.file;
            const std::string msg = e.what();
            EXPECT_EQ(msg.rfind(path + ":" + std::to_string(c.line) + ":", 0), 0u) << c.file << ": " << msg;
            EXPECT_NE(msg.find(c.expected), std::string::npos) << c.file << ": " << msg;
        }
    }
}

TEST(SceneValidation, ShippedScenesAreValidInBothProfiles) {
    const std::string dir = here + "/../../../data/scenes";
    std::size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
        if (e.path().extension() != ".toml") continue;
        EXPECT_NO_THROW((void)read_scene(e.path().string(), false)) << e.path();
        EXPECT_NO_THROW((void)read_scene(e.path().string(), true)) << e.path();
        ++n;
    }
    EXPECT_GE(n, 5u);
}

TEST(SceneValidation, FullProfileOverridesDefaults) {
    const std::string text =
        "[scene]\nname = \"t\"\n[system]\nkind = \"generate\"\ncount = 2\n[full.system]\ncount = 800\n";
    EXPECT_EQ(parse_scene(text, "t.toml", ".", false).system.count, 2u);
    EXPECT_EQ(parse_scene(text, "t.toml", ".", true).system.count, 800u);
}

// The directories made by tmpdir() in this process, removed when it exits (ctest runs each
// test in a process of its own, so each leaves nothing behind in the temp directory).
struct ScratchDirectories {
    std::vector<std::filesystem::path> made;
    ~ScratchDirectories() {
        std::error_code ignored;
        for (const auto& p : made) std::filesystem::remove_all(p, ignored);
    }
};

std::string tmpdir(const std::string& name) {
    static ScratchDirectories directories;
    const auto p =
        std::filesystem::temp_directory_path() / ("jamvib-scene-test-" + name + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(p);
    std::filesystem::create_directories(p);
    directories.made.push_back(p);
    return p.string();
}

Scene scene_of(const std::string& body) { return parse_scene("[scene]\nname = \"t\"\n" + body, "t.toml", ".", false); }

TEST(Planner, DosOnlySceneRunsNoMd) {
    const Scene s = scene_of(
        "[system]\nkind = \"generate\"\nn = 16\ndelta_phi = [1e-3, 1e-2]\ncount = 3\n"
        "[law]\nalpha = [1.0, 1.5]\n[dos]\n[output]\nfigures = false\n");
    const Plan p = make_plan(s, tmpdir("dos"));
    EXPECT_EQ(p.count(Stage::Kind::packing), 6u);     // 2 Δφ × 3 seeds
    EXPECT_EQ(p.count(Stage::Kind::reminimize), 6u);  // Hertz shares each linear network
    EXPECT_EQ(p.count(Stage::Kind::modes), 12u);
    EXPECT_EQ(p.count(Stage::Kind::md), 0u);
    EXPECT_EQ(p.count(Stage::Kind::figures), 0u);
    for (const auto& st : p.stages)
        if (st.kind == Stage::Kind::modes) EXPECT_FALSE(st.vectors);  // no MD: eigenvalues only
}

TEST(Planner, ForceDistributionAloneNeedsNoModes) {
    const Scene s =
        scene_of("[system]\nkind = \"generate\"\nn = 16\n[force_distribution]\n[output]\nfigures = false\n");
    const Plan p = make_plan(s, tmpdir("pf"));
    EXPECT_EQ(p.count(Stage::Kind::modes), 0u);
    EXPECT_EQ(p.count(Stage::Kind::md), 0u);
}

TEST(Planner, CovarianceOnlyWhenRequestedAndDoubleSidedHasNoNeighbourSearch) {
    const Scene s = scene_of(
        "[system]\nkind = \"generate\"\nn = 16\n[law]\nsides = [\"single\", \"double\"]\n"
        "[sweep]\nenergy_min = 1e-14\nenergy_max = 1e-8\npoints = 3\nobserve = [\"vacf\"]\n"
        "[vibrate]\nenergies = [1e-10]\nobserve = [\"covariance\"]\nperturbation = \"random\"\n");
    const Plan p = make_plan(s, tmpdir("cov"));
    EXPECT_EQ(p.count(Stage::Kind::md), 2u * (3u + 1u));
    for (const auto& st : p.stages) {
        if (st.kind != Stage::Kind::md) continue;
        EXPECT_EQ(st.covariance, !st.is_sweep) << st.label;
        EXPECT_EQ(st.vacf, st.is_sweep) << st.label;
        EXPECT_EQ(st.reason.find("no neighbour search") != std::string::npos, st.law.sides == Sides::double_sided);
    }
    // Eigenvectors are needed by the sweep's mode perturbation.
    for (const auto& st : p.stages)
        if (st.kind == Stage::Kind::modes) EXPECT_TRUE(st.vectors);
    // Both laws act on the one packing (double-sided uses its reference network).
    EXPECT_EQ(p.count(Stage::Kind::packing), 1u);
}

TEST(Planner, KeysChangeWithInputsOnly) {
    const std::string base = "[system]\nkind = \"generate\"\nn = 16\ndelta_phi = [1e-3]\n[dos]\n";
    const Plan a = make_plan(scene_of(base), tmpdir("k1"));
    const Plan b = make_plan(scene_of(base), tmpdir("k2"));
    const Plan c =
        make_plan(scene_of("[system]\nkind = \"generate\"\nn = 16\ndelta_phi = [2e-3]\n[dos]\n"), tmpdir("k3"));
    EXPECT_EQ(a.stages[0].key, b.stages[0].key);  // same inputs, other directory: same key
    EXPECT_NE(a.stages[0].key, c.stages[0].key);
    // Extending the scene (more bins) keeps the packing and mode keys: only assembly reruns.
    const Plan d = make_plan(scene_of("[system]\nkind = \"generate\"\nn = 16\ndelta_phi = [1e-3]\n[dos]\nbins = 7\n"),
                             tmpdir("k4"));
    EXPECT_EQ(a.stages[0].key, d.stages[0].key);
    EXPECT_EQ(a.stages[1].key, d.stages[1].key);
    EXPECT_NE(a.stages[2].key, d.stages[2].key);
}

TEST(Planner, RerunIsFullyCachedAndExtensionRedoesOnlyNewWork) {
    const std::string dir = tmpdir("rerun");
    const std::string body =
        "[system]\nkind = \"three-disk\"\ncompression = 1e-3\n[law]\nalpha = [1.5]\n"
        "sides = [\"single\", \"double\"]\n[force_map]\ngrid = 21\n[output]\nfigures = false\n";
    Scene s = scene_of(body);
    Plan p = make_plan(s, dir);
    EXPECT_EQ(p.cached_count(), 0u);
    const RunReport r1 = run_plan(s, p, {});
    EXPECT_EQ(r1.stages_run, p.stages.size());
    Plan again = make_plan(s, dir);
    EXPECT_EQ(again.cached_count(), again.stages.size());
    const RunReport r2 = run_plan(s, again, {});
    EXPECT_EQ(r2.stages_run, 0u);
    // The result file carries what the stages computed: the model's map at its equilibrium.
    const Packing model = read_packing(again.stages[0].cache_path);
    EXPECT_FALSE(model.box.periodic);
    // Extending: adding [modes] reuses both models and maps, runs the 2 mode stages and assembly.
    Scene t = scene_of(body + "[modes]\n");
    Plan ext = make_plan(t, dir);
    std::size_t to_run = 0;
    for (const auto& st : ext.stages)
        if (!st.cached) {
            ++to_run;
            EXPECT_TRUE(st.kind == Stage::Kind::modes || st.kind == Stage::Kind::assemble) << st.label;
        }
    EXPECT_EQ(to_run, 3u);
    EXPECT_EQ(run_plan(t, ext, {}).stages_run, 3u);
    std::filesystem::remove_all(dir);
}

// [accuracy]: the default level leaves every key as without the table (old caches stay
// valid); another level changes the packing and MD keys, and a target picks the cheapest
// level whose expected error of the headline is within it.
TEST(Planner, AccuracyLevelsKeyTheStagesTheyChange) {
    const std::string base =
        "[system]\nkind = \"generate\"\nn = 16\ndelta_phi = [1e-3]\n[sweep]\npoints = 4\nperiods = 8\n";
    const Plan plain = make_plan(scene_of(base), tmpdir("acc1"));
    const Plan standard = make_plan(scene_of(base + "[accuracy]\npreset = \"default\"\n"), tmpdir("acc2"));
    const Plan paper = make_plan(scene_of(base + "[accuracy]\npreset = \"paper\"\n"), tmpdir("acc3"));
    ASSERT_EQ(plain.stages.size(), standard.stages.size());
    ASSERT_EQ(plain.stages.size(), paper.stages.size());
    for (std::size_t i = 0; i + 2 < plain.stages.size(); ++i) {  // all but assemble and figures
        EXPECT_EQ(plain.stages[i].key, standard.stages[i].key) << plain.stages[i].label;
        EXPECT_NE(plain.stages[i].key, paper.stages[i].key) << plain.stages[i].label;
    }
    EXPECT_EQ(paper.accuracy.level, Accuracy::paper);
    EXPECT_EQ(paper.accuracy.headline, AccuracyOutput::critical_energy);
    // A finer level costs more: the cost model sees the shorter timestep and the bisection.
    EXPECT_GT(paper.predicted_seconds, plain.predicted_seconds);
    for (const auto& [target, level] :
         {std::pair{1e-3, Accuracy::paper}, std::pair{1e-2, Accuracy::standard}, std::pair{2e-2, Accuracy::fast}}) {
        const Plan p =
            make_plan(scene_of(base + "[accuracy]\ntarget = " + format_number(target) + "\n"), tmpdir("acc4"));
        EXPECT_EQ(p.accuracy.level, level) << target;
        EXPECT_LE(p.accuracy.expected_error, target);
    }
}

// The table: each level is at least as accurate as the one before it in every output (a
// finer level that promised a larger error would make targets pick it wrongly), and the
// parser accepts exactly the three names.
TEST(Accuracy, LevelsAreOrderedAndNamed) {
    const std::vector<AccuracyOutput> outputs{
        AccuracyOutput::pressure, AccuracyOutput::force_balance, AccuracyOutput::frequencies,    AccuracyOutput::energy,
        AccuracyOutput::vacf_dos, AccuracyOutput::covariance,    AccuracyOutput::critical_energy};
    for (AccuracyOutput o : outputs) {
        const double fast = accuracy_settings(Accuracy::fast).expected_error(o);
        const double standard = accuracy_settings(Accuracy::standard).expected_error(o);
        const double paper = accuracy_settings(Accuracy::paper).expected_error(o);
        EXPECT_GT(paper, 0) << to_string(o);
        EXPECT_LE(paper, standard) << to_string(o);
        EXPECT_LE(standard, fast) << to_string(o);
    }
    EXPECT_LT(accuracy_settings(Accuracy::fast).md_cost_factor(), 1.0);
    EXPECT_DOUBLE_EQ(accuracy_settings(Accuracy::standard).md_cost_factor(), 1.0);
    for (Accuracy a : {Accuracy::fast, Accuracy::standard, Accuracy::paper}) EXPECT_EQ(parse_accuracy(to_string(a)), a);
    for (const char* bad : {"", "Fast", "standard", "turbo", "paper "})
        EXPECT_THROW((void)parse_accuracy(bad), Error) << bad;
    for (double bad : {0.0, -1e-3, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()})
        EXPECT_THROW((void)accuracy_for_target(bad, outputs), Error) << bad;
    EXPECT_THROW((void)accuracy_for_target(1e-30, {AccuracyOutput::critical_energy}), Error);
}

}  // namespace
}  // namespace jamvib
