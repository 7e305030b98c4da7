// libFuzzer entry point over the scene parser and planner, sharing the harness of the ctest
// driver (configure with clang and -DJAMVIB_LIBFUZZER=ON, as for libfuzzer_packing.cpp).
// Relative packing files resolve against JAMVIB_SCENE_DIR (default data/scenes, from the
// source tree), so the seeds' packings are found:
//
//   cp -r tests/fuzz/scene_corpus /tmp/scene_corpus
//   build/fuzz/tests/fuzz_scene_libfuzzer /tmp/scene_corpus data/scenes -max_total_time=60 -rss_limit_mb=2048
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "fuzz/scene_harness.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    static const std::string output = "/tmp/jamvib-libfuzzer-scene-" + std::to_string(::getpid());
    static const std::string directory =
        std::getenv("JAMVIB_SCENE_DIR") ? std::getenv("JAMVIB_SCENE_DIR") : "data/scenes";
    (void)jamvib::fuzz::parse_and_check(std::string(reinterpret_cast<const char*>(data), size), "input.toml", directory,
                                        output);
    return 0;
}
