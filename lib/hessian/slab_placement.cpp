// place_slab: disks of a packing held in slabs sent to the ranks whose rows of K they lie in,
// with the strips beside as a halo; the network routed to its disks' owners through a
// directory split by disk index; the file's claims about neighbours checked where the
// neighbours are.
#include "hessian/slab_placement.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <exception>
#include <limits>
#include <numeric>
#include <optional>
#include <unordered_map>

#include "core/agreed.hpp"
#include "core/packing_checks.hpp"
#include "io/packing_file.hpp"
#include "jamvib/error.hpp"
#include "jamvib/neighbors.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib::detail {

namespace {

/// One disk on the move.
struct DiskRecord {
    double x, y, diameter, mass;
    std::uint32_t index;
    std::int8_t fixed, rattler;
};

/// A network pair on the move, with the owner of its first disk once the directory knows it.
struct PairRecord {
    std::uint32_t i, j;  // disk indices fit 32 bits (read_packing_header)
    std::int32_t owner_i;
};

struct Comm {
    MPI_Comm comm;
    int rank = 0, size = 1;
    explicit Comm(MPI_Comm c) : comm(c) {
        MPI_Comm_rank(c, &rank);
        MPI_Comm_size(c, &size);
    }
};

/// The rank of item \p b of \p n split evenly over \p ranks.
int rank_of(std::size_t b, std::size_t n, std::size_t ranks) { return int(even_split_rank(b, n, ranks)); }

/// Input error on every rank of \p c unless \p fits holds on every rank (collective): a rank's
/// part of the packing travels in messages counted in int bytes.
void verify_on_every_rank(bool fits, const Comm& c) {
    int all = fits ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &all, 1, MPI_INT, MPI_MIN, c.comm);
    JAMVIB_VERIFY(all == 1, "the distributed layout: a rank's part of the packing exceeds 2 GiB; run on more ranks");
}

/// Sends out[q] to rank q and returns what every rank sent here, in rank order (collective).
/// \p out is emptied as it is packed, so that it and the send buffer are not held twice.
template <typename T>
std::vector<T> all_to_all(std::vector<std::vector<T>>& out, const Comm& c) {
    const auto P = std::size_t(c.size);
    std::vector<int> send_counts(P), send_displs(P, 0), recv_counts(P), recv_displs(P, 0);
    std::size_t total = 0;
    for (std::size_t q = 0; q < P; ++q) total += out[q].size() * sizeof(T);
    // MPI counts are int: agreed before the collective, so that no rank waits in it alone.
    verify_on_every_rank(total < std::size_t(std::numeric_limits<int>::max()), c);
    std::vector<char> send(total);
    for (std::size_t q = 0, at = 0; q < P; ++q) {
        send_counts[q] = int(out[q].size() * sizeof(T));
        send_displs[q] = int(at);
        if (!out[q].empty()) std::memcpy(send.data() + at, out[q].data(), out[q].size() * sizeof(T));
        at += out[q].size() * sizeof(T);
        std::vector<T>().swap(out[q]);
    }
    MPI_Alltoall(send_counts.data(), 1, MPI_INT, recv_counts.data(), 1, MPI_INT, c.comm);
    std::size_t received = 0;
    for (std::size_t q = 0; q < P; ++q) {
        recv_displs[q] = int(received);
        received += std::size_t(recv_counts[q]);
    }
    verify_on_every_rank(received < std::size_t(std::numeric_limits<int>::max()), c);
    std::vector<T> in(received / sizeof(T));
    MPI_Alltoallv(send.data(), send_counts.data(), send_displs.data(), MPI_BYTE, in.data(), recv_counts.data(),
                  recv_displs.data(), MPI_BYTE, c.comm);
    return in;
}

