// Scene inputs found by fuzz_scene_parser (tests/fuzz): each was accepted, crashed with an
// exception other than jamvib::Error, or made the planner allocate without bound.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "jamvib/error.hpp"
#include "jamvib/scene.hpp"

namespace jamvib {
namespace {

const std::string here = std::filesystem::path(__FILE__).parent_path().string();
const std::string scenes = here + "/../../../data/scenes";

// The message of the input error \p text gives (parsed in \p profile), or "" if it parses.
std::string refusal(const std::string& text, bool full = false) {
    try {
        (void)parse_scene(text, "t.toml", scenes, full);
    } catch (const Error& e) {
        EXPECT_EQ(e.kind(), ErrorKind::input) << e.what();
        return e.what();
    }
    return "";
}

std::string files_scene(const std::string& entry) {
    return "[scene]\nname = \"t\"\n[system]\nkind = \"files\"\nfiles = [\"" + entry + "\"]\n";
}

TEST(SceneHostile, PackingFileMustBeARegularFile) {
    // /dev/zero was accepted and the planner hashed it until the address space ran out.
    const std::string device = refusal(files_scene("/dev/zero"));
    EXPECT_EQ(device.rfind("t.toml:5:", 0), 0u) << device;
    EXPECT_NE(device.find("[system] files: packing file '/dev/zero' is not a regular file"), std::string::npos)
        << device;
    const std::string directory = refusal(files_scene("../packings"));
    EXPECT_NE(directory.find("is not a regular file"), std::string::npos) << directory;
    EXPECT_EQ(refusal(files_scene("../packings/n32-dphi1e-4-seed16.h5")), "");  // a real one still reads
}

TEST(SceneHostile, PackingFileNameTooLongIsAnInputError) {
    // std::filesystem::exists threw filesystem_error (ENAMETOOLONG) instead.
    const std::string msg = refusal(files_scene(std::string(5000, 'a') + ".h5"));
    EXPECT_NE(msg.find("[system] files: packing file '"), std::string::npos) << msg.substr(0, 200);
    EXPECT_NE(msg.find("' does not exist"), std::string::npos) << msg.substr(0, 200);
}

TEST(SceneHostile, PackingFileNameWithNulIsRefused) {
    // The name ended at the NUL for the system, so this read the packing before it.
    const std::string msg = refusal(files_scene("../packings/n32-dphi1e-4-seed16.h5\\u0000.txt"));
    EXPECT_NE(
        msg.find("[system] files: packing file name '../packings/n32-dphi1e-4-seed16.h5\\u0000...' contains a NUL"),
        std::string::npos)
        << msg;
}

TEST(SceneHostile, UnknownTableInFullIsRefusedInBothProfiles) {
    // [full.sytem] was ignored: --full then ran the quick statistics without a word (the
    // check is parse_scene's list of tables).
    const std::string text = "[scene]\nname = \"t\"\n[system]\nkind = \"generate\"\n[full.sytem]\ncount = 800\n";
    for (bool full : {false, true}) {
        const std::string msg = refusal(text, full);
        EXPECT_EQ(msg.rfind("t.toml:5:", 0), 0u) << msg;
        EXPECT_NE(msg.find("[full] unknown table 'sytem' (known: "), std::string::npos) << msg;
    }
    // A known table in [full] is still an override.
    EXPECT_EQ(refusal("[scene]\nname = \"t\"\n[system]\nkind = \"generate\"\n[full.system]\ncount = 8\n", true), "");
}

TEST(SceneHostile, PlannerRefusesAPlanBeyondItsStageLimit) {
    // 6.4e6 packings x 16 laws x 1e4 sweep energies: listed one by one, 1e12 stages would
    // exhaust memory long before a refusal, so passing at all shows the check runs first.
    std::string dphi;
    for (int k = 0; k < 64; ++k) dphi += (k ? ", " : "") + std::to_string(1e-6 * (k + 1));
    const std::string text = "[scene]\nname = \"t\"\n[system]\nkind = \"generate\"\ncount = 100000\ndelta_phi = [" + dphi +
                             "]\n[law]\nalpha = [1, 1.5, 2, 2.5, 3, 3.5, 4, 4.5]\nsides = [\"single\", \"double\"]\n"
                             "[sweep]\npoints = 10000\n";
    const Scene s = parse_scene(text, "t.toml", scenes);
    const std::string out = (std::filesystem::temp_directory_path() / "jamvib-test-huge-plan").string();
    try {
        (void)make_plan(s, out);
        ADD_FAILURE() << "a plan of 1e12 stages was made";
    } catch (const Error& e) {
        const std::string msg = e.what();
        EXPECT_EQ(e.kind(), ErrorKind::input);
        EXPECT_EQ(msg.rfind("t.toml: the scene needs ", 0), 0u) << msg;
        EXPECT_NE(msg.find("6.4e+06 packings x 16 laws x 10000 MD energies), more than 100000"), std::string::npos)
            << msg;
    }
    EXPECT_FALSE(std::filesystem::exists(out));  // refused before anything was touched
    // The shipped scenes' full profiles (the paper's statistics) stay well inside it.
    for (const auto& e : std::filesystem::directory_iterator(scenes))
        if (e.path().extension() == ".toml")
            EXPECT_NO_THROW((void)make_plan(read_scene(e.path().string(), true), out)) << e.path();
}

}  // namespace
}  // namespace jamvib
