#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <limits>
#include <random>
#include <type_traits>

#include "h5file.hpp"
#include "h5md.hpp"
#include "import.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/io.hpp"
#include "jamvib/neighbors.hpp"
#include "packing_file.hpp"
#include "temporaries.hpp"

namespace jamvib {

namespace {

std::string host_name() {
    char buf[256] = {};
    if (::gethostname(buf, sizeof buf - 1) != 0 || !*buf) return "host";
    std::string h(buf);
    for (char& c : h)
        if (c == '/' || c == '.') c = '_';  // one field of the temporary name
    return h;
}

// Temporaries are named .NAME.tmp.HOST.PID.RANDOM next to NAME. A process killed during its
// final write (kill -9, power loss) leaves one behind; the next writer of NAME on the same
// host removes those whose PID is no longer running. A live PID (another writer, or a reused
// number) is left alone: removing a file in use would be worse than keeping a stale one.
void remove_stale_temporaries(const std::filesystem::path& dir, const std::string& name, const std::string& host) {
    namespace fs = std::filesystem;
    const std::string prefix = "." + name + ".tmp." + host + ".";
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const std::string entry = it->path().filename().string();
        if (entry.compare(0, prefix.size(), prefix) != 0) continue;
        const std::string rest = entry.substr(prefix.size());  // PID.RANDOM
        const auto dot = rest.find('.');
        if (dot == std::string::npos || dot == 0 || rest.find_first_not_of("0123456789") != dot) continue;
        const long pid = std::strtol(rest.substr(0, dot).c_str(), nullptr, 10);
        if (pid <= 0 || pid == long(::getpid())) continue;
        if (::kill(pid_t(pid), 0) == 0 || errno != ESRCH) continue;  // running (or not ours to judge)
        std::error_code rm;
        fs::remove(it->path(), rm);
    }
}

}  // namespace

AtomicOutput::AtomicOutput(std::string path) : path_(std::move(path)) {
    JAMVIB_VERIFY(!path_.empty(), "--output: an output path is required");
    namespace fs = std::filesystem;
    const fs::path target(path_);
    std::error_code ec;
    JAMVIB_VERIFY(!fs::is_directory(target, ec), "--output: " + path_ + " is a directory");
    JAMVIB_VERIFY(target.has_filename() && target.filename() != "." && target.filename() != "..",
                  "--output: " + path_ + " does not name a file");
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    JAMVIB_VERIFY(fs::is_directory(dir, ec), "--output: directory " + dir.string() + " does not exist");
    const std::string host = host_name();
    remove_stale_temporaries(dir, target.filename().string(), host);
    std::random_device rd;
    temporary_ = (dir
                  / ("." + target.filename().string() + ".tmp." + host + "." + std::to_string(::getpid()) + "."
                     + std::to_string(rd() % 1000000)))
                     .string();
    // Create the temporary now: an unwritable directory is reported before any work is done.
    const int fd = ::open(temporary_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) {
        const int err = errno;
        input_error("--output: cannot write " + path_ + " (directory " + dir.string() + "): " + std::strerror(err));
    }
    ::close(fd);
    detail::register_temporary(temporary_, path_);
}

AtomicOutput::~AtomicOutput() {
    if (!committed_) {
        std::error_code ec;
        std::filesystem::remove(temporary_, ec);
        detail::unregister_temporary(temporary_);
    }
}

void AtomicOutput::commit() {
    std::error_code ec;
    std::filesystem::rename(temporary_, path_, ec);
    if (ec) throw Error(ErrorKind::external, "cannot rename " + temporary_ + " to " + path_ + ": " + ec.message());
    committed_ = true;
    detail::unregister_temporary(temporary_);
}

bool is_hdf5_file(const std::string& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return false;
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    return H5Fis_hdf5(path.c_str()) > 0;
}

