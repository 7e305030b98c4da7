#pragma once
// Shared by the benchmark executables in apps/bench.
#include <CLI/CLI.hpp>
#include <iostream>
#include <optional>
#include <string>

#include "jamvib/analysis.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"
#include "stderr_log.hpp"

namespace jamvib::bench {

/// Parses the command line. Returns the exit status when the program should stop at once:
/// 0 after --help, 2 with one message on stderr for a bad flag or value (CLI11_PARSE would
/// exit with CLI11's own codes, e.g. 105, where every jamvib executable uses 2).
inline std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv) {
    try {
        app.parse(argc, argv);
    } catch (const CLI::Success& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        const std::string name = argc > 0 ? argv[0] : "jamvib-bench";
        std::cerr << name.substr(name.find_last_of('/') + 1) << ": error: " << e.what() << "\n";
        return 2;
    }
    // The library's traces of the topics whose JAMVIB_DEBUG_<TOPIC> is set, on stderr.
    apps::install_stderr_log(apps::environment_log_topics());
    return std::nullopt;
}

/// A mechanically stable packing of any size, quickly: random bidisperse disks at φ quenched
/// to a relative force residual of 1e-10 (Δφ is not controlled; used where it does not matter,
/// e.g. solver timings).
inline Packing quenched(std::size_t n, std::uint64_t seed, double phi) {
    JammingOptions jo;
    jo.n = n;
    jo.seed = seed;
    MinimizeOptions o;
    o.relative_force_tolerance = 1e-10;
    return quenched_packing(jo, phi, o);
}

/// The periodic packing repeated \p k × \p k times (k² N disks in a box k times as wide):
/// every disk keeps its forces, so a balanced packing stays balanced and rigid. Used to reach
/// N = 1e6 for solver timings when quenching a million disks would take hours; the spectrum
/// is the original's folded over k² wave vectors (degenerate in groups), which the solvers
/// do not exploit.
inline Packing tiled(const Packing& p, std::size_t k) {
    if (k <= 1) return p;
    Packing t;
    const std::size_t n = p.size();
    t.box = p.box;
    t.box.edges = {p.box.edges[0] * double(k), p.box.edges[1] * double(k)};
    t.parameters = p.parameters;
    for (std::size_t a = 0; a < k; ++a)
        for (std::size_t b = 0; b < k; ++b)
            for (std::size_t i = 0; i < n; ++i) {
                t.position.push_back(p.position[2 * i] + double(a) * p.box.edges[0]);
                t.position.push_back(p.position[2 * i + 1] + double(b) * p.box.edges[1]);
                t.diameter.push_back(p.diameter[i]);
                t.mass.push_back(p.mass[i]);
                t.species.push_back(p.species[i]);
                t.fixed.push_back(p.fixed[i]);
                t.rattler.push_back(p.rattler[i]);
            }
    refresh_network(t);  // contacts across the tile seams found again by the pair search
    return t;
}

}  // namespace jamvib::bench