/// Every rank's \p mine, in rank order, on every rank (collective).
template <typename T>
std::vector<T> all_gather(const std::vector<T>& mine, const Comm& c) {
    const std::size_t bytes = mine.size() * sizeof(T);
    std::size_t total = bytes;
    MPI_Allreduce(MPI_IN_PLACE, &total, 1, MPI_UINT64_T, MPI_SUM, c.comm);
    JAMVIB_VERIFY(total < std::size_t(std::numeric_limits<int>::max()),
                  "the replicated layout gathers the packing on every rank: more than 2 GiB of it; use "
                  "--layout distributed");
    std::vector<int> counts(static_cast<std::size_t>(c.size)), displs(static_cast<std::size_t>(c.size), 0);
    const int mine_bytes = int(bytes);
    MPI_Allgather(&mine_bytes, 1, MPI_INT, counts.data(), 1, MPI_INT, c.comm);
    for (std::size_t q = 1; q < counts.size(); ++q) displs[q] = displs[q - 1] + counts[q - 1];
    std::vector<T> all(total / sizeof(T));
    MPI_Allgatherv(mine.data(), mine_bytes, MPI_BYTE, all.data(), counts.data(), displs.data(), MPI_BYTE, c.comm);
    return all;
}

/// Where the strips go: rank q owns blocks [first(q), first(q + 1)); a strip's disks are
/// owned by the ranks of its blocks and (a fixed disk or rattler) the rank of the next block.
class StripMap {
public:
    StripMap(const Strips& strips, std::vector<std::int64_t> kept_before, int ranks)
        : strips_(strips), kept_before_(std::move(kept_before)), ranks_(ranks) {}
    [[nodiscard]] std::int64_t n_blocks() const { return kept_before_.back(); }
    [[nodiscard]] std::int64_t strip_count() const { return strips_.count; }
    [[nodiscard]] std::int64_t kept_before(std::int64_t s) const { return kept_before_[std::size_t(s)]; }
    [[nodiscard]] int rank_of_block(std::int64_t b) const {
        const std::int64_t nb = n_blocks();
        return nb == 0 ? 0 : rank_of(std::size_t(std::min(b, nb - 1)), std::size_t(nb), std::size_t(ranks_));
    }
    /// The ranks that own a disk of strip s: an interval.
    [[nodiscard]] std::pair<int, int> owners(std::int64_t s) const {
        return {rank_of_block(kept_before(s)), rank_of_block(kept_before(s + 1))};
    }
    /// The ranks that hold strip t: its owners and those of the strips beside it (the halo).
    [[nodiscard]] const std::vector<int>& receivers(std::int64_t t) {
        auto& r = cache_[t];
        if (!r.empty()) return r;
        std::vector<char> mark(std::size_t(ranks_), 0);
        for (std::int64_t d = -1; d <= 1; ++d) {
            std::int64_t s = t + d;
            if (strips_.periodic) s = (s % strips_.count + strips_.count) % strips_.count;
            if (s < 0 || s >= strips_.count) continue;
            const auto [lo, hi] = owners(s);
            for (int q = lo; q <= hi; ++q) mark[std::size_t(q)] = 1;
        }
        for (int q = 0; q < ranks_; ++q)
            if (mark[std::size_t(q)]) r.push_back(q);
        return r;
    }

private:
    Strips strips_;
    std::vector<std::int64_t> kept_before_;  ///< [count + 1] kept disks in the strips before s
    int ranks_;
    std::unordered_map<std::int64_t, std::vector<int>> cache_;
};

/// The slab's disks sent to the ranks of their strips and ordered there: the placement
/// without the network. \p disks: this rank's part; a disk is kept (has rows) unless fixed
/// or flagged rattler.
struct Placement {
    std::vector<DiskRecord> disks;  ///< local: this rank's blocks in block order, then the rest
    std::vector<std::int64_t> block;
    std::vector<int> owner;
    std::vector<std::int64_t> strip;
    std::int64_t n_blocks = 0, first_block = 0, end_block = 0;
};