namespace {
constexpr const char* kAll = "/particles/all";

// Geometry a packing file may describe (data/README.md, "What a packing file may claim").
constexpr double kMaxPackingFraction = 10.0;               // `pack --pressure 1` reaches φ ≈ 2.8
constexpr double kMinDiameter = 1e-3, kMaxDiameter = 1e3;  // in σ_s; forces ~ ε/σ, stiffness ~ ε/σ²
constexpr double kMaxDiameterRatio = 10.0;                 // cells are σ_max wide: the search stays O(N)
constexpr double kMaxBoxEdge = 1e6;                        // ulp(2e6 σ_s) = 4.7e-10 σ_s still resolves overlaps
constexpr double kCandidatesPerDisk = 1024.0;              // a bidisperse packing needs about 10
// Pairs this close to touching may be listed as contacts or not: r is known only to a few
// ulp of σ_ij and of the coordinates (|x| ≤ L; wrapping into the box after the network was
// found rounds them), and a writer may have decided at double-double positions.
constexpr double kTouchingUlps = 64.0;
// A double-sided network may hold stretched bonds, but not pairs this far apart.
constexpr double kMaxBondStretch = 0.5;
// /parameters@phi and the φ of the geometry come from the same sum; other writers may
// round differently by a few ulp.
constexpr double kParameterTolerance = 1e-12;

std::string dims_text(const std::vector<hsize_t>& dims) {
    std::string s;
    for (auto d : dims) s += (s.empty() ? "" : ", ") + std::to_string(d);
    return "[" + s + "]";
}

void expect_shape(const std::string& file, const std::string& what, const std::vector<hsize_t>& dims,
                  const std::vector<hsize_t>& expected) {
    if (dims != expected)
        input_error(file + ": " + what + " has shape " + dims_text(dims) + ", expected " + dims_text(expected));
}

std::string pair_text(std::size_t i, std::size_t j) { return "(" + std::to_string(i) + ", " + std::to_string(j) + ")"; }

}  // namespace

namespace detail {

GeometrySummary summarize_geometry(const Packing& p) {
    GeometrySummary g;
    const auto [lo, hi] = std::minmax_element(p.diameter.begin(), p.diameter.end());
    g.min_diameter = *lo;
    g.max_diameter = *hi;
    g.phi = p.packing_fraction();
    g.disks = double(p.size());
    for (double d : p.diameter) g.two_values = g.two_values && (d == *lo || d == *hi);
    return g;
}

void check_disk_diameters(const std::string& path, const Packing& p, std::size_t first) {
    const std::string dia = std::string(kAll) + "/diameter";
    for (std::size_t i = 0; i < p.size(); ++i)
        if (!(p.diameter[i] >= kMinDiameter && p.diameter[i] <= kMaxDiameter))
            input_error(path + ": " + dia + " of particle " + std::to_string(first + i) + " is "
                        + format_number(p.diameter[i]) + ", outside [" + format_number(kMinDiameter) + ", "
                        + format_number(kMaxDiameter) + "] (lengths are in units of the small-disk diameter)");
}

void check_disk_positions(const std::string& path, const Packing& p, std::size_t first) {
    const std::string pos = std::string(kAll) + "/position";
    for (int d = 0; d < 2; ++d) {
        const double edge = p.box.edges[std::size_t(d)];
        for (std::size_t i = 0; i < p.size(); ++i) {
            const double x = p.position[2 * i + std::size_t(d)];
            if (!(x >= -edge && x <= 2.0 * edge))
                input_error(path + ": " + pos + " of particle " + std::to_string(first + i) + " has coordinate "
                            + std::to_string(d) + " = " + format_number(x) + ", outside the box [0, "
                            + format_number(edge) + "] by more than one box length");
        }
    }
}

void check_box_geometry(const std::string& path, const Box& box, const GeometrySummary& g) {
    const std::string dia = std::string(kAll) + "/diameter";
    if (g.max_diameter > kMaxDiameterRatio * g.min_diameter)
        input_error(path + ": " + dia + " ranges from " + format_number(g.min_diameter) + " to "
                    + format_number(g.max_diameter) + ", a ratio above " + format_number(kMaxDiameterRatio));
    for (int d = 0; d < 2; ++d)
        if (box.edges[std::size_t(d)] > kMaxBoxEdge)
            input_error(path + ": " + kAll + "/box/edges[" + std::to_string(d) + "] is "
                        + format_number(box.edges[std::size_t(d)]) + ", above " + format_number(kMaxBoxEdge));
    if (!(g.phi <= kMaxPackingFraction))
        input_error(path + ": the disks cover phi = " + format_number(g.phi) + " of the box (" + dia + " and " + kAll
                    + "/box/edges), above " + format_number(kMaxPackingFraction));
    for (int d = 0; d < 2; ++d) {
        const double edge = box.edges[std::size_t(d)];
        // A periodic edge below σ_max/2 puts a disk in contact with more than two of its own
        // images per axis: no packing, and an unbounded image search.
        if (box.periodic && edge < 0.5 * g.max_diameter)
            input_error(path + ": " + kAll + "/box/edges[" + std::to_string(d) + "] is " + format_number(edge)
                        + ", below half the largest diameter " + format_number(g.max_diameter));
    }
}

void check_pile_up(const std::string& path, double candidates, std::size_t disks) {
    const std::string pos = std::string(kAll) + "/position";
    if (candidates > kCandidatesPerDisk * double(disks) + 65536.0)
        input_error(path + ": " + pos + " piles disks on top of each other: the pair search would examine "
                    + format_number(candidates) + " candidate pairs for " + std::to_string(disks) + " disks (at most "
                    + format_number(kCandidatesPerDisk) + " per disk)");
}

}  // namespace detail

