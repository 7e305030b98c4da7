#include "minimize/rounding_search.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <utility>
#include <vector>

#include "jamvib/neighbors.hpp"

namespace jamvib::detail {

namespace {

// The net forces of a packing on its fixed contact list, with the per-pair forces kept so
// that a move of one disk updates only that disk's pairs.
class FloorForces {
public:
    FloorForces(Packing& p, const PairLaw& law) : p_(p), law_(law), pairs_(law_pairs(p, law.sides)) {
        const std::size_t n = p.size();
        incident_.resize(n);
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            incident_[pairs_[k].i].push_back(k);
            incident_[pairs_[k].j].push_back(k);
        }
        pair_force_.resize(2 * pairs_.size());
        net_.assign(2 * n, 0.0);
        for (std::size_t k = 0; k < pairs_.size(); ++k) {
            pair_at(k, pair_force_[2 * k], pair_force_[2 * k + 1]);
            add_pair(k, 1.0);
        }
    }

    [[nodiscard]] bool counted(std::size_t i) const { return p_.is_mobile_nonrattler(i); }
    [[nodiscard]] double net(std::size_t i) const { return std::hypot(net_[2 * i], net_[2 * i + 1]); }
    [[nodiscard]] const std::vector<std::size_t>& incident(std::size_t i) const { return incident_[i]; }
    [[nodiscard]] std::size_t other(std::size_t k, std::size_t i) const {
        return pairs_[k].i == i ? pairs_[k].j : pairs_[k].i;
    }

    /// Moves disk d to (x, y), updating its pairs and the net forces.
    void move(std::size_t d, double x, double y) {
        p_.position[2 * d] = x;
        p_.position[2 * d + 1] = y;
        for (std::size_t k : incident_[d]) {
            add_pair(k, -1.0);
            pair_at(k, pair_force_[2 * k], pair_force_[2 * k + 1]);
            add_pair(k, 1.0);
        }
    }

    /// The largest net force among d and its contacts (counted disks only) if d stood at (x, y).
    /// Everything is restored bit for bit afterwards (undoing the sums would round).
    [[nodiscard]] double trial(std::size_t d, double x, double y) {
        const double old_x = p_.position[2 * d], old_y = p_.position[2 * d + 1];
        saved_.clear();
        auto save = [&](std::size_t i) {
            saved_.push_back(net_[2 * i]);
            saved_.push_back(net_[2 * i + 1]);
        };
        save(d);
        for (std::size_t k : incident_[d]) {
            save(other(k, d));
            saved_.push_back(pair_force_[2 * k]);
            saved_.push_back(pair_force_[2 * k + 1]);
        }
        move(d, x, y);
        double largest = counted(d) ? net(d) : 0.0;
        for (std::size_t k : incident_[d]) {
            const std::size_t j = other(k, d);
            if (counted(j)) largest = std::max(largest, net(j));
        }
        p_.position[2 * d] = old_x;
        p_.position[2 * d + 1] = old_y;
        std::size_t at = 0;
        auto restore = [&](std::size_t i) {
            net_[2 * i] = saved_[at++];
            net_[2 * i + 1] = saved_[at++];
        };
        restore(d);
        for (std::size_t k : incident_[d]) {
            restore(other(k, d));
            pair_force_[2 * k] = saved_[at++];
            pair_force_[2 * k + 1] = saved_[at++];
        }
        return largest;
    }

private:
    void pair_at(std::size_t k, double& fx, double& fy) const {
        const Pair& q = pairs_[k];
        const double dx = p_.position[2 * q.i] - p_.position[2 * q.j] + q.sx * p_.box.edges[0];
        const double dy = p_.position[2 * q.i + 1] - p_.position[2 * q.j + 1] + q.sy * p_.box.edges[1];
        const double r = std::sqrt(dx * dx + dy * dy);
        const double f = evaluate_pair(law_, r, p_.sigma(q.i, q.j)).force;
        fx = f * dx / r;
        fy = f * dy / r;
    }
    void add_pair(std::size_t k, double sign) {
        const Pair& q = pairs_[k];
        net_[2 * q.i] += sign * pair_force_[2 * k];
        net_[2 * q.i + 1] += sign * pair_force_[2 * k + 1];
        net_[2 * q.j] -= sign * pair_force_[2 * k];
        net_[2 * q.j + 1] -= sign * pair_force_[2 * k + 1];
    }

    Packing& p_;
    PairLaw law_;
    std::vector<Pair> pairs_;
    std::vector<std::vector<std::size_t>> incident_;
    std::vector<double> pair_force_, net_, saved_;
};

}  // namespace

RoundingSearchResult search_rounding(Packing& packing, const PairLaw& law, std::size_t max_moves) {
    RoundingSearchResult out;
    const std::size_t n = packing.size();
    if (n == 0) return out;
    packing.position_low.clear();  // (the search is over double positions)
    FloorForces forces(packing, law);
    // The largest net force by a max-heap with lazy entries: an entry is current while its
    // value is the disk's net force now.
    std::priority_queue<std::pair<double, std::size_t>> heap;
    for (std::size_t i = 0; i < n; ++i)
        if (forces.counted(i)) heap.push({forces.net(i), i});
    auto top = [&]() {
        while (!heap.empty() && heap.top().first != forces.net(heap.top().second)) heap.pop();
        return heap.empty() ? std::pair<double, std::size_t>{0.0, 0} : heap.top();
    };
    out.max_force_before = top().first;
    for (; out.moves < max_moves;) {
        const auto [largest, worst] = top();
        if (!(largest > 0.0)) break;
        // Candidates: the worst disk and its contacts, each moved by one ulp in x, y or both.
        std::vector<std::size_t> movers{worst};
        for (std::size_t k : forces.incident(worst)) movers.push_back(forces.other(k, worst));
        double best = largest;
        std::size_t best_disk = n;
        double best_x = 0, best_y = 0;
        for (std::size_t d : movers) {
            if (packing.is_fixed(d)) continue;
            const double x = packing.position[2 * d], y = packing.position[2 * d + 1];
            const double xs[3] = {std::nextafter(x, -std::numeric_limits<double>::infinity()), x,
                                  std::nextafter(x, std::numeric_limits<double>::infinity())};
            const double ys[3] = {std::nextafter(y, -std::numeric_limits<double>::infinity()), y,
                                  std::nextafter(y, std::numeric_limits<double>::infinity())};
            for (int a = 0; a < 3; ++a)
                for (int b = 0; b < 3; ++b) {
                    if (a == 1 && b == 1) continue;
                    const double value = forces.trial(d, xs[a], ys[b]);
                    if (value < best) {
                        best = value;
                        best_disk = d;
                        best_x = xs[a];
                        best_y = ys[b];
                    }
                }
        }
        if (best_disk == n) break;  // a local optimum of the largest net force
        forces.move(best_disk, best_x, best_y);
        ++out.moves;
        if (forces.counted(best_disk)) heap.push({forces.net(best_disk), best_disk});
        for (std::size_t k : forces.incident(best_disk)) {
            const std::size_t j = forces.other(k, best_disk);
            if (forces.counted(j)) heap.push({forces.net(j), j});
        }
    }
    out.max_force_after = top().first;
    return out;
}

}  // namespace jamvib::detail
