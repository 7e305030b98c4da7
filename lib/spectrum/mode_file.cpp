// Mode files: /modes/{eigenvalues, frequencies, residuals, participation[, eigenvectors]}.
#include <cmath>
#include <string>

#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib {

void write_modes(const std::string& path, const Spectrum& s, const ModeFileMetadata& meta) {
    const std::size_t k = s.size();
    JAMVIB_ASSERT(s.frequencies.size() == k && s.residuals.size() == k && s.participation.size() == k);
    JAMVIB_ASSERT(s.eigenvectors.empty() || s.eigenvectors.size() == k * 2 * s.n);
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        f.make_group("/modes");
        const std::vector<hsize_t> dims{hsize_t(k)};
        f.write("/modes/eigenvalues", s.eigenvalues, dims, h5md::unit::eigenvalue);
        f.write("/modes/frequencies", s.frequencies, dims, h5md::unit::frequency);
        f.write("/modes/residuals", s.residuals, dims, h5md::unit::eigenvalue);
        f.write("/modes/participation", s.participation, dims, h5md::unit::dimensionless);
        if (!s.eigenvectors.empty())
            f.write("/modes/eigenvectors", s.eigenvectors, {hsize_t(k), hsize_t(2 * s.n)}, h5md::unit::dimensionless);
        f.write_attribute("/modes", "n_zero_removed", std::int64_t(s.n_zero_removed));
        f.write_attribute("/modes", "n_rattlers", std::int64_t(s.n_rattlers));
        f.write_attribute("/modes", "n_zero_unexpected", std::int64_t(s.n_zero_unexpected));
        f.write_attribute("/modes", "n_negative", std::int64_t(s.n_negative));
        f.write_attribute("/modes", "n_particles", std::int64_t(s.n));
        f.write_attribute("/modes", "n_dof", std::int64_t(s.n_dof));
        f.write_attribute("/modes", "zero_threshold", s.zero_threshold);
        f.write_attribute("/modes", "k_max", s.k_max);
        f.write_attribute("/modes", "certified", std::int64_t(s.certified ? 1 : 0));
        f.write_attribute("/modes", "inertia_below", std::int64_t(s.inertia_below));
        f.write_attribute("/modes", "inertia_shift", s.inertia_shift);
        f.write_attribute("/modes", "residual_bound", s.residual_bound);
        f.write_attribute("/modes", "tolerance", s.tolerance);
        f.write_attribute("/modes", "seconds", s.seconds);
        f.write_attribute("/modes", "solver", s.solver);
        f.write_attribute("/modes", "packing", meta.packing);
        f.write_attribute("/modes", "alpha", meta.alpha);
        f.write_attribute("/modes", "sides", to_string(meta.sides));
        f.write_attribute("/modes", "stressed", std::int64_t(meta.stressed ? 1 : 0));
        f.write_attribute("/modes", "mass_weighted", std::int64_t(meta.mass_weighted ? 1 : 0));
        f.close();
    }
    out.commit();
}

