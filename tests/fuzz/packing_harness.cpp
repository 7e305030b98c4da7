#include "fuzz/packing_harness.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <limits>
#include <new>

#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"

namespace jamvib::fuzz {

namespace {

[[noreturn]] void broken(const std::string& path, const std::string& what) {
    std::fprintf(stderr, "fuzz: %s: %s\n", path.c_str(), what.c_str());
    std::fflush(stderr);
    std::abort();
}

// Contacts by brute force over pairs and periodic images, independent of the cell list:
// for each pair, the images at r < σ_ij·(1 − band) must be listed and at most those with
// r < σ_ij·(1 + band) may be (the reader's rounding band is far below 1e-9 here).
void check_contacts_by_brute_force(const std::string& path, const Packing& p) {
    const double band = 1e-9;
    std::vector<Contact> listed = p.contacts;
    std::sort(listed.begin(), listed.end());
    for (std::size_t i = 0; i < p.size(); ++i)
        for (std::size_t j = i + 1; j < p.size(); ++j) {
            int sure = 0, possible = 0;
            const int reach = p.box.periodic ? 3 : 0;
            for (int sx = -reach; sx <= reach; ++sx)
                for (int sy = -reach; sy <= reach; ++sy) {
                    const double dx = p.position[2 * i] - p.position[2 * j] + sx * p.box.edges[0];
                    const double dy = p.position[2 * i + 1] - p.position[2 * j + 1] + sy * p.box.edges[1];
                    const double r = std::hypot(dx, dy), s = p.sigma(i, j);
                    sure += r < s * (1 - band) ? 1 : 0;
                    possible += r < s * (1 + band) ? 1 : 0;
                }
            const Contact c{std::int64_t(i), std::int64_t(j)};
            const auto range = std::equal_range(listed.begin(), listed.end(), c);
            const int times = int(range.second - range.first);
            if (times < sure || times > possible)
                broken(path, "accepted with contact (" + std::to_string(i) + ", " + std::to_string(j) + ") listed "
                                 + std::to_string(times) + " times, in contact through " + std::to_string(sure) + " to "
                                 + std::to_string(possible) + " images");
        }
}

void check_accepted(const std::string& path, Packing p) {
    const std::size_t n = p.size();
    if (n == 0) broken(path, "accepted with no particles");
    if (p.position.size() != 2 * n || p.mass.size() != n || p.species.size() != n || p.fixed.size() != n
        || p.rattler.size() != n)
        broken(path, "accepted with arrays of inconsistent sizes");
    const Packing before = p;
    try {
        p.validate("fuzz");  // fills nothing on an accepted packing: it must already be valid
    } catch (const Error& e) {
        broken(path, std::string("accepted, but Packing::validate refuses it: ") + e.what());
    }
    if (p.mass != before.mass || p.rattler != before.rattler) broken(path, "validate changed an accepted packing");
    for (std::size_t i = 0; i < n; ++i) {
        if (!(p.diameter[i] >= 1e-3 && p.diameter[i] <= 1e3)) broken(path, "accepted a diameter out of range");
        if ((p.rattler[i] != 0 && p.rattler[i] != 1) || (p.fixed[i] != 0 && p.fixed[i] != 1))
            broken(path, "accepted a flag that is not 0 or 1");
    }
    if (!(p.packing_fraction() <= 10.0)) broken(path, "accepted phi above 10");
    for (const Contact& c : p.contacts)
        if (c[0] < 0 || c[1] < 0 || c[0] >= std::int64_t(n) || c[1] >= std::int64_t(n) || c[0] >= c[1])
            broken(path, "accepted a contact with bad indices");
    if (p.rattler != find_rattlers(p, p.contacts)) broken(path, "accepted rattler flags that are not the network's");
    // The brute force is O(N²): the corpus packings are small, grown ones are skipped.
    if (p.parameters.sides == Sides::single && n <= 400) check_contacts_by_brute_force(path, p);
}

}  // namespace

Outcome read_and_check(const std::string& path) {
    Packing p;
    try {
        p = read_packing(path);
    } catch (const Error&) {
        return Outcome::refused;
    } catch (const std::bad_alloc&) {
        broken(path, "std::bad_alloc: an allocation the file's real size does not justify");
    } catch (const std::exception& e) {
        broken(path, std::string("exception other than jamvib::Error: ") + e.what());
    } catch (...) {
        broken(path, "non-standard exception");
    }
    check_accepted(path, std::move(p));
    return Outcome::accepted;
}

Outcome read_bytes_and_check(const std::uint8_t* data, std::size_t size, const std::string& path) {
    {
        std::ofstream out(path, std::ios::binary | std::ios::trunc);
        out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
        if (!out) broken(path, "cannot write the input");
    }
    return read_and_check(path);
}

}  // namespace jamvib::fuzz
