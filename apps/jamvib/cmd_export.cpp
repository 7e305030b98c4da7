// jamvib export: a packing in the formats other tools read (LAMMPS, OVITO/ASE, plain text).
#include <cstdio>
#include <filesystem>

#include "checks.hpp"
#include "command.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/export.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib::cli {
namespace {

struct ExportArgs {
    std::string file, output, format;
    double alpha = 0;  // 0 = the packing's
    bool json = false;
};

int run_export(const ExportArgs& a) {
    if (world_rank() != 0) return 0;  // one small file: rank 0 writes it
    JAMVIB_VERIFY(!a.output.empty(), "export: --output FILE is required");
    const ExportFormat format = parse_export_format(a.format);
    const Packing p = read_packing(a.file);
    const PairLaw law{a.alpha > 0 ? a.alpha : p.parameters.alpha, Sides::single, 1.0};
    std::vector<std::string> outputs{a.output};
    if (format == ExportFormat::lammps_data) outputs = {a.output, a.output + ".table", a.output + ".in"};
    for (const std::string& o : outputs) (void)check_output(o, {a.file});  // before any file is written
    refuse_unused_petsc_options(OptionRanks::this_rank);  // the other ranks wait: rank 0's reads are all
    const ExportResult r = export_packing(p, a.output, format, law);
    const double energy = summarize(p, law).energy;
    if (a.json) {
        print_json({{"file", a.file},
                    {"format", a.format},
                    {"outputs", r.files},
                    {"n", p.size()},
                    {"alpha", law.alpha},
                    {"atom_types", r.atom_types},
                    {"potential_energy", energy}});
        return 0;
    }
    std::printf("wrote %s (%s): N = %zu", a.output.c_str(), a.format.c_str(), p.size());
    if (format == ExportFormat::lammps_data)
        std::printf(
            ", %zu atom types, with %s.table (alpha = %g) and %s.in; `lmp -in %s.in` run in that folder "
            "prints pe = %.17g (total, epsilon)",
            r.atom_types, a.output.c_str(), law.alpha, a.output.c_str(),
            std::filesystem::path(a.output).filename().c_str(), energy);
    std::printf("\n");
    return 0;
}

Registrar reg("export",
              "Write a packing as a LAMMPS data file (with the law tabulated and an input script), extended XYZ "
              "(OVITO, ASE) or plain text",
              [](CLI::App& app) -> std::function<int()> {
                  auto a = std::make_shared<ExportArgs>();
                  app.add_option("file", a->file, "packing file (HDF5)")->required();
                  app.add_option("--format", a->format, "lammps-data, xyz or text")->required();
                  app.add_option("--output,-o", a->output,
                                 "output file (lammps-data also writes OUTPUT.table, OUTPUT.in)");
                  app.add_option("--alpha", a->alpha, "law exponent of the LAMMPS table (default: the packing's)")
                      ->check(positive_number())
                      ->default_str("");
                  app.add_flag("--json", a->json, "print a one-line JSON summary on stdout");
                  return [a] { return run_export(*a); };
              });

}  // namespace
}  // namespace jamvib::cli
