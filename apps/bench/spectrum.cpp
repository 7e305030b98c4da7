// jamvib-bench-spectrum: the numbers of issue 3, measured side by side with scipy/numpy.
//   dense N (all modes + vectors), lowest K at large N (SLEPc shift-invert, run under mpirun),
//   slicing throughput, and scipy eigsh (shift-invert) / numpy eigh on the same matrices.
// Large packings: random positions at φ ≈ 0.86 quenched with jamvib::minimize (a mechanically
// stable packing, not at a controlled Δφ), because `jamvib pack` is slow at N = 1e5. A quench
// at N = 1e5..1e6 takes minutes to an hour, so --save-packing keeps it and --packing reuses it.
// Peak memory is getrusage's ru_maxrss of each rank (monotone: "peak so far" after each
// stage), summed over the ranks; the python side's peak is reported separately.
// Arguments the benchmark does not know (-eps_ncv 160, -mat_mumps_icntl_7 5, ...) go to PETSc.
#include <sys/resource.h>

#include <unistd.h>
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "bench_common.hpp"
#include "core/process.hpp"
#include "io/h5file.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/io.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"

using namespace jamvib;
using clock_type = std::chrono::steady_clock;

namespace {

double since(clock_type::time_point t0) { return std::chrono::duration<double>(clock_type::now() - t0).count(); }

using bench::quenched;  // solver timings where Δφ does not matter

/// Peak resident memory so far, in GB: {sum over ranks, largest rank}.
nlohmann::json peak_memory() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    const double gb = double(u.ru_maxrss) / (1024.0 * 1024.0);  // ru_maxrss is in kB on Linux
    std::vector<double> per_rank(std::size_t(world_size()), 0.0);
    per_rank[std::size_t(world_rank())] = gb;
    allreduce_sum(per_rank);
    double sum = 0, max = 0;
    for (double x : per_rank) {
        sum += x;
        max = std::max(max, x);
    }
    return {{"sum_gb", sum}, {"max_rank_gb", max}, {"per_rank_gb", per_rank}};
}

double children_peak_gb() {
    rusage u{};
    getrusage(RUSAGE_CHILDREN, &u);
    return double(u.ru_maxrss) / (1024.0 * 1024.0);
}

nlohmann::json stages(const Spectrum& s) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& [name, sec] : s.stage_seconds) j[name] = sec;
    return j;
}

double max_residual(const Spectrum& s) {
    double res = 0;
    for (double x : s.residuals) res = std::max(res, x);
    return res;
}

/// Writes the reduced K (rows of non-rattlers) as COO for the scipy/numpy comparison.
void write_matrix(const std::string& path, const Packing& p, const PairLaw& law) {
    std::vector<std::int64_t> dof(2 * p.size(), -1);
    std::int64_t m = 0;
    for (std::size_t i = 0; i < p.size(); ++i)
        if (!p.rattler[i]) {
            dof[2 * i] = m++;
            dof[2 * i + 1] = m++;
        }
    std::vector<double> row, col, val;
    for (const Triplet& t : hessian_triplets(p, law, {})) {
        if (dof[t.row] < 0 || dof[t.col] < 0) continue;
        row.push_back(double(dof[t.row]));
        col.push_back(double(dof[t.col]));
        val.push_back(t.value);
    }
    h5::File f = h5::File::create(path);
    f.write("/row", row, {hsize_t(row.size())});
    f.write("/col", col, {hsize_t(col.size())});
    f.write("/value", val, {hsize_t(val.size())});
    f.write_attribute("/", "m", std::int64_t(m));
    f.close();
}

nlohmann::json run_python(const std::string& script, const std::vector<std::string>& args) {
    const std::string out = "/tmp/jamvib_bench_spectrum_py_" + std::to_string(getpid()) + ".json";
    std::vector<std::string> argv{"/usr/bin/python3", script};
    argv.insert(argv.end(), args.begin(), args.end());
    detail::ProcessOptions po;
    po.stdout_path = out;
    const detail::ProcessResult r = detail::run_process(argv, po);
    if (!r.started || r.status != 0) {
        std::remove(out.c_str());
        return {{"error", "python failed: " + detail::quoted_command(argv) + (r.error.empty() ? "" : ": " + r.error)}};
    }
    std::ifstream in(out);
    nlohmann::json j = nlohmann::json::parse(in);
    std::remove(out.c_str());
    j["peak_memory_gb"] = children_peak_gb();  // largest child so far (ru_maxrss of children)
    return j;
}