Placement place(std::vector<DiskRecord>&& mine, const Box& box, std::size_t n, const Comm& c,
                std::optional<StripMap>& map_out) {
    double dmax = 0;
    for (const DiskRecord& d : mine) dmax = std::max(dmax, d.diameter);
    MPI_Allreduce(MPI_IN_PLACE, &dmax, 1, MPI_DOUBLE, MPI_MAX, c.comm);
    const Strips strips = make_strips(box, dmax, n);
    std::vector<std::int64_t> kept(std::size_t(strips.count) + 1, 0);
    for (const DiskRecord& d : mine)
        if (!d.fixed && !d.rattler) ++kept[std::size_t(strips.of(d.y)) + 1];
    MPI_Allreduce(MPI_IN_PLACE, kept.data(), int(kept.size()), MPI_INT64_T, MPI_SUM, c.comm);
    std::partial_sum(kept.begin(), kept.end(), kept.begin());
    map_out.emplace(strips, std::move(kept), c.size);
    StripMap& map = *map_out;
    std::vector<std::vector<DiskRecord>> out(std::size_t(c.size));
    for (const DiskRecord& d : mine)
        for (int q : map.receivers(strips.of(d.y))) out[std::size_t(q)].push_back(d);
    std::vector<DiskRecord>().swap(mine);
    std::vector<DiskRecord> in = all_to_all(out, c);
    // Every disk of a strip this rank holds has arrived: order each strip by x, then index,
    // and number its kept disks from the blocks before it.
    const double lx = box.edges[0];
    std::vector<std::int64_t> strip(in.size());
    std::vector<double> x(in.size());
    for (std::size_t k = 0; k < in.size(); ++k) {
        strip[k] = strips.of(in[k].y);
        x[k] = wrapped(in[k].x, lx, box.periodic);
    }
    std::vector<std::size_t> order(in.size());
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        if (strip[a] != strip[b]) return strip[a] < strip[b];
        if (x[a] != x[b]) return x[a] < x[b];
        return in[a].index < in[b].index;
    });
    Placement p;
    p.n_blocks = map.n_blocks();
    p.first_block = first_block_of_rank(p.n_blocks, c.rank, c.size);
    p.end_block = first_block_of_rank(p.n_blocks, c.rank + 1, c.size);
    std::vector<std::int64_t> block(in.size(), -1);
    std::vector<int> owner(in.size(), 0);
    for (std::size_t a = 0; a < order.size();) {
        const std::int64_t s = strip[order[a]];
        std::int64_t next = map.kept_before(s);
        for (; a < order.size() && strip[order[a]] == s; ++a) {
            const std::size_t k = order[a];
            if (!in[k].fixed && !in[k].rattler) block[k] = next++;
            owner[k] = map.rank_of_block(block[k] >= 0 ? block[k] : next);
        }
    }
    // This rank's blocks first, in block order (they are consecutive in `order`), then the rest.
    std::vector<std::size_t> local;
    local.reserve(in.size());
    for (std::size_t k : order)
        if (block[k] >= p.first_block && block[k] < p.end_block) local.push_back(k);
    JAMVIB_ASSERT(std::int64_t(local.size()) == p.end_block - p.first_block);
    for (std::size_t k : order)
        if (!(block[k] >= p.first_block && block[k] < p.end_block)) local.push_back(k);
    for (std::size_t k : local) {
        p.disks.push_back(in[k]);
        p.block.push_back(block[k]);
        p.owner.push_back(owner[k]);
        p.strip.push_back(strip[k]);
    }
    return p;
}

/// Local index of a whole-packing index (sorted lookup), −1 if not here.
class LocalIndex {
public:
    explicit LocalIndex(const std::vector<DiskRecord>& disks) {
        sorted_.reserve(disks.size());
        for (std::size_t k = 0; k < disks.size(); ++k) sorted_.emplace_back(disks[k].index, std::uint32_t(k));
        std::sort(sorted_.begin(), sorted_.end());
    }
    [[nodiscard]] std::int64_t operator()(std::int64_t global) const {
        const auto it = std::lower_bound(sorted_.begin(), sorted_.end(), std::make_pair(std::uint32_t(global), 0u));
        return it != sorted_.end() && it->first == std::uint32_t(global) ? std::int64_t(it->second) : -1;
    }

private:
    std::vector<std::pair<std::uint32_t, std::uint32_t>> sorted_;
};