namespace {

// Box, diameters and positions within the ranges above (after Packing::validate has checked
// sizes and finiteness), before any pair search.
void check_geometry(const std::string& path, const Packing& p) {
    detail::check_disk_diameters(path, p, 0);
    detail::check_box_geometry(path, p.box, detail::summarize_geometry(p));
    detail::check_disk_positions(path, p, 0);
    detail::check_pile_up(path, pair_candidates(p, p.position.data(), 0.0), p.size());
}

}  // namespace

void detail::refuse_far_pair(const std::string& path, Sides sides, std::size_t i, std::size_t j, double r,
                             double sigma) {
    const std::string con = "/connectivity/contacts";
    const std::size_t a = std::min(i, j), b = std::max(i, j);
    if (sides == Sides::double_sided)
        input_error(path + ": " + con + " lists " + pair_text(a, b) + " at r = " + format_number(r) + ", more than "
                    + format_number(kMaxBondStretch) + " sigma_ij = " + format_number(sigma) + " beyond touching");
    input_error(path + ": " + con + " lists " + pair_text(a, b) + " (r = " + format_number(r)
                + ", sigma_ij = " + format_number(sigma) + "), which do not touch");
}

void detail::check_contacts(const std::string& path, const Packing& p, const std::vector<std::uint32_t>* global,
                            const std::function<bool(std::uint32_t, std::uint32_t)>& judged) {
    if (p.size() == 0) return;  // a rank that holds no disk of a packing in parts
    const std::string con = "/connectivity/contacts";
    const double lx = p.box.edges[0], ly = p.box.edges[1];
    auto distance = [&](const Pair& q) {
        const double dx = p.position[2 * q.i] - p.position[2 * q.j] + q.sx * lx;
        const double dy = p.position[2 * q.i + 1] - p.position[2 * q.j + 1] + q.sy * ly;
        return std::sqrt(dx * dx + dy * dy);
    };
    auto name = [&](std::size_t i) { return global ? std::size_t((*global)[i]) : i; };
    auto judge = [&](std::size_t i, std::size_t j) { return !judged || judged(std::uint32_t(i), std::uint32_t(j)); };
    // A pair by its disks' names (whole-packing indices) for the order, and by p's indices.
    struct Named {
        std::uint32_t a, b, i, j;  // a < b: names; i, j: p's indices (all below 2^32: read_packing_header)
        bool operator<(const Named& o) const { return a != o.a ? a < o.a : b < o.b; }
        bool operator==(const Named& o) const { return a == o.a && b == o.b; }
    };
    auto named = [&](std::size_t i, std::size_t j) {
        const auto a = std::uint32_t(name(i)), b = std::uint32_t(name(j));
        return a < b ? Named{a, b, std::uint32_t(i), std::uint32_t(j)}
                     : Named{b, a, std::uint32_t(j), std::uint32_t(i)};
    };
    std::vector<Named> listed;
    for (const Contact& c : p.contacts)
        if (judge(std::size_t(c[0]), std::size_t(c[1]))) listed.push_back(named(std::size_t(c[0]), std::size_t(c[1])));
    std::sort(listed.begin(), listed.end());
    if (p.parameters.sides == Sides::double_sided) {
        for (const Pair& q : network_pairs(p, p.position.data())) {
            if (!judge(q.i, q.j)) continue;
            const double r = distance(q), sigma = p.sigma(q.i, q.j);
            if (!(r < (1.0 + kMaxBondStretch) * sigma))
                refuse_far_pair(path, Sides::double_sided, name(q.i), name(q.j), r, sigma);
        }
        // More listings of a pair than it has images within reach.
        for (std::size_t a = 0; a < listed.size();) {
            std::size_t b = a;
            while (b < listed.size() && listed[b] == listed[a]) ++b;
            const double reach = (1.0 + kMaxBondStretch) * p.sigma(listed[a].i, listed[a].j);
            const double images =
                p.box.periodic ? (std::floor(2.0 * reach / lx) + 1.0) * (std::floor(2.0 * reach / ly) + 1.0) : 1.0;
            if (double(b - a) > images)
                input_error(path + ": " + con + " lists " + pair_text(listed[a].a, listed[a].b) + " "
                            + std::to_string(b - a) + " times");
            a = b;
        }
        return;
    }
    // Pairs within the band are decided by the file; everything else must agree.
    const double eps = std::numeric_limits<double>::epsilon();
    const double coordinate_band = kTouchingUlps * eps * std::max(lx, ly);
    auto band = [&](double sigma) { return kTouchingUlps * eps * sigma + coordinate_band; };
    const double sigma_max = *std::max_element(p.diameter.begin(), p.diameter.end());
    std::vector<Named> sure, maybe;
    for (const Pair& q : find_pairs(p, p.position.data(), 2.0 * band(sigma_max))) {
        if (!judge(q.i, q.j)) continue;
        const double r = distance(q), sigma = p.sigma(q.i, q.j);
        if (r < sigma - band(sigma)) sure.push_back(named(q.i, q.j));
        else if (r < sigma + band(sigma)) maybe.push_back(named(q.i, q.j));
    }
    std::sort(sure.begin(), sure.end());
    std::sort(maybe.begin(), maybe.end());
    auto describe = [&](const Named& c) {
        double dx, dy;
        p.separation(c.i, c.j, dx, dy);
        return pair_text(c.a, c.b) + " (r = " + format_number(std::hypot(dx, dy))
               + ", sigma_ij = " + format_number(p.sigma(c.i, c.j)) + ")";
    };
    // Walk the sorted lists: each sure contact is listed once per image in contact, and each
    // further listing is a pair (image) within the band.
    std::size_t s = 0, m = 0;
    for (std::size_t a = 0; a < listed.size(); ++a) {
        if (s < sure.size() && sure[s] < listed[a])
            input_error(path + ": " + con + " misses the contact " + describe(sure[s])
                        + " (every pair with r < sigma_ij is listed in a single-sided packing)");
        if (s < sure.size() && sure[s] == listed[a]) {
            ++s;
            continue;
        }
        while (m < maybe.size() && maybe[m] < listed[a]) ++m;
        if (m < maybe.size() && maybe[m] == listed[a]) {
            ++m;
            continue;
        }
        const bool repeated = a > 0 && listed[a - 1] == listed[a];
        input_error(path + ": " + con + " lists " + describe(listed[a])
                    + (repeated ? " more times than it has images in contact" : ", which do not touch"));
    }
    if (s < sure.size())
        input_error(path + ": " + con + " misses the contact " + describe(sure[s])
                    + " (every pair with r < sigma_ij is listed in a single-sided packing)");
}

