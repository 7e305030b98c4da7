// Readers for packings written by other tools: extended XYZ (with a diameter property) and
// LAMMPS data files (atom_style sphere, or atomic with a "# diameter D" comment per type).
#include <sys/stat.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "import.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"

namespace jamvib::detail {

namespace {

constexpr std::size_t max_disks = 50'000'000;  // the library's largest packing

std::vector<std::string> words(const std::string& line) {
    std::istringstream in(line);
    std::vector<std::string> out;
    for (std::string w; in >> w;) out.push_back(w);
    return out;
}

double number(const std::string& text, const std::string& where) {
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || end != text.c_str() + text.size() || errno == ERANGE || !std::isfinite(v))
        input_error(where + ": '" + text + "' is not a finite number");
    return v;
}

std::size_t count(const std::string& text, const std::string& where, std::size_t most) {
    if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
        input_error(where + ": '" + text + "' is not a count");
    errno = 0;
    const unsigned long long v = std::strtoull(text.c_str(), nullptr, 10);
    if (errno == ERANGE || v > most) input_error(where + ": " + text + " exceeds " + std::to_string(most));
    return std::size_t(v);
}

// Every imported packing: its network and rattlers from the positions, the law α = 1 unless
// the file says otherwise, φ_J unknown, the source recorded.
Packing finish(Packing p, const std::string& path, const std::string& format) {
    p.parameters.imported_from = format + ":" + path;
    p.validate(path);
    refresh_network(p);
    return p;
}

Packing read_xyz(const std::string& path, std::istream& in, std::size_t file_size) {
    std::string line;
    std::getline(in, line);
    const auto head = words(line);
    if (head.size() != 1) input_error(path + ":1: extended XYZ: the first line must hold the number of disks");
    // A line per disk of at least "a 0 0 0 1": a count the file cannot hold is a lie.
    const std::size_t n = count(head[0], path + ":1", std::min(max_disks, file_size / 10 + 1));
    std::getline(in, line);
    auto value_of = [&](const std::string& key) -> std::string {
        const auto at = line.find(key + "=");
        if (at == std::string::npos) return {};
        std::size_t from = at + key.size() + 1;
        if (from < line.size() && line[from] == '"') {
            const auto to = line.find('"', from + 1);
            if (to == std::string::npos) input_error(path + ":2: extended XYZ: unterminated quote after " + key + "=");
            return line.substr(from + 1, to - from - 1);
        }
        const auto to = line.find(' ', from);
        return line.substr(from, to == std::string::npos ? std::string::npos : to - from);
    };
    const auto lattice = words(value_of("Lattice"));
    if (lattice.size() != 9) input_error(path + ":2: extended XYZ: Lattice=\"...\" must hold 9 numbers");
    std::vector<double> l;
    for (const auto& w : lattice) l.push_back(number(w, path + ":2: Lattice"));
    if (l[1] != 0 || l[2] != 0 || l[3] != 0 || l[5] != 0)
        input_error(path + ":2: extended XYZ: only rectangular boxes (Lattice with zero off-diagonal in x, y)");
    // Properties: the columns of species, position, diameter and the optional flags.
    const std::string props = value_of("Properties");
    if (props.empty()) input_error(path + ":2: extended XYZ: no Properties=...");
    std::vector<std::string> parts;
    {
        std::stringstream s(props);
        for (std::string w; std::getline(s, w, ':');) parts.push_back(w);
    }
    if (parts.size() % 3) input_error(path + ":2: extended XYZ: Properties must be name:type:count triples");
    std::map<std::string, std::pair<std::size_t, std::size_t>> column;  // name -> (first column, count)
    std::size_t columns = 0;
    for (std::size_t k = 0; k < parts.size(); k += 3) {
        const std::size_t c = count(parts[k + 2], path + ":2: Properties " + parts[k], 16);
        column[parts[k]] = {columns, c};
        columns += c;
    }
    if (!column.count("pos") || column["pos"].second < 2)
        input_error(path + ":2: extended XYZ: Properties has no pos:R:2 or pos:R:3");
    if (!column.count("diameter") && !column.count("radius"))
        input_error(path + ":2: extended XYZ: Properties has neither diameter nor radius (a disk packing needs sizes)");
    const std::string pbc = value_of("pbc");
    Packing p;
    p.box.edges = {l[0], l[4]};
    p.box.periodic = pbc.empty() || pbc.rfind("T T", 0) == 0;
    const bool diameter = column.count("diameter") > 0;
    const std::size_t size_col = diameter ? column["diameter"].first : column["radius"].first;
    for (std::size_t i = 0; i < n; ++i) {
        const std::string where = path + ":" + std::to_string(i + 3);
        if (!std::getline(in, line))
            input_error(where + ": extended XYZ: the file ends after " + std::to_string(i) + " of " + std::to_string(n)
                        + " disks");
        const auto w = words(line);
        if (w.size() != columns)
            input_error(where + ": expected " + std::to_string(columns) + " columns, got " + std::to_string(w.size()));
        p.position.push_back(number(w[column["pos"].first], where));
        p.position.push_back(number(w[column["pos"].first + 1], where));
        const double s = number(w[size_col], where);
        p.diameter.push_back(diameter ? s : 2 * s);
        if (column.count("fixed")) p.fixed.push_back(std::int8_t(number(w[column["fixed"].first], where) != 0));
    }
    Packing out = finish(std::move(p), path, "xyz");
    const std::string alpha = value_of("jamvib_alpha");
    if (!alpha.empty()) out.parameters.alpha = number(alpha, path + ":2: jamvib_alpha");
    return out;
}

Packing read_lammps(const std::string& path, std::istream& in, std::size_t file_size) {
    std::string line, title;
    std::getline(in, title);
    std::size_t n = 0, types = 0, lineno = 1;
    double xlo = 0, xhi = 0, ylo = 0, yhi = 0;
    bool xbox = false, ybox = false;
    std::map<std::size_t, double> type_diameter, type_mass;
    // A "type k = D" list in the title (jamvib's own files) names the diameters of atomic styles.
    {
        const auto w = words(title);
        for (std::size_t k = 0; k + 3 < w.size(); ++k)
            if (w[k] == "type" && w[k + 2] == "=")
                type_diameter[count(w[k + 1], path + ":1", 1'000'000)] = number(w[k + 3], path + ":1");
    }
    std::string section, style;
    std::vector<std::string> atoms;
    while (std::getline(in, line)) {
        ++lineno;
        const std::string where = path + ":" + std::to_string(lineno);
        const auto hash = line.find('#');
        const std::string comment = hash == std::string::npos ? "" : line.substr(hash + 1);
        const auto w = words(hash == std::string::npos ? line : line.substr(0, hash));
        if (w.empty()) continue;
        if (w.size() == 1 && std::isalpha(static_cast<unsigned char>(w[0][0]))) {
            section = w[0];
            style = section == "Atoms" && !words(comment).empty() ? words(comment)[0] : "";
            if (section == "Atoms" && n == 0) input_error(where + ": LAMMPS data: Atoms before the atom count");
            continue;
        }
        if (section.empty()) {  // the header
            if (w.size() == 2 && w[1] == "atoms") n = count(w[0], where, std::min(max_disks, file_size / 8 + 1));
            else if (w.size() == 3 && w[1] == "atom" && w[2] == "types") types = count(w[0], where, 1'000'000);
            else if (w.size() == 4 && w[2] == "xlo") xlo = number(w[0], where), xhi = number(w[1], where), xbox = true;
            else if (w.size() == 4 && w[2] == "ylo") ylo = number(w[0], where), yhi = number(w[1], where), ybox = true;
            else if (w.size() == 6 && w[3] == "xy") {
                if (number(w[0], where) != 0) input_error(where + ": LAMMPS data: only orthogonal boxes (xy = 0)");
            }
            continue;
        }
        if (section == "Masses" && w.size() >= 2) {
            const std::size_t t = count(w[0], where, 1'000'000);
            type_mass[t] = number(w[1], where);
            const auto c = words(comment);
            if (c.size() == 2 && c[0] == "diameter") type_diameter[t] = number(c[1], where);
        } else if (section == "Atoms") {
            if (atoms.size() >= n)
                input_error(where + ": LAMMPS data: more Atoms lines than the " + std::to_string(n)
                            + " atoms declared");
            atoms.push_back(line.substr(0, hash));
        }
    }
    if (!xbox || !ybox || !(xhi > xlo) || !(yhi > ylo))
        input_error(path + ": LAMMPS data: no valid xlo xhi / ylo yhi box");
    if (atoms.size() != n)
        input_error(path + ": LAMMPS data: " + std::to_string(atoms.size()) + " Atoms lines for " + std::to_string(n)
                    + " atoms");
    const bool sphere = style == "sphere";
    if (!sphere && style != "atomic" && !style.empty())
        input_error(path + ": LAMMPS data: atom style '" + style
                    + "' (only atomic and sphere carry what a disk packing needs)");
    Packing p;
    p.box.edges = {xhi - xlo, yhi - ylo};
    p.box.periodic = true;
    std::vector<std::pair<std::size_t, std::size_t>> order;  // (atom id, line), sorted by id below
    for (std::size_t k = 0; k < n; ++k)
        order.emplace_back(count(words(atoms[k]).empty() ? "" : words(atoms[k])[0], path + ": Atoms", SIZE_MAX), k);
    std::sort(order.begin(), order.end());
    for (const auto& [id, k] : order) {
        const auto w = words(atoms[k]);
        const std::string where = path + ": Atoms, atom " + std::to_string(id);
        if (w.size() < (sphere ? 7u : 5u))
            input_error(where + ": too few columns for atom_style " + (sphere ? "sphere" : "atomic"));
        const std::size_t t = count(w[1], where, types ? types : 1'000'000);
        double d = 0, m = type_mass.count(t) ? type_mass[t] : 1.0;
        std::size_t xc = 2;
        if (sphere) {
            d = number(w[2], where);
            m = number(w[3], where) * M_PI * d * d / 4;  // sphere: density per area in 2D
            xc = 4;
        } else {
            if (!type_diameter.count(t))
                input_error(path + ": LAMMPS data: atom_style atomic gives no diameter for type " + std::to_string(t)
                            + " (write '# diameter D' after its Masses line, or use atom_style sphere)");
            d = type_diameter[t];
        }
        p.position.push_back(number(w[xc], where) - xlo);
        p.position.push_back(number(w[xc + 1], where) - ylo);
        p.diameter.push_back(d);
        p.mass.push_back(m);
    }
    return finish(std::move(p), path, "lammps-data");
}

}  // namespace