/// The owner of each disk of an even range of indices (this rank's part of the directory),
/// from every rank's owned disks; a disk held by two ranks or by none is an input error
/// (agreed). Collective.
std::vector<std::int32_t> directory(const Placement& p, std::size_t n, const std::string& source, const Comm& c) {
    const auto P = std::size_t(c.size);
    const std::size_t dir_first = even_split_first(n, std::size_t(c.rank), P);
    const std::size_t dir_end = even_split_first(n, std::size_t(c.rank) + 1, P);
    std::vector<std::vector<std::pair<std::uint32_t, std::int32_t>>> to_dir(P);
    for (std::size_t k = 0; k < p.disks.size(); ++k)
        if (p.owner[k] == c.rank)
            to_dir[std::size_t(rank_of(p.disks[k].index, n, P))].emplace_back(p.disks[k].index, c.rank);
    std::vector<std::int32_t> owner_of(dir_end - dir_first, -1);
    const auto entries = all_to_all(to_dir, c);
    agreed_over_ranks([&] {
        for (const auto& [index, owner] : entries) {
            JAMVIB_VERIFY(owner_of[index - dir_first] < 0,
                          source + ": disk " + std::to_string(index) + " is in two ranks' parts of the packing");
            owner_of[index - dir_first] = owner;
        }
        for (std::size_t d = 0; d < owner_of.size(); ++d)
            JAMVIB_VERIFY(owner_of[d] >= 0,
                          source + ": disk " + std::to_string(dir_first + d) + " is in no rank's part of the packing");
    });
    return owner_of;
}

/// The network pairs of \p contacts (anywhere) delivered to the owners of their disks,
/// through the directory (\p owner_of: this rank's part).
std::vector<Contact> route_contacts(const std::vector<Contact>& contacts, const std::vector<std::int32_t>& owner_of,
                                    std::size_t n, const Comm& c) {
    const auto P = std::size_t(c.size);
    const std::size_t dir_first = even_split_first(n, std::size_t(c.rank), P);
    std::vector<std::vector<PairRecord>> out(P);
    for (const Contact& q : contacts)
        out[std::size_t(rank_of(std::size_t(q[0]), n, P))].push_back({std::uint32_t(q[0]), std::uint32_t(q[1]), -1});
    std::vector<PairRecord> at_i = all_to_all(out, c);
    for (auto& v : out) v.clear();
    for (PairRecord& q : at_i) {
        q.owner_i = owner_of[std::size_t(q.i) - dir_first];
        out[std::size_t(rank_of(std::size_t(q.j), n, P))].push_back(q);
    }
    at_i = {};
    std::vector<PairRecord> at_j = all_to_all(out, c);
    for (auto& v : out) v.clear();
    for (const PairRecord& q : at_j) {
        const std::int32_t owner_j = owner_of[std::size_t(q.j) - dir_first];
        out[std::size_t(q.owner_i)].push_back(q);
        if (owner_j != q.owner_i) out[std::size_t(owner_j)].push_back(q);
    }
    at_j = {};
    std::vector<Contact> mine;
    for (const PairRecord& q : all_to_all(out, c)) mine.push_back({std::int64_t(q.i), std::int64_t(q.j)});
    return mine;
}