// Rattler and fixed flags are 0 or 1.
void detail::check_flag_values(const std::string& path, const Packing& p, std::size_t first) {
    const std::string fix = std::string(kAll) + "/fixed", rat = std::string(kAll) + "/rattler";
    for (std::size_t i = 0; i < p.size(); ++i) {
        if (p.fixed[i] != 0 && p.fixed[i] != 1)
            input_error(path + ": " + fix + " of particle " + std::to_string(first + i) + " is "
                        + std::to_string(p.fixed[i]) + ", not 0 or 1");
        if (p.rattler[i] != 0 && p.rattler[i] != 1)
            input_error(path + ": " + rat + " of particle " + std::to_string(first + i) + " is "
                        + std::to_string(p.rattler[i]) + ", not 0 or 1");
    }
}

namespace {

// The rattlers a file flags are those of its contact network.
void check_rattlers(const std::string& path, const Packing& p) {
    const auto expected = find_rattlers(p, p.contacts);
    for (std::size_t i = 0; i < p.size(); ++i)
        if (p.rattler[i] != expected[i])
            input_error(path + ": " + kAll + "/rattler of particle " + std::to_string(i) + " is "
                        + std::to_string(p.rattler[i]) + " but the contact network makes it "
                        + (expected[i] ? "a rattler" : "no rattler")
                        + " (fewer than 3 contacts to non-rattlers, iteratively; fixed disks never)");
}

}  // namespace

