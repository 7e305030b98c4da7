#include "jamvib/analysis.hpp"

#include <algorithm>
#include <cmath>

#include "jamvib/forces.hpp"
#include "jamvib/neighbors.hpp"

namespace jamvib {

std::vector<Contact> find_contacts(const Packing& packing) {
    std::vector<Contact> contacts;
    for (const Pair& p : find_pairs(packing, packing.position.data(), 0.0))
        contacts.push_back({std::int64_t(p.i), std::int64_t(p.j)});
    std::sort(contacts.begin(), contacts.end());
    return contacts;
}

std::vector<std::int8_t> find_rattlers(const Packing& packing, const std::vector<Contact>& contacts) {
    const std::size_t n = packing.size();
    std::vector<std::int8_t> rattler(n, 0);
    std::vector<int> degree(n, 0);
    std::vector<std::vector<std::uint32_t>> adjacent(n);
    for (const Contact& c : contacts) {
        ++degree[c[0]];
        ++degree[c[1]];
        adjacent[c[0]].push_back(std::uint32_t(c[1]));
        adjacent[c[1]].push_back(std::uint32_t(c[0]));
    }
    std::vector<std::uint32_t> stack;
    for (std::size_t i = 0; i < n; ++i)
        if (!packing.is_fixed(i) && degree[i] < 3) {
            rattler[i] = 1;
            stack.push_back(std::uint32_t(i));
        }
    // Removing a rattler removes its contacts, which can make neighbours rattlers in turn.
    while (!stack.empty()) {
        const std::uint32_t i = stack.back();
        stack.pop_back();
        for (std::uint32_t j : adjacent[i]) {
            if (rattler[j]) continue;
            if (--degree[j] < 3 && !packing.is_fixed(j)) {
                rattler[j] = 1;
                stack.push_back(j);
            }
        }
    }
    return rattler;
}

void refresh_network(Packing& packing) {
    packing.contacts = find_contacts(packing);
    packing.rattler = find_rattlers(packing, packing.contacts);
}

std::vector<double> contact_force_magnitudes(const Packing& packing, const PairLaw& law) {
    std::vector<double> out;
    const double lx = packing.box.edges[0], ly = packing.box.edges[1];
    // Pairs with their periodic image, so that tiny boxes with two overlapping images count both.
    for (const Pair& p : find_pairs(packing, packing.position.data(), 0.0)) {
        if (packing.is_rattler(p.i) || packing.is_rattler(p.j)) continue;
        const double dx = packing.position[2 * p.i] - packing.position[2 * p.j] + p.sx * lx;
        const double dy = packing.position[2 * p.i + 1] - packing.position[2 * p.j + 1] + p.sy * ly;
        out.push_back(std::abs(evaluate_pair(law, std::sqrt(dx * dx + dy * dy), packing.sigma(p.i, p.j)).force));
    }
    return out;
}

PackingSummary summarize(const Packing& packing, const PairLaw& law) {
    PackingSummary s;
    const std::size_t n = packing.size();
    s.n = n;
    s.phi = packing.packing_fraction();
    s.phi_j = packing.parameters.phi_j;
    s.delta_phi = packing.parameters.delta_phi;
    s.alpha = law.alpha;
    for (std::size_t i = 0; i < n; ++i) s.n_rattlers += packing.is_rattler(i) ? 1 : 0;
    s.n_nonrattlers = packing.mobile_nonrattler_count();
    bool any_fixed = false;
    for (std::size_t i = 0; i < n; ++i) any_fixed = any_fixed || packing.is_fixed(i);
    // Periodic 2D: 2N' degrees of freedom minus the 2 translations, plus 1 for the
    // pressure (the box) => N_c = 2N' − 1. With fixed walls no translations are free.
    if (s.n_nonrattlers > 0)
        s.isostatic_contacts = (packing.box.periodic && !any_fixed) ? 2 * s.n_nonrattlers - 1 : 2 * s.n_nonrattlers;
    for (const Contact& c : packing.contacts)
        if (!packing.is_rattler(c[0]) && !packing.is_rattler(c[1])) ++s.n_contacts;

    const auto magnitudes = contact_force_magnitudes(packing, law);
    double sum = 0.0;
    for (double f : magnitudes) sum += f;
    s.mean_contact_force = magnitudes.empty() ? 0.0 : sum / double(magnitudes.size());

    ForceField field(packing, law);
    std::vector<double> force(2 * n);
    const ForceEvaluation ev = field.compute(packing.position.data(), force.data());
    s.energy = ev.energy;
    s.pressure = packing.box.periodic ? ev.virial / (2.0 * packing.box.area()) : 0.0;
    for (std::size_t i = 0; i < n; ++i) {
        if (packing.is_rattler(i) || packing.is_fixed(i)) continue;
        s.max_force = std::max(s.max_force, std::hypot(force[2 * i], force[2 * i + 1]));
    }
    s.max_force_residual = s.mean_contact_force > 0 ? s.max_force / s.mean_contact_force : 0.0;
    return s;
}

}  // namespace jamvib