/// The rattlers of the network by peeling, as find_rattlers, over the ranks: each round every
/// rank flags its disks with fewer than 3 contacts to disks not yet flagged and tells the
/// ranks holding them (Jacobi rounds reach the same fixed point as the serial peeling: the
/// largest set whose every non-fixed disk has 3 contacts inside it). Returns the flags of
/// every local disk (halo ones as their owners found them).
std::vector<std::int8_t> peel_rattlers(const Packing& local, const std::vector<char>& owned,
                                       const std::vector<std::int64_t>& strip_of, StripMap& map,
                                       const std::vector<std::uint32_t>& global, const LocalIndex& index,
                                       const Comm& c) {
    const std::size_t n = local.size();
    // Both directions of every listing (images counted), by disk.
    std::vector<std::size_t> start(n + 1, 0);
    for (const Contact& q : local.contacts) {
        ++start[std::size_t(q[0]) + 1];
        ++start[std::size_t(q[1]) + 1];
    }
    std::partial_sum(start.begin(), start.end(), start.begin());
    std::vector<std::uint32_t> adjacent(start.back());
    std::vector<std::size_t> fill(start.begin(), start.end() - 1);
    for (const Contact& q : local.contacts) {
        adjacent[fill[std::size_t(q[0])]++] = std::uint32_t(q[1]);
        adjacent[fill[std::size_t(q[1])]++] = std::uint32_t(q[0]);
    }
    fill = {};
    // An owned disk's degree: its contacts to disks not flagged (this rank holds all of them).
    std::vector<std::int64_t> degree(n, 0);
    std::vector<std::int8_t> rattler(n, 0);
    std::vector<std::uint32_t> stack;
    for (std::size_t i = 0; i < n; ++i) {
        degree[i] = std::int64_t(start[i + 1] - start[i]);
        if (owned[i] && !local.fixed[i] && degree[i] < 3) {
            rattler[i] = 1;
            stack.push_back(std::uint32_t(i));
        }
    }
    for (;;) {
        // Peel here first, as find_rattlers does; only what crossed to other ranks' halos
        // needs a round of messages.
        std::vector<std::uint32_t> flagged;
        while (!stack.empty()) {
            const std::uint32_t j = stack.back();
            stack.pop_back();
            if (owned[j]) flagged.push_back(j);
            for (std::size_t e = start[j]; e < start[j + 1]; ++e) {
                const std::uint32_t i = adjacent[e];
                if (!owned[i] || rattler[i]) continue;
                if (--degree[i] < 3 && !local.fixed[i]) {
                    rattler[i] = 1;
                    stack.push_back(i);
                }
            }
        }
        long any = long(flagged.size());
        MPI_Allreduce(MPI_IN_PLACE, &any, 1, MPI_LONG, MPI_SUM, c.comm);
        if (any == 0) return rattler;
        std::vector<std::vector<std::uint32_t>> out(std::size_t(c.size));
        for (std::uint32_t i : flagged)
            for (int q : map.receivers(strip_of[i]))
                if (q != c.rank) out[std::size_t(q)].push_back(global[i]);
        for (std::uint32_t g : all_to_all(out, c)) {
            const std::int64_t k = index(g);
            if (k >= 0 && !rattler[std::size_t(k)]) {
                rattler[std::size_t(k)] = 1;
                stack.push_back(std::uint32_t(k));
            }
        }
    }
}

/// A pair is judged by the owner of its disk with the lower index: once over the ranks.
bool judged_here(const PlacedDisks& placed, std::uint32_t i, std::uint32_t j) {
    return placed.owned[placed.global[i] < placed.global[j] ? i : j] != 0;
}

}  // namespace