/// The large packing: read from \p path, or quenched (rank 0 only, then shared through a file
/// so that P ranks do not quench P times) and optionally kept at \p save.
Packing large_packing(const std::string& path, const std::string& save, std::size_t n, double& seconds) {
    const auto t0 = clock_type::now();
    if (!path.empty()) {
        Packing p = read_packing(path);
        seconds = since(t0);
        return p;
    }
    std::vector<double> pid{double(getpid())};
    broadcast(pid);  // rank 0's pid names the shared temporary file on every rank
    const std::string file =
        !save.empty() ? save : "/tmp/jamvib_bench_spectrum_packing_" + std::to_string(std::int64_t(pid[0])) + ".h5";
    if (world_rank() == 0) write_packing(file, quenched(n, 2, 0.86));
    barrier();
    Packing p = read_packing(file);  // every rank, rank 0 included: one packing everywhere
    barrier();
    if (save.empty() && world_rank() == 0) std::remove(file.c_str());
    seconds = since(t0);
    return p;
}

}  // namespace

int run(const CLI::App& app, std::size_t dense_n, std::size_t large_n, std::size_t lowest, std::size_t slice_modes,
        std::size_t scipy_max_n, std::size_t slice_block, std::size_t tile, bool one_factor, const std::string& script,
        const std::string& packing_path, const std::string& save_path, const std::string& output, bool skip_python,
        bool slepc_slicing);

int main(int argc, char** argv) {
    CLI::App app{"jamvib spectrum benchmark (issue 3); unknown -options go to PETSc/SLEPc"};
    std::size_t dense_n = 2048, large_n = 100000, lowest = 100, slice_modes = 1000, scipy_max_n = 300000,
                slice_block = 100;
    std::size_t tile = 1;
    bool one_factor = false;
    // The comparison script sits beside this source file.
    std::string script = std::string(__FILE__).substr(0, std::string(__FILE__).rfind('/')) + "/spectrum_scipy.py";
    std::string packing_path, save_path, output;
    bool skip_python = false, slepc_slicing = false;
    app.add_option("--dense-n", dense_n, "disks for the dense benchmark (0 skips)");
    app.add_option("--large-n", large_n, "disks for shift-invert and slicing when quenched here (0 skips)");
    app.add_option("--packing", packing_path, "large packing to load instead of quenching one")
        ->check(CLI::ExistingFile);
    app.add_option("--save-packing", save_path, "keep the quenched large packing in this file");
    app.add_option("--tile", tile, "repeat the large packing K x K times (K^2 N disks) before the solves")
        ->check(CLI::Range(1, 64));
    app.add_option("--lowest", lowest, "modes for shift-invert (0 skips)");
    app.add_option("--slice-modes", slice_modes, "modes for the slicing throughput (0 skips)");
    app.add_option("--slice-block", slice_block, "slicing: modes per slice (SolverTuning::slice_block)");
    app.add_flag("--one-factor", one_factor, "several ranks: one distributed factorization (Layout::distributed)");
    app.add_option("--scipy-max-n", scipy_max_n, "largest N for the scipy eigsh comparison");
    app.add_option("--scipy-script", script, "the comparison script");
    app.add_option("--output", output, "also write the JSON report to this file");
    app.add_flag("--no-python", skip_python, "skip the scipy/numpy comparison");
    app.add_flag("--slepc-slicing", slepc_slicing,
                 "with --slice-modes: also SLEPc's own slicing (-eps_all) on the same interval, side by side");
    app.allow_extras();
    if (const auto status = jamvib::bench::parse_command_line(app, argc, argv)) return *status;
    // Extras are PETSc/SLEPc options and their values (one dash); a '--' word is a typo.
    for (const std::string& extra : app.remaining())
        if (extra.rfind("--", 0) == 0) {
            std::fprintf(stderr,
                         "jamvib-bench-spectrum: error: unknown option '%s' (PETSc/SLEPc options take one dash)\n",
                         extra.c_str());
            return 2;
        }
    if (slice_modes > 0 && lowest <= 1) {
        // The slicing interval is estimated from the shift-invert run's modes.
        std::fprintf(stderr, "jamvib-bench-spectrum: --slice-modes needs --lowest > 1 for its interval estimate\n");
        return 2;
    }
    try {
        return run(app, dense_n, large_n, lowest, slice_modes, scipy_max_n, slice_block, tile, one_factor, script,
                   packing_path, save_path, output, skip_python, slepc_slicing);
    } catch (const Error& e) {
        std::fprintf(stderr, "jamvib-bench-spectrum: %s\n", e.what());
        return e.kind() == ErrorKind::input ? 2 : 1;
    }
}

