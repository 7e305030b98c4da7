#pragma once
// The jamvib CLI: every subcommand lives in its own file and registers itself here, so a
// new subcommand touches one file (STYLE: one registration point).
#include <CLI/CLI.hpp>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace jamvib::cli {

/// Sets up the options of a subcommand on \p app and returns the function that runs it.
using Setup = std::function<std::function<int()>(CLI::App& app)>;

struct Command {
    std::string name;
    std::string description;
    Setup setup;
};

std::vector<Command>& registry();

struct Registrar {
    Registrar(std::string name, std::string description, Setup setup) {
        registry().push_back({std::move(name), std::move(description), std::move(setup)});
    }
};

/// True if stderr is a terminal (progress is shown only then).
bool progress_enabled();

/// A one-line progress display on stderr, rewritten in place; silent in pipes.
class Progress {
public:
    explicit Progress(std::string label);
    ~Progress();
    void update(const std::string& text, double fraction);
    void done();

private:
    std::string label_;
    bool enabled_;
    bool dirty_ = false;
    double last_ = -1.0;
};

/// Prints \p j as one line on stdout.
void print_json(const nlohmann::json& j);

/// Parses "a:b" into two doubles (input error naming \p flag otherwise).
std::pair<double, double> parse_range(const std::string& text, const std::string& flag);

}  // namespace jamvib::cli