PlacedDisks place_slab(const PackingSlab& slab, const std::string& source, MPI_Comm comm) {
    const Comm c(comm);
    const std::size_t n = slab.total;
    agreed_over_ranks([&] {
        JAMVIB_VERIFY(slab.index.size() == slab.diameter.size() && slab.position.size() == 2 * slab.size()
                          && slab.mass.size() == slab.size() && slab.fixed.size() == slab.size()
                          && (slab.rattler.size() == slab.size() || !slab.rattlers_given),
                      source + ": a packing slab's arrays differ in length");
    });
    std::vector<DiskRecord> mine(slab.size());
    for (std::size_t k = 0; k < slab.size(); ++k)
        mine[k] = {slab.position[2 * k],
                   slab.position[2 * k + 1],
                   slab.diameter[k],
                   slab.mass[k],
                   slab.index[k],
                   slab.fixed[k],
                   std::int8_t(slab.rattlers_given ? slab.rattler[k] : 0)};
    std::optional<StripMap> map;
    agreed_over_ranks([&] {
        for (std::uint32_t i : slab.index)
            JAMVIB_VERIFY(i < n, source + ": disk index " + std::to_string(i) + " of a packing of " + std::to_string(n)
                                     + " disks");
        check_contact_indices(slab.contacts, n, source);
    });
    Placement p = place(std::move(mine), slab.box, n, c, map);
    std::vector<std::int32_t> owner_of = directory(p, n, source, c);

    // The local packing, and the network's pairs of this rank's disks.
    auto make_local = [&](const Placement& pl, PlacedDisks& out) {
        Packing& q = out.packing;
        q.box = slab.box;
        q.parameters = slab.parameters;
        const std::size_t m = pl.disks.size();
        q.position.resize(2 * m);
        q.diameter.resize(m);
        q.mass.resize(m);
        q.fixed.resize(m);
        q.rattler.resize(m);
        out.global.resize(m);
        out.owned.resize(m);
        for (std::size_t k = 0; k < m; ++k) {
            const DiskRecord& d = pl.disks[k];
            q.position[2 * k] = d.x;
            q.position[2 * k + 1] = d.y;
            q.diameter[k] = d.diameter;
            q.mass[k] = d.mass;
            q.fixed[k] = d.fixed;
            q.rattler[k] = d.rattler;
            out.global[k] = d.index;
            out.owned[k] = pl.owner[k] == c.rank;
        }
        q.species.assign(m, 0);
        out.block = pl.block;
    };
    PlacedDisks out;
    make_local(p, out);
    Packing& local = out.packing;
    const LocalIndex index(p.disks);
    auto judged = [&](std::uint32_t i, std::uint32_t j) { return judged_here(out, i, j); };
    auto touches_owned = [&](std::uint32_t i, std::uint32_t j) { return out.owned[i] || out.owned[j]; };
    // The pair search's candidates summed over the ranks (halos counted twice) against N, as
    // read_packing judges the whole.
    double candidates = local.size() > 1 ? pair_candidates(local, local.position.data(), 0.0) : 0.0;
    MPI_Allreduce(MPI_IN_PLACE, &candidates, 1, MPI_DOUBLE, MPI_SUM, comm);
    check_pile_up(source, candidates, n);
    agreed_over_ranks([&] {
        // Coincident disks make every pair law singular (no direction).
        if (local.size() > 0)
            for (const Pair& q : find_pairs(local, local.position.data(), 0.0)) {
                if (!judged(q.i, q.j)) continue;
                const double dx = local.position[2 * q.i] - local.position[2 * q.j] + q.sx * local.box.edges[0];
                const double dy = local.position[2 * q.i + 1] - local.position[2 * q.j + 1] + q.sy * local.box.edges[1];
                if (dx * dx + dy * dy <= 1e-24 * local.sigma(q.i, q.j) * local.sigma(q.i, q.j))
                    input_error(source + ": particles " + std::to_string(std::min(out.global[q.i], out.global[q.j]))
                                + " and " + std::to_string(std::max(out.global[q.i], out.global[q.j])) + " coincide");
            }
    });
    std::vector<Contact> routed;
    if (slab.contacts_given) {
        routed = route_contacts(slab.contacts, owner_of, n, c);
        // A listed pair whose partner is not here lies beyond the halo (2 σ_max): refused as
        // the whole reader refuses it, with its distance from the two owners' positions.
        const std::uint64_t none = std::numeric_limits<std::uint64_t>::max();
        std::uint64_t far = none;
        for (const Contact& q : routed)
            if (index(q[0]) < 0 || index(q[1]) < 0) far = std::min(far, std::uint64_t(q[0]) * n + std::uint64_t(q[1]));
        MPI_Allreduce(MPI_IN_PLACE, &far, 1, MPI_UINT64_T, MPI_MIN, comm);
        if (far != none) {
            const std::uint64_t ends[2] = {far / n, far % n};
            double at[6];  // x, y, σ of each end, from its owner
            std::fill(at, at + 6, -std::numeric_limits<double>::infinity());
            for (std::size_t k = 0; k < local.size(); ++k)
                for (int e = 0; e < 2; ++e)
                    if (out.owned[k] && out.global[k] == ends[e]) {
                        at[3 * e] = local.position[2 * k];
                        at[3 * e + 1] = local.position[2 * k + 1];
                        at[3 * e + 2] = local.diameter[k];
                    }
            MPI_Allreduce(MPI_IN_PLACE, at, 6, MPI_DOUBLE, MPI_MAX, comm);
            double dx = at[0] - at[3], dy = at[1] - at[4];
            slab.box.minimum_image(dx, dy);
            refuse_far_pair(source, slab.parameters.sides, ends[0], ends[1], std::hypot(dx, dy), 0.5 * (at[2] + at[5]));
        }
        agreed_over_ranks([&] {
            for (const Contact& q : routed) local.contacts.push_back({index(q[0]), index(q[1])});
            std::vector<Contact>().swap(routed);
            check_contacts(source, local, &out.global, judged);
        });
    } else if (local.size() > 0) {
        for (const Pair& q : find_pairs(local, local.position.data(), 0.0))
            if (touches_owned(q.i, q.j)) local.contacts.push_back({std::int64_t(q.i), std::int64_t(q.j)});
    }
    const std::vector<std::int8_t> found = peel_rattlers(local, out.owned, p.strip, *map, out.global, index, c);
    if (slab.rattlers_given) {
        // The lowest disk whose flag the network contradicts, as the whole reader names it.
        std::uint64_t wrong = std::numeric_limits<std::uint64_t>::max();
        std::size_t at = 0;
        for (std::size_t i = 0; i < local.size(); ++i)
            if (out.owned[i] && local.rattler[i] != found[i] && out.global[i] < wrong) {
                wrong = out.global[i];
                at = i;
            }
        std::uint64_t lowest = wrong;
        MPI_Allreduce(MPI_IN_PLACE, &lowest, 1, MPI_UINT64_T, MPI_MIN, comm);
        agreed_over_ranks([&] {
            if (lowest == wrong && wrong != std::numeric_limits<std::uint64_t>::max())
                input_error(source + ": /particles/all/rattler of particle " + std::to_string(wrong) + " is "
                            + std::to_string(local.rattler[at]) + " but the contact network makes it "
                            + (found[at] ? "a rattler" : "no rattler")
                            + " (fewer than 3 contacts to non-rattlers, iteratively; fixed disks never)");
        });
    } else {
        long any = 0;
        for (std::size_t i = 0; i < local.size(); ++i) any += out.owned[i] && found[i] ? 1 : 0;
        MPI_Allreduce(MPI_IN_PLACE, &any, 1, MPI_LONG, MPI_SUM, comm);
        if (any > 0) {
            // The rattlers have no rows: placed again by the found flags, the network (each
            // pair once, from the rank that judged it) with them.
            std::vector<DiskRecord> again;
            std::vector<Contact> pairs;
            for (std::size_t k = 0; k < p.disks.size(); ++k)
                if (out.owned[k]) {
                    again.push_back(p.disks[k]);
                    again.back().rattler = found[k];
                }
            for (const Contact& q : local.contacts)
                if (judged(std::uint32_t(q[0]), std::uint32_t(q[1])))
                    pairs.push_back(
                        {std::min<std::int64_t>(out.global[std::size_t(q[0])], out.global[std::size_t(q[1])]),
                         std::max<std::int64_t>(out.global[std::size_t(q[0])], out.global[std::size_t(q[1])])});
            p = place(std::move(again), slab.box, n, c, map);
            owner_of = directory(p, n, source, c);
            out = PlacedDisks{};
            make_local(p, out);
            const LocalIndex again_index(p.disks);
            for (const Contact& q : route_contacts(pairs, owner_of, n, c))
                out.packing.contacts.push_back({again_index(q[0]), again_index(q[1])});
        }
    }
    DofLayout& L = out.layout;
    L.n = n;
    L.n_blocks = p.n_blocks;
    L.first_block = p.first_block;
    L.end_block = p.end_block;
    for (std::int64_t b = 0; b < L.local_blocks(); ++b) L.owned_disks.push_back(out.global[std::size_t(b)]);
    std::int64_t counts[2] = {0, 0};  // fixed, rattlers
    for (std::size_t i = 0; i < out.packing.size(); ++i)
        if (out.owned[i]) {
            counts[0] += out.packing.fixed[i] ? 1 : 0;
            counts[1] += out.packing.rattler[i] ? 1 : 0;
        }
    MPI_Allreduce(MPI_IN_PLACE, counts, 2, MPI_INT64_T, MPI_SUM, comm);
    L.n_fixed = std::size_t(counts[0]);
    L.n_rattlers = std::size_t(counts[1]);
    L.translations = slab.box.periodic && L.n_fixed == 0;
    out.strips = map->strip_count();
    return out;
}