// The /parameters attributes that describe the geometry agree with it.
void detail::check_parameters(const std::string& path, const PackingParameters& parameters, const GeometrySummary& g,
                              const h5::File& f) {
    const std::string par = "/parameters";
    const double phi = g.phi;
    // A writer's plain sum of N terms is off by up to ~N ε (1.2e-11 at N = 1e6); φ here is
    // compensated (Packing::packing_fraction), so that much is the writer's, not a lie.
    const double tol = std::max(1.0, phi) * (kParameterTolerance + g.disks * std::numeric_limits<double>::epsilon());
    if (f.has_attribute(par, "phi")) {
        const double claimed = f.read_attribute_double(par, "phi");
        if (!(std::abs(claimed - phi) <= tol))
            input_error(path + ": " + par + "@phi is " + format_number(claimed)
                        + " but the disks cover phi = " + format_number(phi) + " of the box");
    }
    const double phi_j = parameters.phi_j, delta_phi = parameters.delta_phi;
    if (f.has_attribute(par, "phi_j") && !std::isnan(phi_j) && !(phi_j > 0.0 && phi_j <= kMaxPackingFraction))
        input_error(path + ": " + par + "@phi_j is " + format_number(phi_j) + ", outside (0, "
                    + format_number(kMaxPackingFraction) + "]");
    if (f.has_attribute(par, "delta_phi") && !std::isnan(delta_phi) && !std::isfinite(delta_phi))
        input_error(path + ": " + par + "@delta_phi is " + format_number(delta_phi));
    if (std::isfinite(phi_j) && std::isfinite(delta_phi) && !(std::abs(delta_phi - (phi - phi_j)) <= tol))
        input_error(path + ": " + par + "@delta_phi is " + format_number(delta_phi) + " but phi - phi_j = "
                    + format_number(phi) + " - " + format_number(phi_j) + " = " + format_number(phi - phi_j));
    if (f.has_attribute(par, "diameter_ratio")) {
        const double ratio = parameters.diameter_ratio;
        const double lo = g.min_diameter, hi = g.max_diameter;
        // Only a bidisperse or monodisperse packing has one ratio (polydisperse ones keep the default).
        if (g.two_values && hi > lo && !(std::abs(ratio - hi / lo) <= kParameterTolerance * ratio))
            input_error(path + ": " + par + "@diameter_ratio is " + format_number(ratio) + " but the diameters are "
                        + format_number(lo) + " and " + format_number(hi) + " (ratio " + format_number(hi / lo) + ")");
    }
}

namespace detail {

std::array<double, 2> open_box_extent(const Packing& p) {
    std::array<double, 2> hi{1.0, 1.0};
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::size_t k = 0; k < 2; ++k) hi[k] = std::max(hi[k], std::abs(p.position[2 * i + k]) + p.diameter[i]);
    return hi;
}

