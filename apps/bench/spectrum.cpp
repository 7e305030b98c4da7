// jamvib-bench-spectrum: the numbers of issue 3, measured side by side with scipy/numpy.
//   dense N (all modes + vectors), lowest K at large N (SLEPc shift-invert, run under mpirun),
//   slicing throughput, and scipy eigsh (shift-invert) / numpy eigh on the same matrices.
// Large packings: random positions at φ ≈ 0.86 quenched with jamvib::minimize (a mechanically
// stable packing, not at a controlled Δφ), because `jamvib pack` is slow at N = 1e5.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "io/h5file.hpp"
#include "bench_common.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/parallel.hpp"
#include "jamvib/spectrum.hpp"

using namespace jamvib;
using clock_type = std::chrono::steady_clock;

namespace {

double since(clock_type::time_point t0) { return std::chrono::duration<double>(clock_type::now() - t0).count(); }

using bench::quenched;  // solver timings where Δφ does not matter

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

nlohmann::json run_python(const std::string& script, const std::string& args) {
    const std::string out = "/tmp/jamvib_bench_spectrum_py.json";
    const std::string cmd = "/usr/bin/python3 " + script + " " + args + " > " + out;
    if (std::system(cmd.c_str()) != 0) return {{"error", "python failed: " + cmd}};
    std::ifstream in(out);
    return nlohmann::json::parse(in);
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"jamvib spectrum benchmark (issue 3)"};
    std::size_t dense_n = 2048, large_n = 100000, lowest = 100, slice_modes = 1000;
    // The comparison script sits beside this source file.
    std::string script = std::string(__FILE__).substr(0, std::string(__FILE__).rfind('/')) + "/spectrum_scipy.py";
    bool skip_python = false;
    app.add_option("--dense-n", dense_n, "disks for the dense benchmark (0 skips)");
    app.add_option("--large-n", large_n, "disks for shift-invert and slicing (0 skips)");
    app.add_option("--lowest", lowest, "modes for shift-invert");
    app.add_option("--slice-modes", slice_modes, "modes for the slicing throughput");
    app.add_option("--scipy-script", script, "the comparison script");
    app.add_flag("--no-python", skip_python, "skip the scipy/numpy comparison");
    CLI11_PARSE(app, argc, argv);
    const Session session;
    const bool root = world_rank() == 0;
    nlohmann::json report = {{"ranks", world_size()}};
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
        double res = 0;
        for (double x : s.residuals) res = std::max(res, x);
        nlohmann::json j = {{"n", dense_n}, {"rows", s.n_dof}, {"modes", s.size()}, {"seconds", seconds},
                            {"packing_seconds", make}, {"max_residual_over_kmax", res / s.k_max},
                            {"n_zero_unexpected", s.n_zero_unexpected}};
        if (root && !skip_python) {
            write_matrix("/tmp/jamvib_bench_dense.h5", p, law);
            const auto py = run_python(script, "eigh /tmp/jamvib_bench_dense.h5");
            j["numpy"] = py;
            if (py.contains("seconds")) j["numpy_over_jamvib"] = py["seconds"].get<double>() / seconds;
        }
        report["dense"] = j;
        if (root) std::printf("dense N=%zu: %zu modes with vectors in %.2f s\n", dense_n, s.size(), seconds);
    }
    if (large_n > 0) {
        auto t0 = clock_type::now();
        const Packing p = quenched(large_n, 2, 0.86);
        const double make = since(t0);
        SpectrumRequest r;
        r.which = SpectrumRequest::Which::lowest;
        r.count = lowest;
        t0 = clock_type::now();
        const Spectrum s = slepc_spectrum(p, law, r, SolverKind::shift_invert);
        const double seconds = since(t0);
        double res = 0;
        for (double x : s.residuals) res = std::max(res, x);
        nlohmann::json j = {{"n", large_n}, {"rows", s.n_dof}, {"modes", s.size()}, {"seconds", seconds},
                            {"packing_seconds", make}, {"max_residual_over_kmax", res / s.k_max},
                            {"n_rattlers", s.n_rattlers}, {"n_zero_unexpected", s.n_zero_unexpected}};
        if (root && !skip_python) {
            write_matrix("/tmp/jamvib_bench_large.h5", p, law);
            const auto py = run_python(script, "eigsh /tmp/jamvib_bench_large.h5 " + std::to_string(lowest));
            j["scipy"] = py;
            if (py.contains("seconds")) j["scipy_over_jamvib"] = py["seconds"].get<double>() / seconds;
        }
        report["shift_invert"] = j;
        if (root) std::printf("shift-invert N=%zu: lowest %zu in %.2f s\n", large_n, s.size(), seconds);
        if (slice_modes > 0 && s.size() > 0) {
            // The interval holding (about) the lowest slice_modes modes, from a first estimate
            // that ω grows like the lowest modes do (bisected by inertia inside the solver).
            SpectrumRequest q;
            q.which = SpectrumRequest::Which::range;
            q.omega_min = 0.5 * s.frequencies.front();
            q.omega_max = s.frequencies.back() * std::sqrt(double(slice_modes) / double(s.size()));
            q.slice_block = 100;
            t0 = clock_type::now();
            const Spectrum sl = slepc_spectrum(p, law, q, SolverKind::slicing);
            const double sec = since(t0);
            report["slicing"] = {{"n", large_n}, {"modes", sl.size()}, {"seconds", sec}, {"slices", sl.slices},
                                 {"pairs_per_second", double(sl.size()) / sec}};
            if (root) std::printf("slicing N=%zu: %zu modes in %.2f s (%.1f pairs/s)\n", large_n, sl.size(), sec, double(sl.size()) / sec);
        }
    }
    if (root) std::printf("%s\n", report.dump().c_str());
    return 0;
}