DistributedHessian assemble_placed(PlacedDisks&& placed, const PairLaw& law, const HessianOptions& options,
                                   MPI_Comm comm) {
    std::vector<std::uint32_t> owned(std::size_t(placed.layout.local_blocks()));
    std::iota(owned.begin(), owned.end(), 0u);  // a rank's blocks are its first disks
    DistributedHessian H =
        assemble_hessian(placed.packing, placed.block, owned, std::move(placed.layout), law, options, comm);
    placed = PlacedDisks{};  // the halo and its pairs are done with
    return H;
}

std::array<double, 2> count_pairs(const PlacedDisks& placed, const PairLaw& law, bool skip_rattlers, MPI_Comm comm) {
    const Packing& p = placed.packing;
    std::array<double, 2> counts{0.0, 0.0};
    if (p.size() > 0)
        for (const Pair& q : law_pairs(p, law.sides)) {
            if (!judged_here(placed, q.i, q.j)) continue;
            if (skip_rattlers && (p.rattler[q.i] || p.rattler[q.j])) continue;
            counts[0] += 1;
            counts[1] += placed.block[q.i] >= 0 && placed.block[q.j] >= 0 ? 1 : 0;
        }
    MPI_Allreduce(MPI_IN_PLACE, counts.data(), 2, MPI_DOUBLE, MPI_SUM, comm);
    return counts;
}

