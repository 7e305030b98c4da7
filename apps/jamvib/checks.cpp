#include "checks.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib::cli {

CLI::Validator count_in(std::uint64_t lo, std::uint64_t hi) {
    const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    return CLI::Validator(
        [lo, hi, range](std::string& text) -> std::string {
            if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
                return "expected a whole number in " + range + ", got '" + text + "'";
            errno = 0;
            const unsigned long long v = std::strtoull(text.c_str(), nullptr, 10);
            if (errno == ERANGE || v < lo || v > hi) return "value " + text + " out of range " + range;
            return {};
        },
        hi == UINT64_MAX ? "COUNT >= " + std::to_string(lo) : "COUNT in " + range);
}

namespace {
CLI::Validator number_check(bool allow_zero) {
    return CLI::Validator(
        [allow_zero](std::string& text) -> std::string {
            const char* what = allow_zero ? "a finite number >= 0" : "a finite number > 0";
            char* end = nullptr;
            errno = 0;
            const double v = std::strtod(text.c_str(), &end);
            if (text.empty() || end != text.c_str() + text.size())
                return std::string("expected ") + what + ", got '" + text + "'";
            if (!std::isfinite(v) || v < 0 || (!allow_zero && v == 0))
                return std::string("expected ") + what + ", got " + text;
            return {};
        },
        allow_zero ? "NUMBER >= 0" : "NUMBER > 0");
}
}  // namespace

CLI::Validator positive_number() { return number_check(false); }
CLI::Validator nonnegative_number() { return number_check(true); }

void refuse_overwriting_inputs(const std::string& output, const std::vector<std::string>& inputs,
                               const std::string& flag) {
    struct stat out {};
    const bool out_exists = ::stat(output.c_str(), &out) == 0;
    std::error_code ec;
    const auto out_abs = std::filesystem::weakly_canonical(output, ec);
    for (const std::string& in : inputs) {
        if (in.empty()) continue;
        struct stat st {};
        bool same = in == output;
        if (!same && out_exists && ::stat(in.c_str(), &st) == 0)
            same = st.st_dev == out.st_dev && st.st_ino == out.st_ino;
        if (!same && !ec) {
            std::error_code ec2;
            const auto in_abs = std::filesystem::weakly_canonical(in, ec2);
            same = !ec2 && in_abs == out_abs;
        }
        if (same)
            input_error(flag + ": " + output + " is the input file " + in
                        + " (same file); refusing to replace an input with an output");
    }
}

std::unique_ptr<AtomicOutput> check_output(const std::string& output, const std::vector<std::string>& inputs,
                                           const std::string& flag) {
    refuse_overwriting_inputs(output, inputs, flag);
    return std::make_unique<AtomicOutput>(output);
}

namespace {
// Options PETSc reads at its own finalization or in its logging: not "unused" when a
// command finishes.
bool read_after_the_run(const std::string& option) {
    return option.rfind("-log_", 0) == 0 || option.rfind("-options_", 0) == 0 || option.rfind("-malloc_", 0) == 0
           || option.rfind("-memory_", 0) == 0 || option.rfind("-objects_", 0) == 0 || option.rfind("-history", 0) == 0
           || option == "-no_signal_handler";
}
}  // namespace

void refuse_unused_petsc_options(OptionRanks ranks) {
    const std::vector<std::string> options =
        ranks == OptionRanks::every_rank ? petsc_options_unused_on_every_rank() : unused_petsc_options();
    std::string unused;
    std::size_t count = 0;
    for (const std::string& o : options)
        if (!read_after_the_run(o)) unused += (count++ == 0 ? "" : ", ") + o;
    if (count > 0)
        input_error((count == 1 ? "option " + unused + " was" : "options " + unused + " were")
                    + " given but not used by this command (misspelled, or it does not apply to the solver route "
                      "taken)");
}

void check_directory_option(const std::string& path, const std::string& flag) {
    std::error_code ec;
    const auto st = std::filesystem::status(path, ec);
    if (std::filesystem::exists(st) && !std::filesystem::is_directory(st))
        input_error(flag + ": " + path + " exists and is not a directory");
}

}  // namespace jamvib::cli
