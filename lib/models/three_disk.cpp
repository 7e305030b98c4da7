#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "io/h5md.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/models.hpp"
#include "models/force_map_io.hpp"

namespace jamvib {

void ThreeDiskOptions::validate() const {
    double sum = 0.0;
    for (double a : bond_angles_deg) {
        JAMVIB_VERIFY(std::isfinite(a) && a > 60.0 && a < 180.0,
                      "three-disk: every bond angle must be in (60, 180) degrees, got " + format_number(a));
        sum += a;
    }
    JAMVIB_VERIFY(std::abs(sum - 360.0) < 1e-9 * 360.0,
                  "three-disk: bond angles must sum to 360 degrees, got " + format_number(sum));
    JAMVIB_VERIFY(std::isfinite(compression) && compression > 0.0 && compression <= 0.1,
                  "three-disk: --compression must be in (0, 0.1], got " + format_number(compression));
    JAMVIB_VERIFY(std::isfinite(diameter) && diameter > 0.0, "three-disk: diameter must be > 0");
    PairLaw{alpha, sides, 1.0}.validate();
}

PairLaw three_disk_law(const ThreeDiskOptions& o) { return PairLaw{o.alpha, o.sides, 1.0}; }

Packing make_three_disk(const ThreeDiskOptions& o, MinimizeResult* result) {
    o.validate();
    const double sigma = o.diameter;
    const double grown = (1.0 + o.compression) * sigma;
    Packing p;
    p.box.periodic = false;
    // The edges of an open box are only a frame for files and plots: 4σ′ holds all disks.
    p.box.edges = {4.0 * grown, 4.0 * grown};
    const double cx = 2.0 * grown, cy = 2.0 * grown;
    p.position = {cx, cy};
    // Just touching: fixed disks at distance σ from the mobile disk, disk 1 straight above,
    // then counter-clockwise by θ₁₂ and θ₂₃ (θ₃₁ closes the circle).
    double phi = 90.0;
    for (int j = 0; j < 3; ++j) {
        const double rad = phi * std::numbers::pi / 180.0;
        p.position.push_back(cx + sigma * std::cos(rad));
        p.position.push_back(cy + sigma * std::sin(rad));
        phi += o.bond_angles_deg[std::size_t(j)];
    }
    p.diameter.assign(4, grown);
    p.mass.assign(4, 1.0);
    p.species.assign(4, 0);
    p.fixed = {0, 1, 1, 1};
    p.rattler.assign(4, 0);
    p.contacts = {{0, 1}, {0, 2}, {0, 3}};
    p.parameters.alpha = o.alpha;
    p.parameters.sides = o.sides;
    p.parameters.delta_phi = o.compression;
    p.parameters.diameter_ratio = 1.0;
    p.parameters.seed = 0;
    p.validate("three-disk model");
    MinimizeOptions mo;
    // Rounding floor of |ΣF|/⟨F⟩: a rounding error ε_mach·σ in r changes F by k·ε_mach·σ with
    // k/F ≈ α/(δσ), so the floor grows as 1/Δ (measured 2.9e-12 at Δ = 1e-4).
    mo.relative_force_tolerance = std::max(1e-13, 1e-14 / o.compression);
    const MinimizeResult r = minimize(p, three_disk_law(o), mo);
    if (!r.converged)
        numerical_error("three-disk: minimization did not converge (relative residual " + [&] {
            char b[32];
            std::snprintf(b, sizeof b, "%.3e", r.relative_residual);
            return std::string(b);
        }() + ")");
    if (o.sides == Sides::double_sided) {
        // The reference network of the double-sided model is the three bonds, always.
        p.contacts = {{0, 1}, {0, 2}, {0, 3}};
        p.rattler.assign(4, 0);
    }
    if (result) *result = r;
    return p;
}

ForceMap three_disk_force_map(const Packing& model, const PairLaw& law, std::size_t nx, std::size_t ny,
                              double half_width) {
    JAMVIB_VERIFY(model.size() == 4 && model.fixed.size() == 4 && !model.fixed[0] && model.fixed[1] && model.fixed[2]
                      && model.fixed[3],
                  "force map: needs a three-disk model packing (disk 0 mobile, disks 1-3 fixed)");
    JAMVIB_VERIFY(nx >= 2 && ny >= 2 && nx * ny <= 16'000'000, "force map: grid must be between 2x2 and 4000x4000");
    JAMVIB_VERIFY(std::isfinite(half_width) && half_width > 0.0, "force map: half width must be > 0");
    law.validate();
    ForceMap m;
    m.equilibrium = {model.position[0], model.position[1]};
    m.fixed_position.assign(model.position.begin() + 2, model.position.end());
    m.contact_distance = model.sigma(0, 1);
    m.x.resize(nx);
    m.y.resize(ny);
    for (std::size_t i = 0; i < nx; ++i)
        m.x[i] = m.equilibrium[0] - half_width + 2.0 * half_width * double(i) / double(nx - 1);
    for (std::size_t i = 0; i < ny; ++i)
        m.y[i] = m.equilibrium[1] - half_width + 2.0 * half_width * double(i) / double(ny - 1);
    m.force_magnitude.resize(nx * ny);
    m.contacts.resize(nx * ny);
    for (std::size_t iy = 0; iy < ny; ++iy)
        for (std::size_t ix = 0; ix < nx; ++ix) {
            double fx = 0.0, fy = 0.0;
            int nc = 0;
            for (std::size_t j = 1; j <= 3; ++j) {
                const double dx = m.x[ix] - model.position[2 * j], dy = m.y[iy] - model.position[2 * j + 1];
                const double r = std::hypot(dx, dy), s = model.sigma(0, j);
                if (r < s) ++nc;
                const PairTerms t = evaluate_pair(law, r, s);  // double-sided: the bond always acts
                fx += t.force * dx / r;
                fy += t.force * dy / r;
            }
            m.force_magnitude[iy * nx + ix] = std::hypot(fx, fy);
            m.contacts[iy * nx + ix] = std::int8_t(nc);
        }
    return m;
}

void write_force_map(h5::File& f, const ForceMap& m, const std::string& group) {
    f.make_group(group);
    const auto nx = hsize_t(m.x.size()), ny = hsize_t(m.y.size());
    f.write(group + "/x", m.x, {nx}, h5md::unit::length);
    f.write(group + "/y", m.y, {ny}, h5md::unit::length);
    f.write(group + "/force_magnitude", m.force_magnitude, {ny, nx}, h5md::unit::force);
    f.write(group + "/contacts", m.contacts, {ny, nx});
    f.write(group + "/equilibrium", std::vector<double>(m.equilibrium.begin(), m.equilibrium.end()), {2},
            h5md::unit::length);
    f.write(group + "/fixed_position", m.fixed_position, {hsize_t(m.fixed_position.size() / 2), 2}, h5md::unit::length);
    f.write_attribute(group, "contact_distance", m.contact_distance);
}

void write_force_map(const std::string& path, const ForceMap& map, const std::string& group) {
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        write_force_map(f, map, group);
        f.close();
    }
    out.commit();
}

}  // namespace jamvib
