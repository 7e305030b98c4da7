#include "jamvib/neighbors.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <optional>
#include <utility>

#include "core/neighbor_scan.hpp"
#include "core/thread_policy.hpp"
#include "core/thread_team.hpp"

namespace jamvib {

namespace {

/// Disks from which find_pairs scans on more than one thread (as FIRE's threaded_from_n).
constexpr std::size_t threaded_from_n = 20000;

double max_diameter(const Packing& p) {
    double m = 0.0;
    for (double d : p.diameter) m = std::max(m, d);
    return m;
}

// Brute force over pairs and every periodic image within the cutoff: used for boxes too
// small for a 3×3 cell stencil (then N is small, so O(N²) is cheap).
void all_pairs(const Packing& p, const double* x, double extra, std::vector<Pair>& out) {
    const std::size_t n = p.size();
    const double lx = p.box.edges[0], ly = p.box.edges[1];
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j) {
            const double cut = p.sigma(i, j) + extra;
            const double dx = x[2 * i] - x[2 * j], dy = x[2 * i + 1] - x[2 * j + 1];
            if (!p.box.periodic) {
                if (dx * dx + dy * dy < cut * cut) out.push_back({std::uint32_t(i), std::uint32_t(j), 0, 0});
                continue;
            }
            const int sx0 = int(std::ceil((-cut - dx) / lx)), sx1 = int(std::floor((cut - dx) / lx));
            const int sy0 = int(std::ceil((-cut - dy) / ly)), sy1 = int(std::floor((cut - dy) / ly));
            for (int sx = sx0; sx <= sx1; ++sx)
                for (int sy = sy0; sy <= sy1; ++sy) {
                    const double ex = dx + sx * lx, ey = dy + sy * ly;
                    if (ex * ex + ey * ey < cut * cut)
                        out.push_back({std::uint32_t(i), std::uint32_t(j), std::int16_t(sx), std::int16_t(sy)});
                }
        }
}

// How find_pairs searches: by brute force over pairs (boxes too small for a 3×3 stencil, few
// open-box disks) or with nc[0] × nc[1] cells of size len/nc from the corner lo.
struct CellGrid {
    bool brute = false;
    double lo[2] = {0.0, 0.0}, len[2] = {1.0, 1.0};
    int nc[2] = {1, 1};
};

CellGrid plan_grid(const Packing& p, const double* x, double extra) {
    CellGrid g;
    const std::size_t n = p.size();
    const double cell_min = max_diameter(p) + extra;
    g.len[0] = p.box.edges[0];
    g.len[1] = p.box.edges[1];
    if (!p.box.periodic) {
        double hi[2] = {x[0], x[1]};
        g.lo[0] = x[0];
        g.lo[1] = x[1];
        for (std::size_t i = 0; i < n; ++i)
            for (int d = 0; d < 2; ++d) {
                g.lo[d] = std::min(g.lo[d], x[2 * i + d]);
                hi[d] = std::max(hi[d], x[2 * i + d]);
            }
        for (int d = 0; d < 2; ++d) g.len[d] = std::max(hi[d] - g.lo[d], cell_min) * (1 + 1e-12) + 1e-300;
    }
    // Cap cell counts so that 2D cell arrays stay O(N), for periodic and open boxes alike
    // (an open box's extent is that of its disks, which can be far apart). The cap is applied
    // in floating point, before the conversion to int, so that any extent converts safely.
    const double cap = std::max(3.0, std::floor(4.0 * std::sqrt(double(n))));
    for (int d = 0; d < 2; ++d) g.nc[d] = int(std::clamp(std::floor(g.len[d] / cell_min), 1.0, cap));
    g.brute = p.box.periodic ? (g.nc[0] < 3 || g.nc[1] < 3) : (n < 64);
    return g;
}

// Periodic images of one pair that a cutoff \p cut can reach in a box of edges lx × ly.
double images_within(double cut, double lx, double ly) {
    return (std::floor(2.0 * cut / lx) + 1.0) * (std::floor(2.0 * cut / ly) + 1.0);
}

}  // namespace

