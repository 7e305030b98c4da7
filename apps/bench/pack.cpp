// jamvib-bench-pack: time the jamming protocol at the sizes of the packing issue and report
// force balance. Usage: jamvib-bench-pack [--case N:DPHI:ALPHA:SEEDS]...
// [--pressure-case N:P:ALPHA:SEEDS]... [--json] (pressure cases: make_packing_at_pressure, whose Δφ is measured)
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>

#include "bench_common.hpp"
#include "jamvib/jamvib.hpp"

int main(int argc, char** argv) {
    CLI::App app{"Benchmark of the jamming protocol (median time over seeds, force balance)"};
    std::vector<std::string> cases{"128:1e-5:1:5", "128:1e-5:1.5:5", "1024:1e-6:1:1"}, pressure_cases;
    bool json = false;
    app.add_option("--case", cases, "N:DPHI:ALPHA:SEEDS (repeatable)");
    app.add_option("--pressure-case", pressure_cases, "N:P:ALPHA:SEEDS, a packing at pressure P (repeatable)");
    app.add_flag("--json", json, "print one JSON object");
    if (const auto status = jamvib::bench::parse_command_line(app, argc, argv)) return *status;
    nlohmann::json out = nlohmann::json::array();
    bool any_failed = false;
    if (app.count("--case") == 0 && !pressure_cases.empty()) cases.clear();  // (the defaults only alone)
    std::vector<std::pair<std::string, bool>> all;                           // (case, at pressure)
    for (const std::string& c : cases) all.emplace_back(c, false);
    for (const std::string& c : pressure_cases) all.emplace_back(c, true);
    for (const auto& [c, at_pressure] : all) {
        std::stringstream ss(c);
        std::string part;
        std::vector<std::string> f;
        while (std::getline(ss, part, ':')) f.push_back(part);
        if (f.size() != 4) {
            std::fprintf(stderr, "%s: expected N:%s:ALPHA:SEEDS, got '%s'\n",
                         at_pressure ? "--pressure-case" : "--case", at_pressure ? "P" : "DPHI", c.c_str());
            return 2;
        }
        jamvib::JammingOptions o;
        double value = 0.0;  // Δφ or P
        int seeds = 0;
        try {
            o.n = std::stoul(f[0]);
            value = std::stod(f[1]);
            o.alpha = std::stod(f[2]);
            seeds = std::stoi(f[3]);
        } catch (const std::exception&) {  // (std::stoul/stod/stoi: not a number)
            std::fprintf(stderr, "%s: not a number in '%s'\n", at_pressure ? "--pressure-case" : "--case", c.c_str());
            return 2;
        }
        if (!at_pressure) o.delta_phi = value;
        double delta_phi_sum = 0;
        std::vector<double> seconds;
        double worst_bound_ratio = 0, phi_j_sum = 0;
        int isostatic = 0;
        std::size_t rearrangements = 0, kicks = 0;
        std::vector<int> failed;  // seeds whose protocol gave up (counted, not fatal: a benchmark over seeds)
        for (int s = 1; s <= seeds; ++s) {
            o.seed = std::uint64_t(s);
            const auto t0 = std::chrono::steady_clock::now();
            jamvib::JammingReport report;
            jamvib::Packing p;
            try {
                p = at_pressure ? jamvib::make_packing_at_pressure(o, value, &report)
                                : jamvib::make_jammed_packing(o, &report);
            } catch (const jamvib::Error& e) {
                failed.push_back(s);
                std::fprintf(stderr, "seed %d: %s\n", s, e.what());
                continue;
            }
            seconds.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
            rearrangements += report.rearrangements;
            kicks += report.kicks;
            const auto sum = jamvib::summarize(p, jamvib::PairLaw{o.alpha});
            worst_bound_ratio = std::max(worst_bound_ratio, sum.max_force_residual * sum.delta_phi / 1e-14);
            delta_phi_sum += sum.delta_phi;
            isostatic += sum.n_contacts == sum.isostatic_contacts ? 1 : 0;
            phi_j_sum += sum.phi_j;
        }
        std::vector<double> sorted = seconds;
        std::sort(sorted.begin(), sorted.end());
        const int done = int(sorted.size());
        const double median = done > 0 ? sorted[sorted.size() / 2] : 0.0;
        const double slowest = done > 0 ? sorted.back() : 0.0;
        const double phi_j = done > 0 ? phi_j_sum / done : 0.0;  // the mean over the seeds that finished
        const double mean_rearrangements = done > 0 ? double(rearrangements) / done : 0.0;
        any_failed = any_failed || !failed.empty();
        const double mean_delta_phi = done > 0 ? delta_phi_sum / done : 0.0;
        out.push_back({{"n", o.n},
                       {"delta_phi", mean_delta_phi},
                       {"pressure", at_pressure ? value : 0.0},
                       {"alpha", o.alpha},
                       {"seeds", seeds},
                       {"median_seconds", median},
                       {"max_seconds", slowest},
                       {"mean_phi_j", phi_j},
                       {"isostatic_fraction", double(isostatic) / seeds},
                       {"worst_residual_over_bound", worst_bound_ratio},
                       {"failed_seeds", failed},
                       {"mean_rearrangements", mean_rearrangements},
                       {"kicks", kicks}});
        if (!json)
            std::printf(
                "N = %7zu  %s = %.0e  alpha = %.1f  seeds %2d: median %8.3f s (max %8.3f), <phi_J> = %.4f, "
                "<dphi> = %.3e, isostatic %d/%d, max residual / (1e-14/dphi) = %.2f, rearrangements %.1f per "
                "packing, %zu kicks, %zu failed\n",
                o.n, at_pressure ? "P" : "dphi", value, o.alpha, seeds, median, slowest, phi_j, mean_delta_phi,
                isostatic, seeds, worst_bound_ratio, mean_rearrangements, kicks, failed.size());
    }
    if (json) std::printf("%s\n", out.dump().c_str());
    return any_failed ? 1 : 0;  // every seed reported, then the failure shows in the status
}