Spectrum read_modes(const std::string& path, ModeFileMetadata* meta) {
    const h5::File f = h5::File::open_read(path);
    JAMVIB_VERIFY(f.is_group("/modes"), path + ": no /modes group (not a mode file)");
    Spectrum s;
    auto read_1d = [&](const char* name) {
        std::vector<hsize_t> dims;
        auto v = f.read_double(std::string("/modes/") + name, &dims);
        JAMVIB_VERIFY(dims.size() == 1, path + ": /modes/" + name + " must be 1-D");
        for (double x : v) JAMVIB_VERIFY(std::isfinite(x), path + ": /modes/" + name + " holds NaN or Inf");
        return v;
    };
    s.eigenvalues = read_1d("eigenvalues");
    s.frequencies = read_1d("frequencies");
    s.residuals = read_1d("residuals");
    s.participation = read_1d("participation");
    const std::size_t k = s.eigenvalues.size();
    JAMVIB_VERIFY(s.frequencies.size() == k && s.residuals.size() == k && s.participation.size() == k,
                  path + ": /modes datasets have different lengths");
    for (std::size_t i = 1; i < k; ++i)
        JAMVIB_VERIFY(s.eigenvalues[i] >= s.eigenvalues[i - 1], path + ": /modes/eigenvalues are not ascending");
    auto attr_int = [&](const char* name, std::int64_t fallback) {
        return f.has_attribute("/modes", name) ? f.read_attribute_int64("/modes", name) : fallback;
    };
    JAMVIB_VERIFY(f.has_attribute("/modes", "n_zero_removed") && f.has_attribute("/modes", "n_rattlers")
                      && f.has_attribute("/modes", "solver"),
                  path + ": /modes needs attributes n_zero_removed, n_rattlers and solver");
    s.n_zero_removed = std::size_t(attr_int("n_zero_removed", 0));
    s.n_rattlers = std::size_t(attr_int("n_rattlers", 0));
    s.n_zero_unexpected = std::size_t(attr_int("n_zero_unexpected", 0));
    s.n_negative = std::size_t(attr_int("n_negative", 0));
    s.n_dof = std::size_t(attr_int("n_dof", 0));
    s.solver = f.read_attribute_string("/modes", "solver");
    if (f.has_attribute("/modes", "zero_threshold"))
        s.zero_threshold = f.read_attribute_double("/modes", "zero_threshold");
    if (f.has_attribute("/modes", "k_max")) s.k_max = f.read_attribute_double("/modes", "k_max");
    s.certified = attr_int("certified", 0) != 0;
    s.inertia_below = attr_int("inertia_below", -1);
    for (const char* name : {"inertia_shift", "residual_bound", "tolerance"}) {
        if (!f.has_attribute("/modes", name)) continue;
        const double x = f.read_attribute_double("/modes", name);
        JAMVIB_VERIFY(std::isfinite(x), path + ": /modes attribute " + std::string(name) + " is " + format_number(x));
        (std::string(name) == "inertia_shift"    ? s.inertia_shift
         : std::string(name) == "residual_bound" ? s.residual_bound
                                                 : s.tolerance) = x;
    }
    if (f.has_attribute("/modes", "seconds")) s.seconds = f.read_attribute_double("/modes", "seconds");
    std::int64_t n = attr_int("n_particles", -1);
    if (f.exists("/modes/eigenvectors")) {
        std::vector<hsize_t> dims;
        s.eigenvectors = f.read_double("/modes/eigenvectors", &dims);
        JAMVIB_VERIFY(dims.size() == 2 && dims[0] == k && dims[1] % 2 == 0,
                      path + ": /modes/eigenvectors must be [K, 2N] with K = " + std::to_string(k));
        JAMVIB_VERIFY(n < 0 || dims[1] == hsize_t(2 * n), path + ": /modes/eigenvectors has " + std::to_string(dims[1])
                                                              + " columns, expected 2N = " + std::to_string(2 * n));
        n = std::int64_t(dims[1] / 2);
        for (double x : s.eigenvectors)
            JAMVIB_VERIFY(std::isfinite(x), path + ": /modes/eigenvectors holds NaN or Inf");
    }
    JAMVIB_VERIFY(n >= 0, path + ": /modes needs attribute n_particles (or /modes/eigenvectors)");
    s.n = std::size_t(n);
    if (meta) {
        meta->packing = f.has_attribute("/modes", "packing") ? f.read_attribute_string("/modes", "packing") : "";
        meta->alpha = f.has_attribute("/modes", "alpha") ? f.read_attribute_double("/modes", "alpha") : 1.0;
        meta->sides = f.has_attribute("/modes", "sides")
                          ? parse_sides(f.read_attribute_string("/modes", "sides"), path + ": /modes attribute sides")
                          : Sides::single;
        meta->stressed = attr_int("stressed", 1) != 0;
        meta->mass_weighted = attr_int("mass_weighted", 1) != 0;
    }
    return s;
}

}  // namespace jamvib