Packing gather_placed(const PlacedDisks& placed, MPI_Comm comm) {
    const Comm c(comm);
    const Packing& p = placed.packing;
    std::vector<DiskRecord> mine;
    std::vector<Contact> pairs;
    for (std::size_t k = 0; k < p.size(); ++k)
        if (placed.owned[k])
            mine.push_back({p.position[2 * k], p.position[2 * k + 1], p.diameter[k], p.mass[k], placed.global[k],
                            p.fixed[k], p.rattler[k]});
    for (const Contact& q : p.contacts) {
        const auto i = std::uint32_t(q[0]), j = std::uint32_t(q[1]);
        if (judged_here(placed, i, j))
            pairs.push_back({std::min<std::int64_t>(placed.global[i], placed.global[j]),
                             std::max<std::int64_t>(placed.global[i], placed.global[j])});
    }
    const std::vector<DiskRecord> all = all_gather(mine, c);
    std::vector<Contact> network = all_gather(pairs, c);
    Packing whole;
    whole.box = p.box;
    whole.parameters = p.parameters;
    const std::size_t n = placed.layout.n;
    whole.position.resize(2 * n);
    whole.diameter.resize(n);
    whole.mass.resize(n);
    whole.fixed.resize(n);
    whole.rattler.resize(n);
    for (const DiskRecord& d : all) {
        whole.position[2 * d.index] = d.x;
        whole.position[2 * d.index + 1] = d.y;
        whole.diameter[d.index] = d.diameter;
        whole.mass[d.index] = d.mass;
        whole.fixed[d.index] = d.fixed;
        whole.rattler[d.index] = d.rattler;
    }
    std::sort(network.begin(), network.end());
    whole.contacts = std::move(network);
    whole.validate("gathered packing");
    return whole;
}

}  // namespace jamvib::detail
