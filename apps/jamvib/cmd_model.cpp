// jamvib model three-disk: the paper's appendix model as an ordinary packing file, and
// optionally its force-magnitude map (Fig. 5 b,c).
#include <cstdio>
#include <sstream>

#include "checks.hpp"
#include "command.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/models.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib::cli {
namespace {

struct ModelArgs {
    std::string angles = "108,115.2,136.8";
    double compression = 2e-2;
    double alpha = 1.5;
    std::string sides = "single";
    std::string output, force_map;
    std::size_t grid = 201;
    double half_width = 0;  // 0: 3Δσ
    bool json = false;
};

std::array<double, 3> parse_angles(const std::string& text) {
    std::array<double, 3> a{};
    std::stringstream in(text);
    std::string item;
    std::size_t k = 0;
    while (std::getline(in, item, ',')) {
        JAMVIB_VERIFY(k < 3, "--angles: expected three comma-separated angles in degrees, got '" + text + "'");
        try {
            std::size_t used = 0;
            a[k] = std::stod(item, &used);
            JAMVIB_VERIFY(used == item.size(), "--angles: '" + item + "' is not a number");
        } catch (const std::logic_error&) {
            input_error("--angles: '" + item + "' is not a number");
        }
        ++k;
    }
    JAMVIB_VERIFY(k == 3, "--angles: expected three comma-separated angles in degrees, got '" + text + "'");
    return a;
}

int run_three_disk(const ModelArgs& a) {
    JAMVIB_VERIFY(!a.output.empty(), "model three-disk: --output FILE is required");
    ThreeDiskOptions o;
    o.bond_angles_deg = parse_angles(a.angles);
    o.compression = a.compression;
    o.alpha = a.alpha;
    o.sides = parse_sides(a.sides, "--sides");
    // Every option and both output paths are checked before anything is written.
    const auto check = check_output(a.output, {});
    std::unique_ptr<AtomicOutput> check_map;
    if (!a.force_map.empty()) {
        refuse_overwriting_inputs(a.force_map, {a.output}, "--force-map");
        check_map = check_output(a.force_map, {}, "--force-map");
    }
    MinimizeResult r;
    const Packing p = make_three_disk(o, &r);
    const PairLaw law = three_disk_law(o);
    const Spectrum s = dense_spectrum(p, law);
    const double half_width = a.half_width > 0 ? a.half_width : 3.0 * o.compression * o.diameter;
    const ForceMap map = a.force_map.empty() ? ForceMap{} : three_disk_force_map(p, law, a.grid, a.grid, half_width);
    refuse_unused_petsc_options(OptionRanks::every_rank);  // before the outputs: a refused run leaves none
    write_packing(a.output, p);
    if (!a.force_map.empty()) write_force_map(a.force_map, map);
    if (a.json) {
        print_json({{"output", a.output},
                    {"force_map", a.force_map.empty() ? nlohmann::json(nullptr) : nlohmann::json(a.force_map)},
                    {"angles", o.bond_angles_deg},
                    {"compression", o.compression},
                    {"alpha", o.alpha},
                    {"sides", to_string(o.sides)},
                    {"position", {p.position[0], p.position[1]}},
                    {"relative_residual", r.relative_residual},
                    {"frequencies", s.frequencies}});
    } else {
        std::printf("wrote %s: mobile disk at (%.15g, %.15g), |sum F|/<F> = %.2e\n", a.output.c_str(), p.position[0],
                    p.position[1], r.relative_residual);
        if (s.size() == 2)
            std::printf("  eigenfrequencies omega_1 = %.10g, omega_2 = %.10g (ratio %.6f)\n", s.frequencies[0],
                        s.frequencies[1], s.frequencies[1] / s.frequencies[0]);
        if (!a.force_map.empty())
            std::printf("  force map %zux%zu over +-%.3g sigma: %s\n", a.grid, a.grid, half_width, a.force_map.c_str());
    }
    return 0;
}

Registrar reg(
    "model", "Model systems written as ordinary packing files (three-disk: the paper's appendix model)",
    [](CLI::App& app) -> std::function<int()> {
        auto a = std::make_shared<ModelArgs>();
        app.require_subcommand(1);
        CLI::App* td = app.add_subcommand(
            "three-disk", "one mobile disk confined by three fixed disks, compressed by (1+Delta) and minimized");
        td->add_option("--angles", a->angles, "bond angles theta12,theta23,theta31 in degrees (sum 360)")
            ->capture_default_str();
        td->add_option("--compression", a->compression, "Delta: sigma' = (1+Delta) sigma, in (0, 0.1]")
            ->check(positive_number())
            ->capture_default_str();
        td->add_option("--alpha", a->alpha, "pair law exponent (1.5 Hertz)")
            ->check(positive_number())
            ->capture_default_str();
        td->add_option("--sides", a->sides, "single (repulsive) or double (bonds also pull)")->capture_default_str();
        td->add_option("--output,-o", a->output, "output packing file (HDF5, H5MD)");
        td->add_option("--force-map", a->force_map, "also write |sum_j F_ij| over the mobile disk's position");
        td->add_option("--grid", a->grid, "force map points per axis")->check(count_in(2, 4000))->capture_default_str();
        td->add_option("--half-width", a->half_width, "force map half width in sigma (default 3 Delta)")
            ->check(positive_number());
        td->add_flag("--json", a->json, "print a one-line JSON summary on stdout");
        return [a] { return run_three_disk(*a); };
    });

}  // namespace
}  // namespace jamvib::cli
