#include "jamvib/packing.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "core/packing_checks.hpp"
#include "jamvib/error.hpp"

namespace jamvib {

double Packing::packing_fraction() const noexcept {
    // Compensated: a sum over parts of the packing (read_packing_slab) gives the same φ.
    detail::CompensatedSum covered;
    for (double d : diameter) covered.add(d * d);
    return covered.value() * std::numbers::pi / 4.0 / box.area();
}

std::size_t Packing::mobile_nonrattler_count() const noexcept {
    std::size_t count = 0;
    for (std::size_t i = 0; i < size(); ++i)
        if (is_mobile_nonrattler(i)) ++count;
    return count;
}

std::size_t Packing::mobile_count() const noexcept {
    std::size_t count = 0;
    for (std::size_t i = 0; i < size(); ++i)
        if (!is_fixed(i)) ++count;
    return count;
}

void Packing::wrap_positions() noexcept {
    if (!box.periodic) return;
    for (std::size_t i = 0; i < size(); ++i)
        for (int d = 0; d < 2; ++d) {
            double& x = position[2 * i + d];
            x -= box.edges[d] * std::floor(x / box.edges[d]);
            if (x >= box.edges[d]) x -= box.edges[d];  // rounding of floor at the upper edge
        }
}

void Packing::scale(double factor) noexcept {
    box.edges[0] *= factor;
    box.edges[1] *= factor;
    for (double& x : position) x *= factor;
    position_low.clear();  // the low parts no longer describe the scaled positions
}

namespace {
template <class T>
void check_size(const std::vector<T>& v, std::size_t expected, const std::string& source, const char* name) {
    if (v.size() != expected) {
        std::ostringstream os;
        os << source << ": " << name << " has " << v.size() << " entries, expected " << expected;
        input_error(os.str());
    }
}
}  // namespace

void detail::check_disk_values(const Packing& p, const std::string& source, std::size_t first) {
    for (std::size_t i = 0; i < p.size(); ++i) {
        JAMVIB_VERIFY(std::isfinite(p.diameter[i]) && p.diameter[i] > 0.0,
                      source + ": /particles/all/diameter of particle " + std::to_string(first + i)
                          + " must be positive and finite, got " + format_number(p.diameter[i]));
        JAMVIB_VERIFY(std::isfinite(p.mass[i]) && p.mass[i] > 0.0,
                      source + ": /particles/all/mass of particle " + std::to_string(first + i)
                          + " must be positive and finite, got " + format_number(p.mass[i]));
        JAMVIB_VERIFY(
            std::isfinite(p.position[2 * i]) && std::isfinite(p.position[2 * i + 1]),
            source + ": /particles/all/position of particle " + std::to_string(first + i) + " is NaN or infinite");
    }
    for (double v : p.position_low)
        JAMVIB_VERIFY(std::isfinite(v), source + ": /particles/all/position_low has NaN or infinite entries");
}

void detail::check_contact_indices(const std::vector<Contact>& contacts, std::size_t n, const std::string& source) {
    for (const Contact& c : contacts)
        JAMVIB_VERIFY(c[0] >= 0 && c[1] >= 0 && c[0] < std::int64_t(n) && c[1] < std::int64_t(n) && c[0] != c[1],
                      source + ": /connectivity/contacts has an invalid pair (" + std::to_string(c[0]) + ", "
                          + std::to_string(c[1]) + ") for " + std::to_string(n) + " particles");
}

void Packing::validate(const std::string& source) {
    const std::size_t n = diameter.size();
    JAMVIB_VERIFY(n >= 1, source + ": the packing has no particles");
    for (int d = 0; d < 2; ++d)
        JAMVIB_VERIFY(std::isfinite(box.edges[d]) && box.edges[d] > 0.0,
                      source + ": /particles/all/box/edges: box edge " + std::to_string(d)
                          + " must be positive and finite, got " + format_number(box.edges[d]));
    check_size(position, 2 * n, source, "/particles/all/position (flattened)");
    if (!position_low.empty()) check_size(position_low, 2 * n, source, "/particles/all/position_low (flattened)");
    if (mass.empty()) mass.assign(n, 1.0);
    if (species.empty()) {
        species.assign(n, 0);
        for (std::size_t i = 0; i < n; ++i) species[i] = diameter[i] > 1.0 + 1e-12 ? 1 : 0;
    }
    if (fixed.empty()) fixed.assign(n, 0);
    if (rattler.empty()) rattler.assign(n, 0);
    check_size(mass, n, source, "/particles/all/mass");
    check_size(species, n, source, "/particles/all/species");
    check_size(fixed, n, source, "/particles/all/fixed");
    check_size(rattler, n, source, "/particles/all/rattler");
    detail::check_disk_values(*this, source, 0);
    detail::check_contact_indices(contacts, n, source);
    const double alpha = parameters.alpha;
    JAMVIB_VERIFY(std::isfinite(alpha) && alpha > 0.0,
                  source + ": /parameters alpha must be positive and finite, got " + format_number(alpha));
}

}  // namespace jamvib
