// jamvib info: what a packing file holds and how well it is balanced.
#include <cstdio>

#include "command.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/io.hpp"
#include "jamvib/precision.hpp"
#include "summary_json.hpp"

namespace jamvib::cli {
namespace {

struct InfoArgs {
    std::string file;
    bool json = false;
};

int run_info(const InfoArgs& a) {
    const Packing p = read_packing(a.file);
    const PackingSummary s = summarize(p, PairLaw{p.parameters.alpha, p.parameters.sides, 1.0});
    if (a.json) {
        auto j = summary_json(p, s);
        j["file"] = a.file;
        j["box"] = {p.box.edges[0], p.box.edges[1]};
        j["periodic"] = p.box.periodic;
        j["seconds"] = 0.0;
        if (!p.position_low.empty())
            j["max_force_residual_extended"] =
                extended_residual(p, PairLaw{p.parameters.alpha, p.parameters.sides, 1.0}).relative;
        print_json(j);
        return 0;
    }
    std::printf("%s\n  N = %zu (%zu rattlers), box %.10g x %.10g (%s)\n", a.file.c_str(), s.n, s.n_rattlers,
                p.box.edges[0], p.box.edges[1], p.box.periodic ? "periodic" : "open");
    std::printf("  phi = %.12f, phi_J = %.12f, delta_phi = %.4e, alpha = %g, sides = %s\n", s.phi, s.phi_j, s.delta_phi,
                s.alpha, to_string(p.parameters.sides).c_str());
    bool any_fixed = false;
    for (auto f : p.fixed) any_fixed = any_fixed || f;
    std::printf("  contacts %zu, isostatic %s = %zu%s\n", s.n_contacts,
                (p.box.periodic && !any_fixed) ? "2N'-1" : "2N' (fixed walls)", s.isostatic_contacts,
                s.n_contacts == s.isostatic_contacts ? " (isostatic)" : "");
    const std::size_t mobile = p.mobile_count();
    std::printf(
        "  energy per mobile disk E/N %.6e (N = %zu, total %.6e), pressure %.6e, <|F|> %.6e, "
        "max|sum F|/<F> %.3e\n",
        mobile ? s.energy / double(mobile) : 0.0, mobile, s.energy, s.pressure, s.mean_contact_force,
        s.max_force_residual);
    if (!p.position_low.empty())
        std::printf("  extended-precision positions: max|sum F|/<F> %.3e (double-double)\n",
                    extended_residual(p, PairLaw{p.parameters.alpha, p.parameters.sides, 1.0}).relative);
    return 0;
}

Registrar reg("info", "Summarize a packing file", [](CLI::App& app) -> std::function<int()> {
    auto a = std::make_shared<InfoArgs>();
    app.add_option("file", a->file, "packing file")->required();
    app.add_flag("--json", a->json, "print a one-line JSON summary on stdout");
    return [a] { return run_info(*a); };
});

}  // namespace
}  // namespace jamvib::cli
