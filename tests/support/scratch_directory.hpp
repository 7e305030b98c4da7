#pragma once
// A scratch directory per test process, <tmp>/jamvib-test-<pid>, removed with everything in it
// when the process ends: scratch_path("x.h5") names a file in it (made on first use).
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace testing_scratch {

struct ScratchDirectory {
    std::filesystem::path path = std::filesystem::temp_directory_path() / ("jamvib-test-" + std::to_string(::getpid()));
    ~ScratchDirectory() {
        std::error_code ignored;
        std::filesystem::remove_all(path, ignored);
    }
};

inline std::string scratch_path(const std::string& name) {
    static const ScratchDirectory dir;
    std::filesystem::create_directories(dir.path);
    return (dir.path / name).string();
}

}  // namespace testing_scratch