double pair_candidates(const Packing& p, const double* x, double extra) {
    const std::size_t n = p.size();
    if (n < 2) return 0.0;
    const CellGrid g = plan_grid(p, x, extra);
    const double all = 0.5 * double(n) * double(n - 1);
    if (g.brute)
        return p.box.periodic ? all * images_within(max_diameter(p) + extra, p.box.edges[0], p.box.edges[1]) : all;
    std::vector<std::uint32_t> count(std::size_t(g.nc[0]) * std::size_t(g.nc[1]), 0);
    for (std::size_t i = 0; i < n; ++i) {
        int c[2];
        for (int d = 0; d < 2; ++d) {
            double u = (x[2 * i + d] - g.lo[d]) / g.len[d];
            if (p.box.periodic) u -= std::floor(u);
            c[d] = int(std::clamp(u * g.nc[d], 0.0, double(g.nc[d] - 1)));
        }
        ++count[std::size_t(c[0] + g.nc[0] * c[1])];
    }
    // The same half stencil as the scan of find_pairs: a cell with itself and 4 neighbours.
    static constexpr int stencil[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}};
    double total = 0.0;
    for (int cy = 0; cy < g.nc[1]; ++cy)
        for (int cx = 0; cx < g.nc[0]; ++cx) {
            const double here = count[std::size_t(cx + g.nc[0] * cy)];
            total += 0.5 * here * (here - 1.0);
            for (const auto& st : stencil) {
                int ox = cx + st[0], oy = cy + st[1];
                if (p.box.periodic) {
                    ox = (ox + g.nc[0]) % g.nc[0];
                    oy = (oy + g.nc[1]) % g.nc[1];
                } else if (ox < 0 || oy < 0 || ox >= g.nc[0] || oy >= g.nc[1]) {
                    continue;
                }
                total += here * double(count[std::size_t(ox + g.nc[0] * oy)]);
            }
        }
    return total;
}

