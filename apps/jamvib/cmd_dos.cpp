// jamvib dos: density of states, force distribution and law ratios over an ensemble.
#include <cstdio>

#include <cmath>

#include "checks.hpp"
#include "command.hpp"
#include "jamvib/error.hpp"
#include "jamvib/kpm.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectral_analysis.hpp"

namespace jamvib::cli {
namespace {

struct DosArgs {
    std::vector<std::string> files;
    std::size_t bins = 100;
    std::string output, method = "exact";
    KpmOptions kpm;
    bool unstressed = false, json = false;
};

int run_dos(const DosArgs& a) {
    JAMVIB_VERIFY(!a.output.empty(), "dos: --output FILE is required");
    JAMVIB_VERIFY(a.bins > 0, "--bins: need at least 1 bin, got 0");
    const auto check = check_output(a.output, a.files);  // before the analysis
    JAMVIB_VERIFY(a.method == "exact" || a.method == "kpm" || a.method == "slq",
                  "--method: expected exact, kpm or slq, got '" + a.method + "'");
    JAMVIB_VERIFY(a.kpm.moments % 2 == 0, "--moments: must be even, got " + std::to_string(a.kpm.moments));
    EnsembleOptions o;
    o.bins = a.bins;
    o.method = a.method == "kpm" ? DosMethod::kpm : a.method == "slq" ? DosMethod::slq : DosMethod::exact;
    o.kpm = a.kpm;
    o.hessian.stressed = !a.unstressed;
    Progress progress("dos");
    o.progress = [&](std::size_t done, std::size_t total) {
        progress.update(std::to_string(done) + "/" + std::to_string(total) + " packings (rank 0)",
                        double(done) / double(std::max<std::size_t>(total, 1)));
    };
    const EnsembleAnalysis r = analyze_ensemble(a.files, o);
    progress.done();
    // A law group whose packings have no non-trivial modes (all rattlers, N <= 3) has no
    // mean frequency: refuse it rather than write NaN.
    for (const EnsembleGroup& g : r.groups) {
        if (g.modes > 0 && std::isfinite(g.mean_frequency)) continue;
        std::string names;
        for (const auto& f : g.files) names += (names.empty() ? "" : ", ") + f;
        input_error("dos: the packings of alpha = " + format_number(g.alpha) + " (" + to_string(g.sides) + ") have no "
                    "non-trivial modes (all disks rattlers or fixed, or N <= 3): " + names);
    }
    refuse_unused_petsc_options(OptionRanks::every_rank);  // before the output: a refused run leaves none
    if (world_rank() != 0) return 0;
    write_ensemble(a.output, r);
    if (a.json) {
        nlohmann::json groups = nlohmann::json::array();
        for (const EnsembleGroup& g : r.groups)
            groups.push_back({{"alpha", g.alpha},
                              {"sides", to_string(g.sides)},
                              {"n", g.n},
                              {"delta_phi", g.delta_phi},
                              {"reference_group", g.reference},
                              {"packings", g.files.size()},
                              {"modes", g.modes},
                              {"contacts", g.contacts},
                              {"mean_frequency", g.mean_frequency},
                              {"mean_force", g.mean_force},
                              {"gamma_omega", g.gamma_omega},
                              {"gamma_f", g.gamma_f},
                              {"n_zero_unexpected", g.n_zero_unexpected},
                              {"zero_weight", g.zero_weight},
                              {"resolution", g.resolution},
                              {"n_negative", g.n_negative}});
        nlohmann::json summary{{"output", a.output},
                               {"packings", r.packings},
                               {"bins", a.bins},
                               {"method", a.method},
                               {"reference_group", r.reference},
                               {"groups", groups},
                               {"ranks", world_size()},
                               {"seconds", r.seconds}};
        if (o.method != DosMethod::exact) {
            summary["moments"] = a.kpm.moments;
            summary["probes"] = a.kpm.probes;
            summary["seed"] = a.kpm.seed;
        }
        print_json(summary);
        return 0;
    }
    std::printf("wrote %s: %zu packings, %zu group(s) of (law, N, delta_phi), %.3f s on %d rank(s)\n", a.output.c_str(),
                r.packings, r.groups.size(), r.seconds, world_size());
    for (const EnsembleGroup& g : r.groups)
        std::printf(
            "  alpha = %g (%s), N = %zu, delta_phi = %.4g: %zu packings, %zu modes, <omega> = %.6g, "
            "<F> = %.6g, gamma_omega = %.6g, gamma_F = %.6g%s\n",
            g.alpha, to_string(g.sides).c_str(), g.n, g.delta_phi, g.files.size(), g.modes, g.mean_frequency,
            g.mean_force, g.gamma_omega, g.gamma_f, g.n_zero_unexpected ? " (unexpected zero modes!)" : "");
    if (o.method != DosMethod::exact)
        std::printf("  %s: %zu moments, %zu probes; weight within the kernel's resolution of omega = 0: %s\n",
                    a.method.c_str(), a.kpm.moments, a.kpm.probes,
                    r.groups.empty() ? "-" : format_number(r.groups[0].zero_weight).c_str());
    return 0;
}

Registrar reg(
    "dos", "Density of states, P(F/<F>) and law ratios over an ensemble of packings (MPI: packings spread over ranks)",
    [](CLI::App& app) -> std::function<int()> {
        auto a = std::make_shared<DosArgs>();
        app.add_option("files", a->files, "packing files")->required();
        app.add_option("--bins", a->bins, "bins of each density (default 100)")->check(count_in(1, 10'000'000));
        app.add_flag("--unstressed", a->unstressed, "drop the tension term (V'/r)(I - nn)");
        app.add_option("--method", a->method,
                       "exact: every mode of every packing (one packing per rank); kpm: kernel polynomial "
                       "method from matrix-vector products, O(N) memory, each packing over all ranks; slq: "
                       "stochastic Lanczos quadrature on the same probes and matrix-vector products");
        app.add_option("--moments", a->kpm.moments,
                       "kpm: Chebyshev moments, even (resolution at omega = 0: "
                       "pi sqrt(a/2)/moments, a = half the k_max bound); slq: moments/2 Lanczos steps "
                       "(default 256)")
            ->check(count_in(2, 1'000'000));
        app.add_option("--probes", a->kpm.probes,
                       "kpm, slq: random probe vectors (error ~ 1/sqrt(probes 2N); default 16)")
            ->check(count_in(1, 100'000));
        app.add_option("--seed", a->kpm.seed, "kpm, slq: seed of the probes (default 1)")
            ->check(count_in(0, UINT64_MAX));
        app.add_option("--output,-o", a->output, "output file (HDF5)");
        app.add_flag("--json", a->json, "print a one-line JSON summary on stdout");
        return [a] { return run_dos(*a); };
    });

}  // namespace
}  // namespace jamvib::cli