ForeignFormat sniff_packing_format(const std::string& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return ForeignFormat::none;
    std::ifstream in(path, std::ios::binary);
    char head[8] = {};
    in.read(head, 8);
    if (in.gcount() >= 4 && head[0] == '\x89' && head[1] == 'H' && head[2] == 'D' && head[3] == 'F')
        return ForeignFormat::none;
    in.clear();
    in.seekg(0);
    std::string first, second;
    std::getline(in, first);
    std::getline(in, second);
    const auto w = words(first);
    if (w.size() == 1 && w[0].find_first_not_of("0123456789") == std::string::npos
        && second.find("Lattice=") != std::string::npos)
        return ForeignFormat::xyz;
    // LAMMPS data: a title line, then header lines; "N atoms" among the first 40.
    std::string line = second;
    for (int k = 0; k < 40; ++k) {
        const auto v = words(line.substr(0, line.find('#')));
        if (v.size() == 2 && v[1] == "atoms" && v[0].find_first_not_of("0123456789") == std::string::npos)
            return ForeignFormat::lammps_data;
        if (!std::getline(in, line)) break;
    }
    return ForeignFormat::none;
}

Packing read_foreign_packing(const std::string& path, ForeignFormat format) {
    std::ifstream in(path, std::ios::binary);
    if (!in) input_error(path + ": cannot open");
    struct stat st {};
    ::stat(path.c_str(), &st);
    const std::size_t size = std::size_t(st.st_size);
    return format == ForeignFormat::xyz ? read_xyz(path, in, size) : read_lammps(path, in, size);
}

}  // namespace jamvib::detail
