// jamvib: command-line interface to the library. Exit status: 0 success, 2 bad input
// (file, value or flag), 1 any other failure. No stack traces reach the user.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <iostream>

#include "command.hpp"
#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/version.hpp"

namespace jamvib::cli {

std::vector<Command>& registry() {
    static std::vector<Command> commands;
    return commands;
}

bool progress_enabled() { return ::isatty(STDERR_FILENO) == 1; }

Progress::Progress(std::string label) : label_(std::move(label)), enabled_(progress_enabled()) {}
Progress::~Progress() { done(); }
void Progress::update(const std::string& text, double fraction) {
    if (!enabled_) return;
    if (std::abs(fraction - last_) < 0.002 && dirty_) return;
    last_ = fraction;
    std::fprintf(stderr, "\r\033[K%s: %3.0f%% %s", label_.c_str(), 100.0 * std::clamp(fraction, 0.0, 1.0), text.c_str());
    std::fflush(stderr);
    dirty_ = true;
}
void Progress::done() {
    if (enabled_ && dirty_) {
        std::fprintf(stderr, "\r\033[K");
        std::fflush(stderr);
    }
    dirty_ = false;
}

void print_json(const nlohmann::json& j) { std::cout << j.dump() << std::endl; }

std::pair<double, double> parse_range(const std::string& text, const std::string& flag) {
    const auto colon = text.find(':');
    if (colon == std::string::npos) input_error(flag + ": expected LO:HI, got '" + text + "'");
    try {
        std::size_t used = 0;
        const double a = std::stod(text.substr(0, colon), &used);
        if (used != colon) throw std::invalid_argument("trailing");
        const std::string rest = text.substr(colon + 1);
        const double b = std::stod(rest, &used);
        if (used != rest.size()) throw std::invalid_argument("trailing");
        return {a, b};
    } catch (const std::exception&) {
        input_error(flag + ": expected two numbers LO:HI, got '" + text + "'");
    }
}

}  // namespace jamvib::cli

namespace {
// PETSc/SLEPc options are single-dash words with an underscore (-eps_nev 10, -st_type sinvert,
// -mat_mumps_icntl_14 50, -log_view); they go to PETSc, the rest to CLI11.
bool is_petsc_option(const std::string& a) {
    return a.size() > 2 && a[0] == '-' && a[1] != '-' && std::isalpha(static_cast<unsigned char>(a[1]))
           && a.find('_') != std::string::npos && a.find('=') == std::string::npos;
}
}  // namespace

int main(int argc, char** argv) {
    using namespace jamvib;
    std::vector<std::string> petsc_options, cli_args;
    for (int k = 1; k < argc; ++k) {
        const std::string a = argv[k];
        if (is_petsc_option(a)) {
            petsc_options.push_back(a);
            if (k + 1 < argc && !(argv[k + 1][0] == '-' && std::isalpha(static_cast<unsigned char>(argv[k + 1][1]))))
                petsc_options.push_back(argv[++k]);
        } else {
            cli_args.push_back(a);
        }
    }
    std::reverse(cli_args.begin(), cli_args.end());  // CLI11 takes a reversed vector
    CLI::App app{"jamvib " + version() + ": vibrations of jammed disk packings"};
    app.set_version_flag("--version", "jamvib " + version_long());
    app.require_subcommand(1);
    std::vector<std::pair<CLI::App*, std::function<int()>>> runners;
    for (auto& c : cli::registry()) {
        CLI::App* sub = app.add_subcommand(c.name, c.description);
        runners.emplace_back(sub, c.setup(*sub));
    }
    try {
        app.parse(cli_args);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::cerr << "jamvib: error: " << e.what() << "\n";
        return 2;
    }
    for (auto& [sub, run] : runners) {
        if (!sub->parsed()) continue;
        try {
            const Session session(petsc_options);
            return run();
        } catch (const Error& e) {
            std::cerr << "jamvib " << sub->get_name() << ": error: " << e.what() << "\n";
            return e.kind() == ErrorKind::input ? 2 : 1;
        } catch (const std::bad_alloc&) {
            std::cerr << "jamvib " << sub->get_name() << ": error: out of memory\n";
            return 1;
        } catch (const std::exception& e) {
            std::cerr << "jamvib " << sub->get_name() << ": error: " << e.what() << "\n";
            return 1;
        }
    }
    return 2;
}
