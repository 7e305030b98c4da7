// The public entry points of the jamming module. make_jammed_packing owns the choice of route
// (jamming.hpp describes them; lib/jamming/protocol.hpp lists the file of each).
#include "jamvib/jamming.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iterator>
#include <limits>

#include "jamming/protocol.hpp"
#include "jamvib/error.hpp"

namespace jamvib {

Packing make_jammed_packing(const JammingOptions& o, JammingReport* report) {
    const auto start = std::chrono::steady_clock::now();
    JAMVIB_VERIFY(std::isfinite(o.delta_phi) && o.delta_phi >= 1e-10 && o.delta_phi <= 0.2,
                  "pack: --delta-phi must be in [1e-10, 0.2], got " + format_number(o.delta_phi));
    const PairLaw law = detail::validated_law(o);
    JammingReport rep;
    detail::Protocol protocol{o, law, rep};

    double phi_lo = 0.0;
    Packing jammed;
    const bool aimed = o.n >= o.aimed_start_n && o.n >= o.large_n && protocol.aimed_start(jammed);
    if (!aimed) jammed = protocol.first_jammed(phi_lo);
    double phi_j = 0, measured = 0;
    if (o.n >= o.large_n) protocol.tangent_route(jammed, phi_j, measured);
    else protocol.continuation_route(jammed, phi_lo, phi_j, measured);
    protocol.finish(jammed, phi_j, measured, start, report);
    return jammed;
}

Packing quenched_packing(const JammingOptions& o, double phi, const MinimizeOptions& mo) {
    JAMVIB_VERIFY(o.n >= 2, "quench: N must be at least 2, got " + std::to_string(o.n));
    JAMVIB_VERIFY(std::isfinite(phi) && phi > 0.0 && phi < 1.0,
                  "quench: phi must be in (0, 1), got " + format_number(phi));
    Packing p = detail::random_packing(o, phi);
    minimize(p, PairLaw{o.alpha, Sides::single, 1.0}, mo);
    return p;
}

namespace {
// The contacts between non-rattlers, each as (low, high), sorted.
std::vector<Contact> core_contacts(const Packing& p) {
    std::vector<Contact> c;
    for (const Contact& k : p.contacts)
        if (!p.rattler[k[0]] && !p.rattler[k[1]]) c.push_back({std::min(k[0], k[1]), std::max(k[0], k[1])});
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
    return c;
}
}  // namespace

bool same_network(const Packing& a, const Packing& b) {
    if (a.size() != b.size() || a.rattler != b.rattler) return false;
    return core_contacts(a) == core_contacts(b);
}

double network_difference(const Packing& a, const Packing& b) {
    JAMVIB_VERIFY(a.size() == b.size(), "network_difference: the packings have " + std::to_string(a.size()) + " and "
                                            + std::to_string(b.size()) + " disks");
    const std::vector<Contact> ca = core_contacts(a), cb = core_contacts(b);
    std::vector<Contact> both;
    std::set_intersection(ca.begin(), ca.end(), cb.begin(), cb.end(), std::back_inserter(both));
    const std::size_t union_size = ca.size() + cb.size() - both.size();
    return union_size == 0 ? 0.0 : double(union_size - both.size()) / double(union_size);
}

Packing reminimize_with_law(const Packing& packing, const PairLaw& law, bool* network_identical,
                            const MinimizeOptions& options) {
    Packing out = packing;
    out.validate("reminimize");
    out.position_low.clear();
    minimize(out, law, options);
    out.parameters.alpha = law.alpha;
    if (network_identical) *network_identical = same_network(packing, out);
    return out;
}

}  // namespace jamvib
