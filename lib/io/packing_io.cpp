#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "h5file.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/io.hpp"
#include "jamvib/neighbors.hpp"
#include "jamvib/version.hpp"

namespace jamvib {

AtomicOutput::AtomicOutput(std::string path) : path_(std::move(path)) {
    JAMVIB_VERIFY(!path_.empty(), "--output: an output path is required");
    namespace fs = std::filesystem;
    const fs::path target(path_);
    std::error_code ec;
    JAMVIB_VERIFY(!fs::is_directory(target, ec), "--output: " + path_ + " is a directory");
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    JAMVIB_VERIFY(fs::is_directory(dir, ec), "--output: directory " + dir.string() + " does not exist");
    std::random_device rd;
    temporary_ = (dir / ("." + target.filename().string() + ".tmp." + std::to_string(::getpid()) + "."
                         + std::to_string(rd() % 1000000)))
                     .string();
}

AtomicOutput::~AtomicOutput() {
    if (!committed_) {
        std::error_code ec;
        std::filesystem::remove(temporary_, ec);
    }
}

void AtomicOutput::commit() {
    std::error_code ec;
    std::filesystem::rename(temporary_, path_, ec);
    if (ec) throw Error(ErrorKind::external, "cannot rename " + temporary_ + " to " + path_ + ": " + ec.message());
    committed_ = true;
}

bool is_hdf5_file(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return false;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return H5Fis_hdf5(path.c_str()) > 0;
}

namespace {
constexpr const char* kAll = "/particles/all";

void expect_shape(const std::string& file, const std::string& what, const std::vector<hsize_t>& dims,
                  std::vector<hsize_t> expected) {
    if (dims != expected) {
        std::string got, want;
        for (auto d : dims) got += (got.empty() ? "" : ", ") + std::to_string(d);
        for (auto d : expected) want += (want.empty() ? "" : ", ") + std::to_string(d);
        input_error(file + ": " + what + " has shape [" + got + "], expected [" + want + "]");
    }
}
}  // namespace

Packing read_packing(const std::string& path) {
    h5::File f = h5::File::open_read(path);
    Packing p;
    const std::string pos = std::string(kAll) + "/position";
    if (!f.element_exists(pos)) input_error(path + ": missing dataset " + pos);
    std::vector<hsize_t> d;
    p.position = f.read_element_double(pos, &d);
    if (d.size() != 2 || d[1] != 2)
        input_error(path + ": " + pos + " must have shape [N, 2]" + (d.size() == 2 ? ", got [" + std::to_string(d[0]) + ", " + std::to_string(d[1]) + "]" : ""));
    const hsize_t n = d[0];
    if (n == 0) input_error(path + ": " + pos + " holds no particles");
    const std::string dia = std::string(kAll) + "/diameter";
    if (!f.element_exists(dia)) input_error(path + ": missing dataset " + dia);
    p.diameter = f.read_element_double(dia, &d);
    expect_shape(path, dia, d, {n});
    auto optional_double = [&](const std::string& name, std::vector<double>& out) {
        const std::string e = std::string(kAll) + "/" + name;
        if (!f.element_exists(e)) return;
        out = f.read_element_double(e, &d);
        expect_shape(path, e, d, {n});
    };
    auto optional_int = [&](const std::string& name, auto& out) {
        const std::string e = std::string(kAll) + "/" + name;
        if (!f.element_exists(e)) return;
        const auto v = f.read_element_int64(e, &d);
        expect_shape(path, e, d, {n});
        out.assign(v.begin(), v.end());
    };
    optional_double("mass", p.mass);
    optional_int("species", p.species);
    optional_int("fixed", p.fixed);
    optional_int("rattler", p.rattler);
    const std::string low = std::string(kAll) + "/position_low";
    if (f.element_exists(low)) {
        p.position_low = f.read_element_double(low, &d);
        expect_shape(path, low, d, {n, 2});
    }

    const std::string box = std::string(kAll) + "/box";
    if (!f.is_group(box)) input_error(path + ": missing group " + box);
    if (f.has_attribute(box, "dimension")) {
        const auto dim = f.read_attribute_int64(box, "dimension");
        if (dim != 2) input_error(path + ": " + box + "@dimension is " + std::to_string(dim) + ", only 2 is supported");
    }
    std::vector<std::string> boundary{"periodic", "periodic"};
    if (f.has_attribute(box, "boundary")) boundary = f.read_attribute_strings(box, "boundary");
    if (boundary.size() == 1) boundary.push_back(boundary[0]);
    if (boundary.size() != 2 || boundary[0] != boundary[1] || (boundary[0] != "periodic" && boundary[0] != "none"))
        input_error(path + ": " + box + "@boundary must be two equal entries, 'periodic' or 'none'");
    p.box.periodic = boundary[0] == "periodic";
    if (f.element_exists(box + "/edges")) {
        const auto e = f.read_element_double(box + "/edges", &d);
        if (d.size() == 1 && d[0] == 2) p.box.edges = {e[0], e[1]};
        else if (d.size() == 2 && d[0] == 2 && d[1] == 2) p.box.edges = {e[0], e[3]};  // H5MD edge vectors
        else input_error(path + ": " + box + "/edges must have shape [2] or [2, 2]");
    } else if (p.box.periodic) {
        input_error(path + ": missing dataset " + box + "/edges (required for periodic boxes)");
    } else {
        double hi[2] = {1.0, 1.0};
        for (hsize_t i = 0; i < n; ++i)
            for (int k = 0; k < 2; ++k) hi[k] = std::max(hi[k], std::abs(p.position[2 * i + k]) + p.diameter[i]);
        p.box.edges = {hi[0], hi[1]};
    }

    bool have_contacts = false;
    const std::string con = "/connectivity/contacts";
    if (f.element_exists(con)) {
        const auto c = f.read_element_int64(con, &d);
        if (!(d.size() == 2 && d[1] == 2) && !(d.size() == 1 && d[0] == 0))
            input_error(path + ": " + con + " must have shape [Nc, 2]");
        p.contacts.resize(c.size() / 2);
        for (std::size_t k = 0; k < p.contacts.size(); ++k)
            p.contacts[k] = {std::min(c[2 * k], c[2 * k + 1]), std::max(c[2 * k], c[2 * k + 1])};
        have_contacts = true;
    }
    const std::string par = "/parameters";
    if (f.exists(par)) {
        auto num = [&](const char* name, double& out) {
            if (f.has_attribute(par, name)) out = f.read_attribute_double(par, name);
        };
        num("alpha", p.parameters.alpha);
        num("phi_j", p.parameters.phi_j);
        num("delta_phi", p.parameters.delta_phi);
        num("diameter_ratio", p.parameters.diameter_ratio);
        if (f.has_attribute(par, "seed")) p.parameters.seed = std::uint64_t(f.read_attribute_double(par, "seed"));
        if (f.has_attribute(par, "sides"))
            p.parameters.sides = parse_sides(f.read_attribute_string(par, "sides"), path + ": /parameters@sides");
    }
    p.validate(path);
    const auto rattler_given = f.element_exists(std::string(kAll) + "/rattler");
    f.close();

    // Coincident disks make every pair law singular (no direction): reject them.
    for (const Pair& q : find_pairs(p, p.position.data(), 0.0)) {
        const double dx = p.position[2 * q.i] - p.position[2 * q.j] + q.sx * p.box.edges[0];
        const double dy = p.position[2 * q.i + 1] - p.position[2 * q.j + 1] + q.sy * p.box.edges[1];
        if (dx * dx + dy * dy <= 1e-24 * p.sigma(q.i, q.j) * p.sigma(q.i, q.j))
            input_error(path + ": particles " + std::to_string(q.i) + " and " + std::to_string(q.j) + " coincide");
    }
    if (!have_contacts) p.contacts = find_contacts(p);
    if (!rattler_given) p.rattler = find_rattlers(p, p.contacts);
    return p;
}

void write_packing(const std::string& path, const Packing& packing) {
    Packing p = packing;
    p.validate("write " + path);
    AtomicOutput out(path);
    {
        h5::File f = h5::File::create(out.temporary_path());
        f.make_group("/h5md");
        f.write_attribute("/h5md", "version", std::vector<std::int32_t>{1, 1});
        f.write_attribute("/h5md/author", "name", std::string("jamvib"));
        f.write_attribute("/h5md/creator", "name", std::string("jamvib"));
        f.write_attribute("/h5md/creator", "version", version());
        const hsize_t n = p.size();
        const std::string all = kAll;
        f.write(all + "/position", p.position, {n, 2});
        if (!p.position_low.empty()) f.write(all + "/position_low", p.position_low, {n, 2});
        f.write(all + "/diameter", p.diameter, {n});
        f.write(all + "/mass", p.mass, {n});
        f.write(all + "/species", p.species, {n});
        f.write(all + "/rattler", p.rattler, {n});
        bool any_fixed = false;
        for (auto v : p.fixed) any_fixed = any_fixed || v;
        if (any_fixed || !p.box.periodic) f.write(all + "/fixed", p.fixed, {n});
        f.make_group(all + "/box");
        f.write_attribute(all + "/box", "dimension", std::int64_t(2));
        const std::string b = p.box.periodic ? "periodic" : "none";
        f.write_attribute(all + "/box", "boundary", std::vector<std::string>{b, b});
        f.write(all + "/box/edges", std::vector<double>{p.box.edges[0], p.box.edges[1]}, {2});
        std::vector<std::int64_t> c;
        c.reserve(2 * p.contacts.size());
        for (const Contact& k : p.contacts) {
            c.push_back(k[0]);
            c.push_back(k[1]);
        }
        f.write("/connectivity/contacts", c, {hsize_t(p.contacts.size()), 2});
        f.write_attribute("/connectivity/contacts", "particles_group", std::string(all));
        f.make_group("/parameters");
        f.write_attribute("/parameters", "alpha", p.parameters.alpha);
        f.write_attribute("/parameters", "sides", to_string(p.parameters.sides));
        f.write_attribute("/parameters", "phi", p.packing_fraction());
        f.write_attribute("/parameters", "phi_j", p.parameters.phi_j);
        f.write_attribute("/parameters", "delta_phi", p.parameters.delta_phi);
        f.write_attribute("/parameters", "seed", std::int64_t(p.parameters.seed));
        f.write_attribute("/parameters", "diameter_ratio", p.parameters.diameter_ratio);
        f.close();
    }
    out.commit();
}

}  // namespace jamvib
