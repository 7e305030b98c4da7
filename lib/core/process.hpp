#pragma once
// Running an external program (the figure scripts, benchmark comparisons) from an argument
// vector: no shell ever sees a path, so quotes, spaces or ';' in a file name are just bytes.
#include <string>
#include <utility>
#include <vector>

namespace jamvib::detail {

struct ProcessOptions {
    /// Extra environment entries NAME=VALUE (added to, or replacing, the caller's environment).
    std::vector<std::pair<std::string, std::string>> environment;
    /// If set, the child's stdout goes to this file (created or truncated).
    std::string stdout_path;
    /// If true, the child's stdout and stderr are collected into ProcessResult::output.
    bool capture = false;
};

struct ProcessResult {
    bool started = false;  ///< false: the program was not found or could not be executed
    int status = -1;       ///< exit status if it exited normally, 128 + signal if killed
    std::string output;    ///< stdout + stderr when ProcessOptions::capture
    std::string error;     ///< why it did not start (strerror text)
};

/// Runs argv[0] (searched in PATH when it has no '/') with the arguments argv[1..] and waits
/// for it.
ProcessResult run_process(const std::vector<std::string>& argv, const ProcessOptions& options = {});

/// True if \p program is found as an executable in PATH (or is an executable path).
bool program_available(const std::string& program);

/// "'a' 'b c'": argv for messages only (never executed).
std::string quoted_command(const std::vector<std::string>& argv);

}  // namespace jamvib::detail