namespace {

// find_pairs on \p team, or (null) on a team of its own from threaded_from_n disks on.
std::vector<Pair> scan_pairs(const Packing& p, const double* x, double extra, detail::ThreadTeam* team) {
    std::vector<Pair> out;
    const std::size_t n = p.size();
    if (n < 2) return out;
    const CellGrid g = plan_grid(p, x, extra);
    if (g.brute) {
        all_pairs(p, x, extra, out);
        return out;
    }
    const int nc[2] = {g.nc[0], g.nc[1]};
    const double lo[2] = {g.lo[0], g.lo[1]}, len[2] = {g.len[0], g.len[1]};
    const std::size_t ncell = std::size_t(nc[0]) * std::size_t(nc[1]);
    std::vector<std::uint32_t> head(ncell + 1, 0), order(n), cell_of(n);
    for (std::size_t i = 0; i < n; ++i) {
        int c[2];
        for (int d = 0; d < 2; ++d) {
            double u = (x[2 * i + d] - lo[d]) / len[d];
            if (p.box.periodic) u -= std::floor(u);
            c[d] = int(std::clamp(u * nc[d], 0.0, double(nc[d] - 1)));
        }
        cell_of[i] = std::uint32_t(c[0] + nc[0] * c[1]);
        ++head[cell_of[i] + 1];
    }
    for (std::size_t c = 0; c < ncell; ++c) head[c + 1] += head[c];
    {
        std::vector<std::uint32_t> fill(head.begin(), head.end() - 1);
        for (std::size_t i = 0; i < n; ++i) order[fill[cell_of[i]]++] = std::uint32_t(i);
    }
    const double lx = p.box.edges[0], ly = p.box.edges[1];
    // Positions and diameters in cell order, so that the scan below reads each cell's disks
    // contiguously (the disks' own order may be anything) and its inner loop streams.
    std::vector<double> cx(n), cy(n), cd(n);
    for (std::size_t a = 0; a < n; ++a) {
        const std::uint32_t i = order[a];
        cx[a] = x[2 * i];
        cy[a] = x[2 * i + 1];
        cd[a] = p.diameter[i];
    }
    const double inv_lx = 1.0 / lx, inv_ly = 1.0 / ly;
    // The nearest periodic image: the shift s with |d + s·L| ≤ L/2, without a branch (a
    // product, a copysign and a truncation; the former division and nearbyint call per
    // candidate). Wherever the result matters, |d + s·L| < σ + extra ≤ L/3 (at least three
    // cells per side), so the image is unique.
    auto image = [](double d, double inv) {
        const double t = d * inv;
        return -int(t + std::copysign(0.5, t));
    };
    const double* const px = cx.data();
    const double* const py = cy.data();
    const double* const pd = cd.data();
    const std::uint32_t* const po = order.data();
    const std::uint32_t* const ph = head.data();
    const bool periodic = p.box.periodic;
    // The pairs of the cells in rows [y0, y1), in row-major cell order, into a vector of the
    // calling thread's own frame: two vectors side by side on one stack put both threads'
    // end pointers in one cache line, and every push_back bounced it between the cores (the
    // two-thread scan then took as long as one). Every candidate is written and the count
    // advanced only for a pair within the cutoff: about half the candidates are, so a branch
    // there was mispredicted at every other candidate.
    auto scan_rows = [&, px, py, pd, po, ph, periodic, lx, ly, inv_lx, inv_ly, extra](int y0, int y1,
                                                                                      std::size_t expected) {
        std::vector<Pair> dst(expected);
        std::size_t count = 0;
        for (int cyi = y0; cyi < y1; ++cyi)
            for (int cxi = 0; cxi < nc[0]; ++cxi) {
                const std::size_t c = std::size_t(cxi + nc[0] * cyi);
                // Half stencil: self, and 4 of the 8 neighbours, so each cell pair is visited once.
                static constexpr int stencil[5][2] = {{0, 0}, {1, 0}, {-1, 1}, {0, 1}, {1, 1}};
                for (const auto& st : stencil) {
                    int ox = cxi + st[0], oy = cyi + st[1];
                    if (periodic) {
                        ox = (ox + nc[0]) % nc[0];
                        oy = (oy + nc[1]) % nc[1];
                    } else if (ox < 0 || oy < 0 || ox >= nc[0] || oy >= nc[1]) {
                        continue;
                    }
                    const std::size_t o = std::size_t(ox + nc[0] * oy);
                    const bool same = (o == c);
                    const std::size_t room = std::size_t(ph[c + 1] - ph[c]) * std::size_t(ph[o + 1] - ph[o]);
                    if (count + room > dst.size()) dst.resize(std::max(2 * dst.size(), count + room));
                    Pair* const out = dst.data();
                    for (std::uint32_t a = ph[c]; a < ph[c + 1]; ++a) {
                        const double xa = px[a], ya = py[a], da = pd[a];
                        const std::uint32_t ia = po[a];
                        for (std::uint32_t b = same ? a + 1 : ph[o]; b < ph[o + 1]; ++b) {
                            double dx = xa - px[b], dy = ya - py[b];
                            int sx = 0, sy = 0;
                            if (periodic) {
                                sx = image(dx, inv_lx);
                                sy = image(dy, inv_ly);
                                dx += sx * lx;
                                dy += sy * ly;
                            }
                            const double cut = 0.5 * (da + pd[b]) + extra;
                            const std::uint32_t ib = po[b];
                            const bool ordered = ia < ib;
                            const int sign = ordered ? 1 : -1;
                            out[count] = {ordered ? ia : ib, ordered ? ib : ia, std::int16_t(sign * sx),
                                          std::int16_t(sign * sy)};
                            count += dx * dx + dy * dy < cut * cut ? 1 : 0;
                        }
                    }
                }
            }
        dst.resize(count);
        return dst;
    };
    // Large packings: the cell rows in the team's T contiguous parts, each part's pairs
    // appended in part order, so the list is the same, in the same order, as from one thread.
    // (In FIRE quenches the rebuilds were 17 % of an N = 1e6 run, on one core of two.)
    const bool threaded = n >= threaded_from_n && nc[1] >= 2;
    std::optional<detail::ThreadTeam> own;
    if (threaded && team == nullptr)
        own.emplace(std::min<unsigned>(detail::threads_for(n, 0, threaded_from_n), unsigned(nc[1])));
    detail::ThreadTeam* const scan_team = !threaded ? nullptr : team != nullptr ? team : &*own;
    if (scan_team == nullptr || scan_team->size() == 1) {
        out = scan_rows(0, nc[1], 3 * n + 64);  // (~1.2 N pairs at a skin of 0.1)
        return out;
    }
    const unsigned parts = scan_team->size();
    std::vector<std::vector<Pair>> part_pairs(parts);
    std::vector<std::exception_ptr> failure(parts);
    auto scan_part = [&](unsigned t) {
        const auto [y0, y1] = scan_team->range(std::size_t(nc[1]), t);
        try {
            // Part 0 with room for the others too, which are appended to it.
            part_pairs[t] = scan_rows(int(y0), int(y1), t == 0 ? 3 * n + 64 : 3 * n / parts + 64);
        } catch (...) {
            failure[t] = std::current_exception();
        }
    };
    scan_team->run(scan_part);
    for (const std::exception_ptr& f : failure)
        if (f) std::rethrow_exception(f);
    out = std::move(part_pairs[0]);
    for (unsigned t = 1; t < parts; ++t) out.insert(out.end(), part_pairs[t].begin(), part_pairs[t].end());
    return out;
}

}  // namespace

