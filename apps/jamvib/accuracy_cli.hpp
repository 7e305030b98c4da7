#pragma once
// --accuracy fast|default|paper (jamvib/accuracy.hpp) on pack, modes, vibrate, sweep and
// run: the help text lists each level's settings and the expected error of the command's
// outputs, and the output files carry both as root attributes. Explicit flags win: a
// preset only sets what the command line left unset.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "io/h5file.hpp"
#include "jamvib/accuracy.hpp"
#include "jamvib/error.hpp"

namespace jamvib::cli {

/// "fast: P 1.5e-2, force_balance 1e-10; default: ...": the expected errors of \p outputs.
inline std::string accuracy_error_text(const std::vector<AccuracyOutput>& outputs) {
    std::string text;
    for (Accuracy level : {Accuracy::fast, Accuracy::standard, Accuracy::paper}) {
        std::string part;
        for (AccuracyOutput o : outputs)
            part += (part.empty() ? "" : ", ") + to_string(o) + " "
                    + format_number(accuracy_settings(level).expected_error(o));
        text += (text.empty() ? "" : "; ") + to_string(level) + ": " + part;
    }
    return text;
}

/// "fast X, default Y, paper Z" with \p value of each level's settings.
template <class F>
std::string per_level(F&& value) {
    std::string text;
    for (Accuracy level : {Accuracy::fast, Accuracy::standard, Accuracy::paper})
        text += (text.empty() ? "" : ", ") + to_string(level) + " " + value(accuracy_settings(level));
    return text;
}

/// Registers --accuracy LEVEL; \p settings describes what the level sets for this command.
inline CLI::Option* add_accuracy_option(CLI::App& app, std::string& level, const std::string& settings,
                                        const std::vector<AccuracyOutput>& outputs) {
    return app
        .add_option("--accuracy", level,
                    "fast, default or paper: sets " + settings
                        + " (explicit flags win). Expected relative errors: " + accuracy_error_text(outputs))
        ->check(CLI::IsMember({"fast", "default", "paper"}))
        ->capture_default_str();
}

/// Root attributes "accuracy" and "expected_error_<output>" of an output file.
inline void write_accuracy_attributes(h5::File& f, const AccuracySettings& settings,
                                      const std::vector<AccuracyOutput>& outputs) {
    f.write_attribute("/", "accuracy", to_string(settings.level));
    for (const auto& [name, value] : expected_error_attributes(settings, outputs)) f.write_attribute("/", name, value);
}

/// The same on a finished file at \p path (a temporary that is renamed afterwards).
inline void write_accuracy_attributes(const std::string& path, const AccuracySettings& settings,
                                      const std::vector<AccuracyOutput>& outputs) {
    h5::File f = h5::File::open_write(path);
    write_accuracy_attributes(f, settings, outputs);
    f.close();
}

}  // namespace jamvib::cli