PackingFile read_packing_header(const h5::File& f, const std::string& path) {
    PackingFile h;
    const std::string all = kAll;
    const std::string pos = all + "/position", dia = all + "/diameter", low = all + "/position_low";
    const std::string box = all + "/box", con = "/connectivity/contacts", par = "/parameters";

    // Every shape first, from the dataspaces (h5::File checks that the file stores what they
    // declare), so that nothing is allocated for an array that contradicts another.
    if (!f.element_exists(pos)) input_error(path + ": missing dataset " + pos);
    std::vector<hsize_t> d = f.element_shape(pos);
    if (d.size() != 2 || d[1] != 2) input_error(path + ": " + pos + " must have shape [N, 2], got " + dims_text(d));
    const hsize_t n = d[0];
    if (n == 0) input_error(path + ": " + pos + " holds no particles");
    // Pair indices are 32-bit.
    if (n > std::numeric_limits<std::uint32_t>::max() / 2)
        input_error(path + ": " + pos + " holds " + std::to_string(n) + " particles, more than supported");
    h.n = std::size_t(n);
    if (!f.element_exists(dia)) input_error(path + ": missing dataset " + dia);
    expect_shape(path, dia, f.element_shape(dia), {n});
    const char* per_particle[] = {"mass", "species", "fixed", "rattler"};
    for (const char* name : per_particle)
        if (f.element_exists(all + "/" + name))
            expect_shape(path, all + "/" + name, f.element_shape(all + "/" + name), {n});
    h.has_mass = f.element_exists(all + "/mass");
    h.has_species = f.element_exists(all + "/species");
    h.has_fixed = f.element_exists(all + "/fixed");
    h.has_rattler = f.element_exists(all + "/rattler");
    h.has_position_low = f.element_exists(low);
    if (h.has_position_low) expect_shape(path, low, f.element_shape(low), {n, 2});
    if (!f.is_group(box)) input_error(path + ": missing group " + box);
    h.has_edges = f.element_exists(box + "/edges");
    if (h.has_edges) {
        d = f.element_shape(box + "/edges");
        if (d != std::vector<hsize_t>{2} && d != std::vector<hsize_t>{2, 2})
            input_error(path + ": " + box + "/edges must have shape [2] or [2, 2], got " + dims_text(d));
    }
    h.has_contacts = f.element_exists(con);
    if (h.has_contacts && f.has_attribute(con, "particles_group")) {
        // H5MD 1.1 stores an object reference; files of H5MD 1.0 writers (and older jamvib
        // files) a path string. Either must name the particles the pairs index.
        const std::string group = f.attribute_is_reference(con, "particles_group")
                                      ? f.read_reference_attribute(con, "particles_group")
                                      : f.read_attribute_string(con, "particles_group");
        if (group != all && group != "all")
            input_error(path + ": " + con + "@particles_group names " + group + ", not " + all);
    }
    if (h.has_contacts) {
        d = f.element_shape(con);
        if (!(d.size() == 2 && d[1] == 2) && d != std::vector<hsize_t>{0})
            input_error(path + ": " + con + " must have shape [Nc, 2], got " + dims_text(d));
        h.n_contacts = d.size() == 2 ? std::size_t(d[0]) : 0;
    }

    if (f.has_attribute(box, "dimension")) {
        const auto dim = f.read_attribute_int64(box, "dimension");
        if (dim != 2) input_error(path + ": " + box + "@dimension is " + std::to_string(dim) + ", only 2 is supported");
    }
    std::vector<std::string> boundary{"periodic", "periodic"};
    if (f.has_attribute(box, "boundary")) boundary = f.read_attribute_strings(box, "boundary");
    if (boundary.size() == 1) boundary.push_back(boundary[0]);
    if (boundary.size() != 2 || boundary[0] != boundary[1] || (boundary[0] != "periodic" && boundary[0] != "none"))
        input_error(path + ": " + box + "@boundary must be two equal entries, 'periodic' or 'none'");
    h.box.periodic = boundary[0] == "periodic";
    if (h.has_edges) {
        const auto e = f.read_element_double(box + "/edges", &d);
        if (d.size() == 1) {
            h.box.edges = {e[0], e[1]};
        } else {  // H5MD edge vectors, one per row: only a rectangular box is supported
            if (e[1] != 0.0 || e[2] != 0.0)
                input_error(path + ": " + box + "/edges has off-diagonal entries " + format_number(e[1]) + ", "
                            + format_number(e[2]) + ": a sheared box is not supported");
            h.box.edges = {e[0], e[3]};
        }
    } else if (h.box.periodic) {
        input_error(path + ": missing dataset " + box + "/edges (required for periodic boxes)");
    }

    if (f.exists(par)) {
        auto num = [&](const char* name, double& out) {
            if (f.has_attribute(par, name)) out = f.read_attribute_double(par, name);
        };
        num("alpha", h.parameters.alpha);
        num("phi_j", h.parameters.phi_j);
        num("delta_phi", h.parameters.delta_phi);
        num("diameter_ratio", h.parameters.diameter_ratio);
        if (f.has_attribute(par, "seed")) {
            if (f.attribute_is_integer(par, "seed")) {
                // Seeds above 2^63 are stored as negative int64 (the writer's two's complement).
                h.parameters.seed = std::uint64_t(f.read_attribute_int64(par, "seed"));
            } else {
                const double seed = f.read_attribute_double(par, "seed");
                if (!(seed >= 0.0 && seed < 18446744073709551616.0 && seed == std::floor(seed)))
                    input_error(path + ": " + par + "@seed is " + format_number(seed) + ", not a non-negative integer");
                h.parameters.seed = std::uint64_t(seed);
            }
        }
        if (f.has_attribute(par, "imported_from"))
            h.parameters.imported_from = f.read_attribute_string(par, "imported_from");
        if (f.has_attribute(par, "sides"))
            h.parameters.sides = parse_sides(f.read_attribute_string(par, "sides"), path + ": /parameters@sides");
    }
    return h;
}

