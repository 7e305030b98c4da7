// jamvib pack: a mechanically stable packing at φ_J + Δφ or at a pressure, or an existing
// packing re-minimized with another law at the same φ.
#include <chrono>
#include <cstdio>
#include <optional>

#include "accuracy_cli.hpp"
#include "checks.hpp"
#include "command.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/precision.hpp"
#include "summary_json.hpp"

namespace jamvib::cli {
namespace {

struct PackArgs {
    std::size_t n = 0;
    double delta_phi = 0;
    double pressure = 0;
    double alpha = 1.0;
    std::uint64_t seed = 1;
    double ratio = 1.4;
    double polydispersity = 0.0;
    std::string from, output;
    bool json = false;
    bool alpha_given = false;
    bool extended = false;
    std::string accuracy = "default";
};

/// What a packing's accuracy is judged by.
const std::vector<AccuracyOutput> pack_outputs{AccuracyOutput::pressure, AccuracyOutput::force_balance};

int run_pack(const PackArgs& a, CLI::App& app) {
    // The minimizers are serial: under mpirun rank 0 makes the packing once and the other
    // ranks wait (main agrees on the outcome, so an error is reported once).
    if (world_rank() != 0) return 0;
    const auto t0 = std::chrono::steady_clock::now();
    Packing p;
    std::optional<bool> network_identical;
    Progress progress("pack");
    JAMVIB_VERIFY(!a.output.empty(), "pack: --output FILE is required");
    const AccuracySettings& accuracy = accuracy_settings(parse_accuracy(a.accuracy));
    MinimizeOptions minimize_options;
    minimize_options.relative_force_tolerance = accuracy.relative_force_tolerance;
    const auto check = check_output(a.output, {a.from});  // before the minimization
    if (!a.from.empty()) {
        JAMVIB_VERIFY(app.count("-n") == 0 && app.count("--delta-phi") == 0 && app.count("--pressure") == 0,
                      "pack: --from re-minimizes an existing packing; -n, --delta-phi and --pressure do not apply");
        const Packing in = read_packing(a.from);
        PairLaw law{a.alpha_given ? a.alpha : in.parameters.alpha, Sides::single, 1.0};
        law.validate();
        bool same = false;
        progress.update("re-minimizing with alpha = " + format_number(law.alpha), 0.5);
        p = reminimize_with_law(in, law, &same, minimize_options);
        network_identical = same;
    } else {
        JAMVIB_VERIFY(app.count("-n") == 1, "pack: -n N is required (or --from FILE)");
        const bool at_pressure = app.count("--pressure") == 1;
        JAMVIB_VERIFY(!at_pressure || app.count("--delta-phi") == 0,
                      "pack: give --delta-phi D or --pressure P, not both");
        JAMVIB_VERIFY(at_pressure || app.count("--delta-phi") == 1,
                      "pack: --delta-phi D or --pressure P is required (or --from FILE)");
        JammingOptions o;
        o.n = a.n;
        o.delta_phi = a.delta_phi;
        o.alpha = a.alpha;
        o.seed = a.seed;
        o.diameter_ratio = a.ratio;
        o.polydispersity = a.polydispersity;
        o.delta_phi_tolerance = accuracy.delta_phi_tolerance;
        o.minimize = minimize_options;
        o.progress = [&](const std::string& what, double f) { progress.update(what, f); };
        p = at_pressure ? make_packing_at_pressure(o, a.pressure) : make_jammed_packing(o);
    }
    std::optional<ExtendedReport> extended;
    if (a.extended || accuracy.extended_precision) {
        // Double-double positions (stored as /particles/all/position_low) and residuals,
        // double solves: force balance below the double rounding floor.
        progress.update("extended-precision refinement", 0.95);
        extended = refine_extended(p, PairLaw{p.parameters.alpha, Sides::single, 1.0});
    }
    progress.done();
    refuse_unused_petsc_options(OptionRanks::this_rank);  // the other ranks wait: rank 0's reads are all
    {
        // The packing and its accuracy attributes land together: both in the temporary, renamed.
        AtomicOutput out(a.output);
        write_packing(out.temporary_path(), p);
        write_accuracy_attributes(out.temporary_path(), accuracy, pack_outputs);
        out.commit();
    }
    const PackingSummary s = summarize(p, PairLaw{p.parameters.alpha, Sides::single, 1.0});
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (a.json) {
        auto j = summary_json(p, s);
        j["seconds"] = seconds;
        j["output"] = a.output;
        if (network_identical) j["network_identical"] = *network_identical;
        if (extended)
            j["extended_precision"] = {{"iterations", extended->iterations},
                                       {"converged", extended->converged},
                                       {"initial_relative_residual", extended->initial_relative},
                                       {"max_force_residual", extended->final_relative},
                                       {"seconds", extended->seconds}};
        print_json(j);
    } else {
        std::printf("wrote %s: N = %zu, phi = %.12f, phi_J = %.12f, delta_phi = %.4e, alpha = %g\n", a.output.c_str(),
                    s.n, s.phi, s.phi_j, s.delta_phi, s.alpha);
        std::printf("  contacts %zu (isostatic 2N'-1 = %zu), rattlers %zu, max|sum F|/<F> = %.3e, P = %.6e, %.3f s\n",
                    s.n_contacts, s.isostatic_contacts, s.n_rattlers, s.max_force_residual, s.pressure, seconds);
        if (network_identical)
            std::printf("  non-rattler contact network %s\n", *network_identical ? "identical" : "CHANGED");
        if (extended)
            std::printf("  extended precision: max|sum F|/<F> %.3e -> %.3e in %zu Newton steps (%.3f s)\n",
                        extended->initial_relative, extended->final_relative, extended->iterations, extended->seconds);
    }
    return 0;
}

Registrar reg(
    "pack",
    "Make a mechanically stable packing at phi_J + delta_phi or at a pressure, or re-minimize one with "
    "another law. Under mpirun the packing is made once, by rank 0 (the minimizers are serial)",
    [](CLI::App& app) -> std::function<int()> {
        auto a = std::make_shared<PackArgs>();
        app.add_option("-n", a->n, "number of disks (4 .. 5e7); required unless --from")
            ->check(count_in(0, UINT64_MAX))
            ->default_str("");  // range: make_jammed_packing
        app.add_option("--delta-phi", a->delta_phi, "distance above jamming onset, 1e-10 .. 0.2")->default_str("");
        app.add_option("--pressure", a->pressure,
                       "instead of --delta-phi: the virial pressure P (0 < P <= 1, units eps/sigma_s^2);"
                       " the box relaxes to it and phi_J, delta_phi are measured")
            ->default_str("");
        app.add_option("--alpha", a->alpha, "pair law exponent (1 linear, 1.5 Hertz)")
            ->check(positive_number())
            ->each([a](const std::string&) { a->alpha_given = true; });
        app.add_option("--seed", a->seed, "seed of the random initial positions")->check(count_in(0, UINT64_MAX));
        app.add_option("--ratio", a->ratio, "large/small diameter ratio (50/50 mixture)");
        app.add_option("--polydispersity", a->polydispersity,
                       "if > 0: diameters uniform in [1, 1 + value] instead of bidisperse");
        app.add_option("--from", a->from, "re-minimize this packing file at the same phi");
        app.add_option("--output,-o", a->output, "output packing file (HDF5, H5MD)");
        app.add_flag("--extended-precision", a->extended,
                     "refine with double-double positions and residuals (stored as position_low)");
        add_accuracy_option(
            app, a->accuracy,
            "the jamming protocol's delta_phi tolerance (" + per_level([](const AccuracySettings& x) {
                return format_number(x.delta_phi_tolerance);
            }) + "), the minimizer's force tolerance ("
                + per_level([](const AccuracySettings& x) { return format_number(x.relative_force_tolerance); })
                + ") and --extended-precision ("
                + per_level([](const AccuracySettings& x) { return std::string(x.extended_precision ? "on" : "off"); })
                + ")",
            pack_outputs);
        app.add_flag("--json", a->json, "print a one-line JSON summary on stdout");
        return [a, &app] { return run_pack(*a, app); };
    });

}  // namespace
}  // namespace jamvib::cli