int run(const CLI::App& app, std::size_t dense_n, std::size_t large_n, std::size_t lowest, std::size_t slice_modes,
        std::size_t scipy_max_n, std::size_t slice_block, std::size_t tile, bool one_factor, const std::string& script,
        const std::string& packing_path, const std::string& save_path, const std::string& output, bool skip_python,
        bool slepc_slicing) {
    const Session session(app.remaining());
    const bool root = world_rank() == 0;
    nlohmann::json report = {{"ranks", world_size()}, {"petsc_options", app.remaining()}, {"one_factor", one_factor}};
    if (const char* t = std::getenv("OPENBLAS_NUM_THREADS")) report["openblas_num_threads"] = t;
    {
        char host[256] = {0};
        gethostname(host, sizeof host - 1);
        double load[3] = {0, 0, 0};
        getloadavg(load, 3);
        report["host"] = host;
        report["load_average_at_start"] = {load[0], load[1], load[2]};
    }
    const PairLaw law{1.0, Sides::single, 1.0};
    if (dense_n > 0) {
        auto t0 = clock_type::now();
        const Packing p = quenched(dense_n, 1, 0.86);
        const double make = since(t0);
        SpectrumRequest r;
        r.vectors = true;
        t0 = clock_type::now();
        const Spectrum s = dense_spectrum(p, law, r);
        const double seconds = since(t0);
        nlohmann::json j = {{"n", dense_n},
                            {"rows", s.n_dof},
                            {"modes", s.size()},
                            {"seconds", seconds},
                            {"packing_seconds", make},
                            {"max_residual_over_kmax", max_residual(s) / s.k_max},
                            {"n_zero_unexpected", s.n_zero_unexpected}};
        if (root && !skip_python) {
            // (one file per process, removed after use, as for the large matrix below)
            const std::string mat = "/tmp/jamvib_bench_dense_" + std::to_string(getpid()) + ".h5";
            write_matrix(mat, p, law);
            const auto py = run_python(script, {"eigh", mat});
            std::remove(mat.c_str());
            j["numpy"] = py;
            if (py.contains("seconds")) j["numpy_over_jamvib"] = py["seconds"].get<double>() / seconds;
        }
        report["dense"] = j;
        if (root) std::printf("dense N=%zu: %zu modes with vectors in %.2f s\n", dense_n, s.size(), seconds);
    }
    if (large_n > 0 || !packing_path.empty()) {
        double make = 0;
        const Packing p = bench::tiled(large_packing(packing_path, save_path, large_n, make), tile);
        const std::size_t n = p.size();
        report["packing"] = {{"n", n},
                             {"tile", tile},
                             {"file", packing_path.empty() ? save_path : packing_path},
                             {"seconds", make},
                             {"loaded", !packing_path.empty()},
                             {"peak_memory", peak_memory()}};
        if (root) std::printf("packing N=%zu ready in %.1f s\n", n, make);
        Spectrum s;
        if (lowest > 0) {
            SpectrumRequest r;
            r.which = SpectrumRequest::Which::lowest;
            r.count = lowest;
            r.tuning.layout = one_factor ? Layout::distributed : Layout::automatic;
            barrier();
            const auto t0 = clock_type::now();
            s = slepc_spectrum(p, law, r, SolverKind::shift_invert);
            const double seconds = since(t0);
            nlohmann::json j = {{"n", n},
                                {"rows", s.n_dof},
                                {"modes", s.size()},
                                {"seconds", seconds},
                                {"stages", stages(s)},
                                {"max_residual_over_kmax", max_residual(s) / s.k_max},
                                {"k_max", s.k_max},
                                {"lowest_k", s.eigenvalues.front()},
                                {"highest_k", s.eigenvalues.back()},
                                {"n_rattlers", s.n_rattlers},
                                {"n_zero_unexpected", s.n_zero_unexpected},
                                {"peak_memory", peak_memory()}};
            if (root)
                std::printf("shift-invert N=%zu: lowest %zu in %.2f s, max residual %.1e k_max, peak %.2f GB\n", n,
                            s.size(), seconds, max_residual(s) / s.k_max, j["peak_memory"]["sum_gb"].get<double>());
            if (root && !skip_python && n <= scipy_max_n) {
                const std::string mat = "/tmp/jamvib_bench_large_" + std::to_string(getpid()) + ".h5";
                write_matrix(mat, p, law);
                const auto py = run_python(script, {"eigsh", mat, std::to_string(lowest)});
                std::remove(mat.c_str());
                j["scipy"] = py;
                if (py.contains("seconds")) {
                    j["scipy_over_jamvib"] = py["seconds"].get<double>() / seconds;
                    std::printf("  scipy eigsh(sigma): %.2f s (ratio scipy/jamvib %.2f)\n", py["seconds"].get<double>(),
                                py["seconds"].get<double>() / seconds);
                }
            } else if (root && !skip_python) {
                j["scipy"] = {{"skipped", "N above --scipy-max-n"}};
            }
            report["shift_invert"] = j;
        }
        if (slice_modes > 0) {
            SpectrumRequest q;
            q.which = SpectrumRequest::Which::range;
            if (s.size() > 1) {
                // An interval holding about the lowest slice_modes modes, from the 2D Debye
                // estimate that the mode count grows like ω² (inertia decides inside the solver).
                q.omega_min = 0.5 * s.frequencies.front();
                q.omega_max = s.frequencies.back() * std::sqrt(double(slice_modes) / double(s.size()));
            } else {
                numerical_error("slicing: the shift-invert run returned " + std::to_string(s.size())
                                + " modes, too few for the interval estimate");
            }
            q.tuning.slice_block = slice_block;
            q.tuning.layout = one_factor ? Layout::distributed : Layout::automatic;
            barrier();
            const auto t0 = clock_type::now();
            const Spectrum sl = slepc_spectrum(p, law, q, SolverKind::slicing);
            const double sec = since(t0);
            double res = max_residual(sl);
            report["slicing"] = {{"n", n},
                                 {"modes", sl.size()},
                                 {"seconds", sec},
                                 {"slices", sl.slices},
                                 {"omega_range", {q.omega_min, q.omega_max}},
                                 {"stages", stages(sl)},
                                 {"max_residual_over_kmax", res / sl.k_max},
                                 {"pairs_per_second", double(sl.size()) / sec},
                                 {"peak_memory", peak_memory()}};
            if (root)
                std::printf("slicing N=%zu: %zu modes in %.2f s (%.1f pairs/s), %zu slices, max residual %.1e k_max\n",
                            n, sl.size(), sec, double(sl.size()) / sec, sl.slices, res / sl.k_max);
            if (slepc_slicing) {
                // SLEPc's own EPS_ALL slicing on the same interval (route_slepc_slicing.cpp).
                q.solver_options = {"-eps_all"};
                barrier();
                const auto t1 = clock_type::now();
                Spectrum ss;
                try {
                    ss = slepc_spectrum(p, law, q, SolverKind::slicing);
                } catch (const Error& e) {
                    // A numerical failure of SLEPc's route (a pair above the residual bound, a
                    // count mismatch) is a result of the comparison, not the end of the run.
                    if (e.kind() != ErrorKind::numerical) throw;
                    report["slepc_slicing"] = {{"n", n}, {"seconds", since(t1)}, {"error", e.what()}};
                    if (root) std::printf("SLEPc slicing N=%zu: failed: %s\n", n, e.what());
                }
                const double sec1 = since(t1);
                double diff = 0;
                if (!report.contains("slepc_slicing"))
                    for (std::size_t k = 0; k < std::min(ss.size(), sl.size()); ++k)
                        diff = std::max(diff, std::abs(ss.eigenvalues[k] - sl.eigenvalues[k]));
                if (!report.contains("slepc_slicing"))
                    report["slepc_slicing"] = {{"n", n},
                                               {"modes", ss.size()},
                                               {"seconds", sec1},
                                               {"stages", stages(ss)},
                                               {"max_residual_over_kmax", max_residual(ss) / ss.k_max},
                                               {"max_eigenvalue_difference_over_kmax", diff / ss.k_max},
                                               {"slepc_over_jamvib", sec1 / sec},
                                               {"peak_memory", peak_memory()}};
                if (root && !report["slepc_slicing"].contains("error"))
                    std::printf("SLEPc slicing N=%zu: %zu modes in %.2f s (%.2f x jamvib's), max |dk| %.1e k_max\n", n,
                                ss.size(), sec1, sec1 / sec, diff / ss.k_max);
            }
        }
    }
    if (root) {
        std::printf("%s\n", report.dump().c_str());
        if (!output.empty()) {
            AtomicOutput out(output);
            std::ofstream(out.temporary_path()) << report.dump(2) << "\n";
            out.commit();
        }
    }
    return 0;
}
