// jamvib modes: eigenmodes of a packing's dynamical matrix (dense LAPACK or SLEPc).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>

#include "accuracy_cli.hpp"
#include "checks.hpp"
#include "command.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib::cli {
namespace {

struct ModesArgs {
    std::string file, output, range, solver = "auto", sides, layout = "auto", memory;
    bool all = false, unstressed = false, vectors = false, json = false, plan = false, no_certify = false;
    std::size_t lowest = 0;
    double alpha = 0;
    bool alpha_given = false;
    std::string accuracy = "default";
    double tolerance = SpectrumRequest{}.tolerance;  // the default level's
    bool tolerance_given = false;
};

/// Bytes from --memory-per-rank: a finite number > 0, optionally with K, M, G or T (powers of
/// 1024).
double parse_memory(const std::string& text) {
    const std::string flag = "--memory-per-rank";
    std::size_t used = 0;
    double value = std::numeric_limits<double>::quiet_NaN();
    try {
        value = std::stod(text, &used);
    } catch (const std::exception&) {
        input_error(flag + ": expected a number of bytes (optionally with K, M, G or T), got '" + text + "'");
    }
    const std::string suffix = text.substr(used);
    double scale = 1;
    if (suffix == "K" || suffix == "k") scale = 1024.0;
    else if (suffix == "M") scale = 1024.0 * 1024;
    else if (suffix == "G") scale = 1024.0 * 1024 * 1024;
    else if (suffix == "T") scale = 1024.0 * 1024 * 1024 * 1024;
    else if (!suffix.empty())
        input_error(flag + ": unknown unit '" + suffix + "' in '" + text + "' (K, M, G or T: powers of 1024)");
    JAMVIB_VERIFY(std::isfinite(value) && value > 0 && std::isfinite(value * scale) && value * scale >= 1,
                  flag + ": expected a positive number of bytes, got '" + text + "'");
    return value * scale;
}

/// This process's peak resident memory in bytes (VmHWM of /proc/self/status; 0 if unknown).
double peak_resident_bytes() {
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line)) {
        if (line.rfind("VmHWM:", 0) != 0) continue;
        std::istringstream fields(line.substr(6));
        double kib = 0;
        if (fields >> kib) return kib * 1024;
    }
    return 0;
}

/// Every rank's peak resident bytes, on every rank (collective).
std::vector<double> peak_per_rank() {
    std::vector<double> peaks(std::size_t(world_size()), 0.0);
    peaks[std::size_t(world_rank())] = peak_resident_bytes();
    allreduce_sum(peaks);
    return peaks;
}

nlohmann::json route_json(const RoutePlan& r) {
    return {{"layout", to_string(r.layout)},
            {"route", r.route},
            {"predicted_peak_bytes_per_rank", r.peak_bytes_per_rank},
            {"fits", r.fits}};
}

double gib(double bytes) { return bytes / (1024.0 * 1024 * 1024); }

/// --plan: the route compute_spectrum would take, its predicted peak per rank and why.
int print_plan(const ModesArgs& a, const SpectrumPlan& plan) {
    if (world_rank() != 0) return 0;
    if (a.json) {
        nlohmann::json candidates = nlohmann::json::array();
        for (const RoutePlan& r : plan.candidates) candidates.push_back(route_json(r));
        print_json({{"file", a.file},
                    {"plan", true},
                    {"solver", to_string(plan.solver)},
                    {"ranks", plan.ranks},
                    {"memory_per_rank_bytes", plan.memory_per_rank},
                    {"rows", plan.rows},
                    {"nonzeros", plan.nonzeros},
                    {"factor_entries", plan.factor_entries},
                    {"modes", plan.modes},
                    {"layout", to_string(plan.chosen.layout)},
                    {"route", plan.chosen.route},
                    {"predicted_peak_bytes_per_rank", plan.chosen.peak_bytes_per_rank},
                    {"fits", plan.chosen.fits},
                    {"reason", plan.reason},
                    {"candidates", candidates}});
        return 0;
    }
    std::printf("plan for %s: %s, layout %s (%s) on %d rank(s)\n", a.file.c_str(), to_string(plan.solver).c_str(),
                to_string(plan.chosen.layout).c_str(), plan.chosen.route.c_str(), plan.ranks);
    std::printf("  predicted peak %.3f GiB per rank of %.3f GiB (%s)\n", gib(plan.chosen.peak_bytes_per_rank),
                gib(plan.memory_per_rank), plan.chosen.fits ? "fits" : "does not fit");
    std::printf("  why: %s\n", plan.reason.c_str());
    for (const RoutePlan& r : plan.candidates)
        std::printf("  %-11s %-34s %.3f GiB per rank%s\n", to_string(r.layout).c_str(), r.route.c_str(),
                    gib(r.peak_bytes_per_rank), r.fits ? "" : " (does not fit)");
    std::printf("  K: %zu rows, %.0f entries; one factor ~%.3g entries; %zu modes\n", plan.rows, plan.nonzeros,
                plan.factor_entries, plan.modes);
    return 0;
}
const std::vector<AccuracyOutput> modes_outputs{AccuracyOutput::frequencies};