Packing read_packing_rows(const h5::File& f, const PackingFile& h, const std::string& path, std::size_t first,
                          std::size_t count) {
    Packing p;
    p.box = h.box;
    p.parameters = h.parameters;
    const std::string all = kAll;
    std::vector<hsize_t> d;
    auto rows_double = [&](const std::string& e) { return f.read_element_rows_double(e, first, count, &d); };
    p.position = rows_double(all + "/position");
    p.diameter = rows_double(all + "/diameter");
    if (h.has_mass) p.mass = rows_double(all + "/mass");
    auto read_int = [&](const std::string& name, bool present, auto& out) {
        const std::string e = all + "/" + name;
        if (!present) return;
        const auto v = f.read_element_rows_int64(e, first, count, &d);
        using T = typename std::decay_t<decltype(out)>::value_type;
        out.resize(v.size());
        for (std::size_t i = 0; i < v.size(); ++i) {
            // Out-of-range values must not wrap into valid-looking flags (256 → 0).
            if (v[i] < std::numeric_limits<T>::min() || v[i] > std::numeric_limits<T>::max())
                input_error(path + ": " + e + " of particle " + std::to_string(first + i) + " is "
                            + std::to_string(v[i]));
            out[i] = T(v[i]);
        }
    };
    read_int("species", h.has_species, p.species);
    read_int("fixed", h.has_fixed, p.fixed);
    read_int("rattler", h.has_rattler, p.rattler);
    if (h.has_position_low) p.position_low = rows_double(all + "/position_low");
    return p;
}

std::vector<Contact> read_contact_rows(const h5::File& f, std::size_t first, std::size_t count) {
    std::vector<hsize_t> d;
    const auto c = f.read_element_rows_int64("/connectivity/contacts", first, count, &d);
    std::vector<Contact> out(c.size() / 2);
    for (std::size_t k = 0; k < out.size(); ++k)
        out[k] = {std::min(c[2 * k], c[2 * k + 1]), std::max(c[2 * k], c[2 * k + 1])};
    return out;
}

}  // namespace detail