std::vector<Pair> find_pairs(const Packing& p, const double* x, double extra) {
    return scan_pairs(p, x, extra, nullptr);
}

namespace detail {
std::vector<Pair> find_pairs(const Packing& p, const double* x, double extra, ThreadTeam& team) {
    return scan_pairs(p, x, extra, &team);
}
}  // namespace detail

std::vector<Pair> network_pairs(const Packing& p, const double* x) {
    std::vector<Contact> sorted;
    sorted.reserve(p.contacts.size());
    for (const Contact& c : p.contacts) sorted.push_back({std::min(c[0], c[1]), std::max(c[0], c[1])});
    std::sort(sorted.begin(), sorted.end());
    const double lx = p.box.edges[0], ly = p.box.edges[1];
    std::vector<Pair> out;
    out.reserve(sorted.size());
    for (std::size_t a = 0; a < sorted.size();) {
        std::size_t b = a;
        while (b < sorted.size() && sorted[b] == sorted[a]) ++b;
        const auto i = std::uint32_t(sorted[a][0]), j = std::uint32_t(sorted[a][1]);
        const double dx = x[2 * i] - x[2 * j], dy = x[2 * i + 1] - x[2 * j + 1];
        if (!p.box.periodic) {
            for (std::size_t k = a; k < b; ++k) out.push_back({i, j, 0, 0});
        } else if (b - a == 1) {
            out.push_back(
                {i, j, std::int16_t(-int(std::nearbyint(dx / lx))), std::int16_t(-int(std::nearbyint(dy / ly)))});
        } else {
            // Several images of one pair in contact: take the b − a nearest images.
            std::vector<std::pair<double, std::array<int, 2>>> images;
            const int cx = -int(std::nearbyint(dx / lx)), cy = -int(std::nearbyint(dy / ly));
            for (int sx = cx - 2; sx <= cx + 2; ++sx)
                for (int sy = cy - 2; sy <= cy + 2; ++sy) {
                    const double ex = dx + sx * lx, ey = dy + sy * ly;
                    images.push_back({ex * ex + ey * ey, {sx, sy}});
                }
            std::sort(images.begin(), images.end());
            for (std::size_t k = 0; k < b - a && k < images.size(); ++k)
                out.push_back({i, j, std::int16_t(images[k].second[0]), std::int16_t(images[k].second[1])});
        }
        a = b;
    }
    return out;
}

void NeighborList::build(const Packing& packing, const double* position) {
    pairs_ = find_pairs(packing, position, skin_);
    reference_.assign(position, position + 2 * packing.size());
    ++rebuilds_;
}

bool NeighborList::needs_rebuild(const Packing& packing, const double* position) const {
    if (reference_.size() != 2 * packing.size()) return true;
    const double limit = 0.25 * skin_ * skin_;  // (skin/2)²
    for (std::size_t k = 0; k < packing.size(); ++k) {
        const double dx = position[2 * k] - reference_[2 * k], dy = position[2 * k + 1] - reference_[2 * k + 1];
        if (dx * dx + dy * dy > limit) return true;
    }
    return false;
}

bool NeighborList::update(const Packing& packing, const double* position) {
    if (!needs_rebuild(packing, position)) return false;
    build(packing, position);
    return true;
}

std::vector<Pair> law_pairs(const Packing& p, Sides sides) {
    return sides == Sides::double_sided ? network_pairs(p, p.position.data()) : find_pairs(p, p.position.data(), 0.0);
}

}  // namespace jamvib