int run_modes(const ModesArgs& a, CLI::App& app) {
    JAMVIB_VERIFY(!(a.plan && !a.output.empty()),
                  "modes: --plan solves nothing and writes no file; drop --output "
                  "(got --output '"
                      + a.output + "')");
    JAMVIB_VERIFY(a.plan || !a.output.empty(), "modes: --output FILE is required");
    const int choices = int(a.all) + int(app.count("--lowest") > 0) + int(!a.range.empty());
    JAMVIB_VERIFY(choices <= 1, "modes: give at most one of --all, --lowest K, --range W1:W2");
    const Layout layout = parse_layout(a.layout, "--layout");
    const double memory = app.count("--memory-per-rank") ? parse_memory(a.memory) : 0.0;
    const auto check = a.plan ? nullptr : check_output(a.output, {a.file});  // before the solve
    // Under mpirun the file is read in parts unless the replicated layout is asked for: the
    // distributed layout then holds no packing whole on any rank (compute_spectrum gathers it
    // where its plan picks the replicated layout). The dense solver needs it whole.
    const bool in_parts =
        world_size() > 1 && layout != Layout::replicated && a.solver != "dense" && packing_file_splits(a.file);
    std::optional<Packing> whole;
    std::optional<PackingSlab> slab;
    if (in_parts) slab.emplace(read_packing_slab(a.file));
    else whole.emplace(read_packing(a.file));
    const PackingParameters& parameters = in_parts ? slab->parameters : whole->parameters;
    PairLaw law{a.alpha_given ? a.alpha : parameters.alpha,
                a.sides.empty() ? parameters.sides : parse_sides(a.sides, "--sides"), 1.0};
    JAMVIB_VERIFY(std::isfinite(law.alpha) && law.alpha > 0,
                  "--alpha: expected a positive exponent, got " + format_number(law.alpha));
    SpectrumRequest request;
    request.solver = parse_solver(a.solver, "--solver");
    request.vectors = a.vectors;
    // Under mpirun each rank keeps its own disks' entries where the route allows it, and the
    // ranks write the file together (write_modes_collective): no rank holds K × 2N.
    if (world_size() > 1) request.vectors_layout = VectorsLayout::distributed;
    request.hessian.stressed = !a.unstressed;
    request.certify = !a.no_certify;
    const AccuracySettings& accuracy = accuracy_settings(parse_accuracy(a.accuracy));
    // NaN passes a range check (every comparison with it is false): refused here.
    JAMVIB_VERIFY(!a.tolerance_given || (std::isfinite(a.tolerance) && a.tolerance >= 1e-15 && a.tolerance <= 0.1),
                  "--tolerance: expected a relative tolerance in [1e-15, 0.1], got " + format_number(a.tolerance));
    request.tolerance = a.tolerance_given ? a.tolerance : accuracy.eigensolver_tolerance;  // explicit wins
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
    request.tuning.layout = layout;
    request.tuning.memory_per_rank = memory;
    if (a.plan)
        return print_plan(a,
                          in_parts ? plan_spectrum(*slab, law, request, a.file) : plan_spectrum(*whole, law, request));
    Progress progress("modes");
    progress.update("solving (" + a.solver + ")", 0.1);
    const Spectrum s =
        in_parts ? compute_spectrum(*slab, law, request, a.file) : compute_spectrum(*whole, law, request);
    slab.reset();
    whole.reset();
    progress.done();
    refuse_unused_petsc_options(OptionRanks::every_rank);  // before the output: a refused run leaves none
    const ModeFileMetadata meta{a.file, law.alpha, law.sides, request.hessian.stressed, request.hessian.mass_weighted};
    if (world_size() > 1) {
        CollectiveOutput out(a.output);
        write_modes_collective(out.temporary_path(), s, meta);
        std::exception_ptr failure;  // rank 0's, on every rank: none waits in commit() for it
        if (world_rank() == 0) {
            try {
                write_accuracy_attributes(out.temporary_path(), accuracy, modes_outputs);
            } catch (...) {
                failure = std::current_exception();
            }
        }
        throw_if_any_rank_failed(failure);
        out.commit();
    } else {
        AtomicOutput out(a.output);
        write_modes(out.temporary_path(), s, meta);
        write_accuracy_attributes(out.temporary_path(), accuracy, modes_outputs);
        out.commit();
    }
    double max_residual = 0;
    for (double r : s.residuals) max_residual = std::max(max_residual, r);
    const std::vector<double> peaks = a.json ? peak_per_rank() : std::vector<double>{};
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
                            {"residual_bound", s.residual_bound},
                            {"zero_threshold", s.zero_threshold},
                            {"certified", s.certified},
                            {"inertia_below", s.inertia_below},
                            {"inertia_shift", s.inertia_shift},
                            {"omega_min", s.size() ? nlohmann::json(s.frequencies.front()) : nlohmann::json(nullptr)},
                            {"omega_max", s.size() ? nlohmann::json(s.frequencies.back()) : nlohmann::json(nullptr)},
                            {"ranks", world_size()},
                            {"layout", to_string(s.layout)},
                            {"peak_memory_bytes_per_rank", peaks},
                            {"accuracy", to_string(accuracy.level)},
                            {"tolerance", request.tolerance},
                            {"seconds", s.seconds}};
        print_json(j);
        return 0;
    }
    std::printf("wrote %s: %zu modes of N = %zu (%s, alpha = %g, %s, %s), %.3f s on %d rank(s)%s\n", a.output.c_str(),
                s.size(), s.n, s.solver.c_str(), law.alpha, to_string(law.sides).c_str(),
                request.hessian.stressed ? "stressed" : "unstressed", s.seconds, world_size(),
                world_size() > 1 ? (", layout " + to_string(s.layout)).c_str() : "");
    std::printf("  rattlers %zu, translations removed %zu, unexpected zero modes %zu, negative modes %zu\n",
                s.n_rattlers, s.n_zero_removed, s.n_zero_unexpected, s.n_negative);
    if (s.size())
        std::printf("  omega in [%.6g, %.6g], max |Kv - kv| = %.3e (%.3e k_max)\n", s.frequencies.front(),
                    s.frequencies.back(), max_residual, s.k_max > 0 ? max_residual / s.k_max : 0.0);
    if (s.inertia_below >= 0)
        std::printf("  certified: %lld eigenvalues of K below k = %.6g by inertia (translations included if k > 0)\n",
                    static_cast<long long>(s.inertia_below), s.inertia_shift);
    else if (!s.certified) std::printf("  not certified (--no-certify): no inertia count checked for missed modes\n");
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
                  app.add_option("--layout", a->layout,
                                 "on several ranks: replicated (K and a factor on every rank, fastest), "
                                 "distributed (one factor over the ranks, least memory) or auto (the fastest "
                                 "whose predicted peak fits --memory-per-rank)")
                      ->default_str("auto");
                  app.add_option("--memory-per-rank", a->memory,
                                 "bytes each rank may use, for --layout auto (K, M, G, T: powers of 1024)")
                      ->default_str("node memory / ranks on the node");
                  app.add_flag("--plan", a->plan,
                               "print the route, its predicted peak memory per rank and why; solve nothing");
                  app.add_flag("--no-certify", a->no_certify,
                               "skip the inertia count (one indefinite factorization) that checks a --lowest K "
                               "solve for missed modes (default: certify)");
                  app.add_option("--tolerance", a->tolerance,
                                 "relative tolerance of the iterative solvers; --accuracy sets it: "
                                     + per_level([](const AccuracySettings& x) {
                                           return format_number(x.eigensolver_tolerance);
                                       }))
                      ->check(positive_number())  // the range and NaN: run_modes
                      ->capture_default_str()
                      ->each([a](const std::string&) { a->tolerance_given = true; });
                  add_accuracy_option(app, a->accuracy, "--tolerance", modes_outputs);
                  app.add_option("--output,-o", a->output, "output mode file (HDF5)");
                  app.add_flag("--json", a->json, "print a one-line JSON summary on stdout");
                  return [a, &app] { return run_modes(*a, app); };
              });

}  // namespace
}  // namespace jamvib::cli
