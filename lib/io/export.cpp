// Writers for LAMMPS data files (with the law as a table and an input script), extended XYZ
// and plain text.
#include "jamvib/export.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <utility>

#include "jamvib/error.hpp"
#include "jamvib/io.hpp"

namespace jamvib {

namespace {

// "%.17g": every double written so that reading it back gives the same double.
std::string exact(double x) {
    char b[32];
    std::snprintf(b, sizeof b, "%.17g", x);
    return b;
}

void write_text_file(const std::string& path, const std::string& text) {
    AtomicOutput out(path);
    {
        std::ofstream f(out.temporary_path(), std::ios::binary);
        f << text;
        f.close();
        if (!f) input_error("export: cannot write " + path);
    }
    out.commit();
}

double wrapped(double x, double edge) { return x - edge * std::floor(x / edge); }

// The largest overlap 1 − r/σ_ij over the reference contacts (0 if there is none).
double largest_overlap(const Packing& p) {
    double most = 0;
    for (const Contact& c : p.contacts) {
        double dx = 0, dy = 0;
        p.separation(std::size_t(c[0]), std::size_t(c[1]), dx, dy);
        const double sigma = 0.5 * (p.diameter[std::size_t(c[0])] + p.diameter[std::size_t(c[1])]);
        most = std::max(most, 1.0 - std::hypot(dx, dy) / sigma);
    }
    return most;
}

ExportResult write_lammps(const Packing& p, const std::string& path, const PairLaw& law) {
    JAMVIB_VERIFY(p.box.periodic, "export lammps-data: only periodic boxes (this packing's box is open)");
    JAMVIB_VERIFY(law.sides == Sides::single,
                  "export lammps-data: a double-sided law acts on the reference network, which a LAMMPS pair style "
                  "cannot express; export with the single-sided law");
    for (std::size_t i = 0; i < p.size(); ++i)
        JAMVIB_VERIFY(!p.is_fixed(i), "export lammps-data: the packing has fixed disks, which a data file cannot mark");
    const std::size_t n = p.size();
    // One type per (diameter, mass), numbered in ascending order.
    std::map<std::pair<double, double>, int> types;
    for (std::size_t i = 0; i < n; ++i) types.emplace(std::make_pair(p.diameter[i], p.mass[i]), 0);
    int next = 0;
    for (auto& [key, id] : types) id = ++next;
    const std::string name = std::filesystem::path(path).filename().string();
    // The input script names the files in double quotes (LAMMPS splits words at blanks).
    JAMVIB_VERIFY(name.find_first_of("\"\n\r") == std::string::npos,
                  "export lammps-data: the file name " + name + " holds a double quote or a line break, which a LAMMPS "
                  "input script cannot quote");
    std::ostringstream data;
    data << "LAMMPS data file from jamvib: N = " << n << " disks, 2D, lengths in sigma_s; diameters:";
    for (const auto& [key, id] : types) data << " type " << id << " = " << exact(key.first);
    data << "\n\n" << n << " atoms\n" << types.size() << " atom types\n\n";
    data << "0 " << exact(p.box.edges[0]) << " xlo xhi\n0 " << exact(p.box.edges[1])
         << " ylo yhi\n-0.5 0.5 zlo zhi\n\n";
    data << "Masses\n\n";
    for (const auto& [key, id] : types)
        data << id << " " << exact(key.second) << "  # diameter " << exact(key.first) << "\n";
    data << "\nAtoms # atomic\n\n";
    for (std::size_t i = 0; i < n; ++i)
        data << i + 1 << " " << types[{p.diameter[i], p.mass[i]}] << " "
             << exact(wrapped(p.position[2 * i], p.box.edges[0])) << " "
             << exact(wrapped(p.position[2 * i + 1], p.box.edges[1])) << " 0\n";
    // The table reaches twice the largest overlap below contact (at least 1e-3 σ), so every
    // pair of this packing and of small perturbations of it falls inside; spline tables of
    // 4000 points there reproduce the law far below the rounding of the energy.
    const double reach = std::max(2.0 * largest_overlap(p), 1e-3);
    const int points = 4000;
    std::ostringstream table;
    table << "# jamvib pair law alpha = " << exact(law.alpha)
          << ": E = 1/(alpha+1) (1 - r/s)^(alpha+1), F = (1/s) (1 - r/s)^alpha\n\n";
    std::ostringstream in;
    in << "# LAMMPS input written by jamvib: reads " << name << " and " << name << ".table and prints the\n"
       << "# total potential energy (pe, units of epsilon) of the packing under alpha = " << exact(law.alpha) << ".\n"
       << "units lj\ndimension 2\nboundary p p p\natom_style atomic\natom_modify map array\n"
       << "read_data \"" << name << "\"\npair_style table spline " << points << "\n";
    for (const auto& [ki, a] : types)
        for (const auto& [kj, b] : types) {
            if (a > b) continue;
            const double sigma = 0.5 * (ki.first + kj.first);
            const double lo = sigma * (1.0 - reach);
            const std::string key = "P" + std::to_string(a) + "_" + std::to_string(b);
            table << key << "\nN " << points << " R " << exact(lo) << " " << exact(sigma) << "\n\n";
            for (int k = 0; k < points; ++k) {
                const double r = lo + (sigma - lo) * double(k) / double(points - 1);
                const double d = std::max(0.0, 1.0 - r / sigma);
                table << k + 1 << " " << exact(r) << " " << exact(std::pow(d, law.alpha + 1) / (law.alpha + 1)) << " "
                      << exact(std::pow(d, law.alpha) / sigma) << "\n";
            }
            table << "\n";
            in << "pair_coeff " << a << " " << b << " \"" << name << ".table\" " << key << " " << exact(sigma) << "\n";
        }
    in << "neighbor 0.3 bin\nthermo_style custom step pe\nthermo_modify norm no format float %.17g\nrun 0\n";
    write_text_file(path + ".table", table.str());
    write_text_file(path + ".in", in.str());
    write_text_file(path, data.str());
    return {{path, path + ".table", path + ".in"}, types.size()};
}

ExportResult write_xyz(const Packing& p, const std::string& path) {
    const std::size_t n = p.size();
    std::ostringstream o;
    const char* pbc = p.box.periodic ? "T T F" : "F F F";
    o << n << "\nLattice=\"" << exact(p.box.edges[0]) << " 0 0 0 " << exact(p.box.edges[1]) << " 0 0 0 1\" "
      << "Properties=species:S:1:pos:R:3:diameter:R:1:rattler:I:1:fixed:I:1 pbc=\"" << pbc
      << "\" jamvib_alpha=" << exact(p.parameters.alpha) << "\n";
    for (std::size_t i = 0; i < n; ++i) {
        const double x = p.box.periodic ? wrapped(p.position[2 * i], p.box.edges[0]) : p.position[2 * i];
        const double y = p.box.periodic ? wrapped(p.position[2 * i + 1], p.box.edges[1]) : p.position[2 * i + 1];
        o << "D" << p.species[i] << " " << exact(x) << " " << exact(y) << " 0 " << exact(p.diameter[i]) << " "
          << int(p.is_rattler(i)) << " " << int(p.is_fixed(i)) << "\n";
    }
    write_text_file(path, o.str());
    return {{path}, 0};
}

ExportResult write_plain(const Packing& p, const std::string& path) {
    std::ostringstream o;
    o << "# jamvib packing: N = " << p.size() << ", box " << exact(p.box.edges[0]) << " x " << exact(p.box.edges[1])
      << (p.box.periodic ? " (periodic)" : " (open)") << ", lengths in sigma_s\n# x y sigma\n";
    for (std::size_t i = 0; i < p.size(); ++i)
        o << exact(p.position[2 * i]) << " " << exact(p.position[2 * i + 1]) << " " << exact(p.diameter[i]) << "\n";
    write_text_file(path, o.str());
    return {{path}, 0};
}

}  // namespace

ExportFormat parse_export_format(const std::string& text, const std::string& what) {
    if (text == "lammps-data") return ExportFormat::lammps_data;
    if (text == "xyz") return ExportFormat::xyz;
    if (text == "text") return ExportFormat::text;
    input_error(what + ": expected lammps-data, xyz or text, got '" + text + "'");
}

ExportResult export_packing(const Packing& packing, const std::string& path, ExportFormat format, const PairLaw& law) {
    Packing p = packing;
    p.validate("export " + path);
    switch (format) {
        case ExportFormat::lammps_data:
            return write_lammps(p, path, law);
        case ExportFormat::xyz:
            return write_xyz(p, path);
        case ExportFormat::text:
            return write_plain(p, path);
    }
    input_error("export: unknown format");
}

}  // namespace jamvib
