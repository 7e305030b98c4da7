// jamvib modes: eigenmodes of a packing's dynamical matrix (dense LAPACK or SLEPc).
#include <algorithm>
#include <cstdio>
#include <limits>

#include "checks.hpp"
#include "command.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib::cli {
namespace {

struct ModesArgs {
    std::string file, output, range, solver = "auto", sides;
    bool all = false, unstressed = false, vectors = false, json = false;
    std::size_t lowest = 0;
    double alpha = 0;
    bool alpha_given = false;
};

int run_modes(const ModesArgs& a, CLI::App& app) {
    JAMVIB_VERIFY(!a.output.empty(), "modes: --output FILE is required");
    const int choices = int(a.all) + int(app.count("--lowest") > 0) + int(!a.range.empty());
    JAMVIB_VERIFY(choices <= 1, "modes: give at most one of --all, --lowest K, --range W1:W2");
    const auto check = check_output(a.output, {a.file});  // before the solve
    const Packing packing = read_packing(a.file);
    PairLaw law{a.alpha_given ? a.alpha : packing.parameters.alpha,
                a.sides.empty() ? packing.parameters.sides : parse_sides(a.sides, "--sides"), 1.0};
    JAMVIB_VERIFY(std::isfinite(law.alpha) && law.alpha > 0,
                  "--alpha: expected a positive exponent, got " + format_number(law.alpha));
    SpectrumRequest request;
    request.solver = parse_solver(a.solver, "--solver");
    request.vectors = a.vectors;
    request.hessian.stressed = !a.unstressed;
    if (app.count("--lowest")) {
        JAMVIB_VERIFY(a.lowest > 0, "--lowest: K must be at least 1");
        request.which = SpectrumRequest::Which::lowest;
        request.count = a.lowest;
    } else if (!a.range.empty()) {
        const auto [lo, hi] = parse_range(a.range, "--range");
        JAMVIB_VERIFY(lo >= 0 && hi > lo, "--range: expected 0 <= W1 < W2, got '" + a.range + "'");
        request.which = SpectrumRequest::Which::range;
        request.omega_min = lo;
        request.omega_max = hi;
    }
    Progress progress("modes");
    progress.update("solving (" + a.solver + ")", 0.1);
    const Spectrum s = compute_spectrum(packing, law, request);
    progress.done();
    if (world_rank() == 0)
        write_modes(a.output, s,
                    {a.file, law.alpha, law.sides, request.hessian.stressed, request.hessian.mass_weighted});
    double max_residual = 0;
    for (double r : s.residuals) max_residual = std::max(max_residual, r);
    if (world_rank() != 0) return 0;
    if (a.json) {
        nlohmann::json j = {{"file", a.file},
                            {"output", a.output},
                            {"n", s.n},
                            {"modes", s.size()},
                            {"solver", s.solver},
                            {"alpha", law.alpha},
                            {"sides", to_string(law.sides)},
                            {"stressed", request.hessian.stressed},
                            {"n_rattlers", s.n_rattlers},
                            {"n_zero_removed", s.n_zero_removed},
                            {"n_zero_unexpected", s.n_zero_unexpected},
                            {"n_negative", s.n_negative},
                            {"k_max", s.k_max},
                            {"max_residual", max_residual},
                            {"max_relative_residual", s.k_max > 0 ? max_residual / s.k_max : 0.0},
                            {"omega_min", s.size() ? nlohmann::json(s.frequencies.front()) : nlohmann::json(nullptr)},
                            {"omega_max", s.size() ? nlohmann::json(s.frequencies.back()) : nlohmann::json(nullptr)},
                            {"ranks", world_size()},
                            {"seconds", s.seconds}};
        print_json(j);
        return 0;
    }
    std::printf("wrote %s: %zu modes of N = %zu (%s, alpha = %g, %s, %s), %.3f s on %d rank(s)\n", a.output.c_str(),
                s.size(), s.n, s.solver.c_str(), law.alpha, to_string(law.sides).c_str(),
                request.hessian.stressed ? "stressed" : "unstressed", s.seconds, world_size());
    std::printf("  rattlers %zu, translations removed %zu, unexpected zero modes %zu, negative modes %zu\n",
                s.n_rattlers, s.n_zero_removed, s.n_zero_unexpected, s.n_negative);
    if (s.size())
        std::printf("  omega in [%.6g, %.6g], max |Kv - kv| = %.3e (%.3e k_max)\n", s.frequencies.front(),
                    s.frequencies.back(), max_residual, s.k_max > 0 ? max_residual / s.k_max : 0.0);
    if (s.n_zero_unexpected > 0)
        std::printf("  WARNING: %zu zero mode(s) beyond the rigid translations: the packing is not rigid\n",
                    s.n_zero_unexpected);
    return 0;
}

Registrar reg("modes", "Eigenmodes of a packing's dynamical matrix (dense LAPACK or SLEPc)",
              [](CLI::App& app) -> std::function<int()> {
                  auto a = std::make_shared<ModesArgs>();
                  app.add_option("file", a->file, "packing file")->required();
                  app.add_flag("--all", a->all, "all non-trivial modes (default)");
                  app.add_option("--lowest", a->lowest, "the lowest K non-trivial modes")
                      ->check(count_in(1, 1'000'000'000))
                      ->default_str("");
                  app.add_option("--range", a->range, "every mode with W1 <= omega <= W2");
                  app.add_option("--solver", a->solver, "auto, dense, slepc (shift-invert) or slicing");
                  app.add_option("--alpha", a->alpha, "law exponent (default: the file's /parameters alpha)")
                      ->check(positive_number())
                      ->each([a](const std::string&) { a->alpha_given = true; });
                  app.add_option("--sides", a->sides, "single or double (default: the file's /parameters sides)");
                  app.add_flag("--unstressed", a->unstressed, "drop the tension term (V'/r)(I - nn)");
                  app.add_flag("--vectors", a->vectors, "also store eigenvectors [K, 2N]");
                  app.add_option("--output,-o", a->output, "output mode file (HDF5)");
                  app.add_flag("--json", a->json, "print a one-line JSON summary on stdout");
                  return [a, &app] { return run_modes(*a, app); };
              });

}  // namespace
}  // namespace jamvib::cli