Packing read_packing(const std::string& path) {
    // Other tools' files (extended XYZ, LAMMPS data) by their first lines; everything else,
    // HDF5 or not, takes the HDF5 route and its checks.
    if (const auto format = detail::sniff_packing_format(path); format != detail::ForeignFormat::none)
        return detail::read_foreign_packing(path, format);
    h5::File f = h5::File::open_read(path);
    const detail::PackingFile h = detail::read_packing_header(f, path);
    Packing p = detail::read_packing_rows(f, h, path, 0, h.n);
    if (!h.has_edges) p.box.edges = detail::open_box_extent(p);
    if (h.has_contacts) p.contacts = detail::read_contact_rows(f, 0, h.n_contacts);
    const bool rattler_given = !p.rattler.empty();
    p.validate(path);
    detail::check_flag_values(path, p, 0);
    check_geometry(path, p);
    detail::check_parameters(path, p.parameters, detail::summarize_geometry(p), f);
    f.close();

    // Coincident disks make every pair law singular (no direction): reject them.
    for (const Pair& q : find_pairs(p, p.position.data(), 0.0)) {
        const double dx = p.position[2 * q.i] - p.position[2 * q.j] + q.sx * p.box.edges[0];
        const double dy = p.position[2 * q.i + 1] - p.position[2 * q.j + 1] + q.sy * p.box.edges[1];
        if (dx * dx + dy * dy <= 1e-24 * p.sigma(q.i, q.j) * p.sigma(q.i, q.j))
            input_error(path + ": particles " + std::to_string(q.i) + " and " + std::to_string(q.j) + " coincide");
    }
    if (h.has_contacts) detail::check_contacts(path, p, nullptr, {});
    else p.contacts = find_contacts(p);
    if (rattler_given) check_rattlers(path, p);
    else p.rattler = find_rattlers(p, p.contacts);
    return p;
}

void write_packing(const std::string& path, const Packing& packing) {
    Packing p = packing;
    p.validate("write " + path);
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        const hsize_t n = p.size();
        const std::string all = kAll;
        f.write(all + "/position", p.position, {n, 2}, h5md::unit::length);
        if (!p.position_low.empty()) f.write(all + "/position_low", p.position_low, {n, 2}, h5md::unit::length);
        f.write(all + "/diameter", p.diameter, {n}, h5md::unit::length);
        f.write(all + "/mass", p.mass, {n}, h5md::unit::mass);
        f.write(all + "/species", p.species, {n});
        f.write(all + "/rattler", p.rattler, {n});
        bool any_fixed = false;
        for (auto v : p.fixed) any_fixed = any_fixed || v;
        if (any_fixed || !p.box.periodic) f.write(all + "/fixed", p.fixed, {n});
        f.make_group(all + "/box");
        f.write_attribute(all + "/box", "dimension", std::int64_t(2));
        const std::string b = p.box.periodic ? "periodic" : "none";
        f.write_attribute(all + "/box", "boundary", std::vector<std::string>{b, b});
        f.write(all + "/box/edges", std::vector<double>{p.box.edges[0], p.box.edges[1]}, {2}, h5md::unit::length);
        std::vector<std::int64_t> c;
        c.reserve(2 * p.contacts.size());
        for (const Contact& k : p.contacts) {
            c.push_back(k[0]);
            c.push_back(k[1]);
        }
        f.write("/connectivity/contacts", c, {hsize_t(p.contacts.size()), 2});
        h5md::write_particles_group(f, "/connectivity/contacts", all);
        f.make_group("/parameters");
        f.write_attribute("/parameters", "alpha", p.parameters.alpha);
        f.write_attribute("/parameters", "sides", to_string(p.parameters.sides));
        f.write_attribute("/parameters", "phi", p.packing_fraction());
        f.write_attribute("/parameters", "phi_j", p.parameters.phi_j);
        f.write_attribute("/parameters", "delta_phi", p.parameters.delta_phi);
        f.write_attribute("/parameters", "seed", std::int64_t(p.parameters.seed));
        f.write_attribute("/parameters", "diameter_ratio", p.parameters.diameter_ratio);
        if (!p.parameters.imported_from.empty())
            f.write_attribute("/parameters", "imported_from", p.parameters.imported_from);
        f.close();
    }
    out.commit();
}

}  // namespace jamvib
