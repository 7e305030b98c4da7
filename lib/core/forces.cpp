#include "jamvib/forces.hpp"

#include <algorithm>
#include <cmath>

#include "jamvib/error.hpp"
#include "pair_kernel.hpp"

namespace jamvib {

namespace detail {
std::vector<Pair> network_pairs(const Packing& packing, const double* position) {
    return jamvib::network_pairs(packing, position);
}
}  // namespace detail

ForceField::ForceField(const Packing& packing, PairLaw law, double skin) : packing_(&packing), law_(law), list_(skin) {
    law_.validate();
    if (law_.sides == Sides::double_sided) network_ = detail::network_pairs(packing, packing.position.data());
}
ForceField::~ForceField() = default;
ForceField::ForceField(ForceField&&) noexcept = default;
ForceField& ForceField::operator=(ForceField&&) noexcept = default;

const std::vector<Pair>& ForceField::pairs() const noexcept {
    return law_.sides == Sides::double_sided ? network_ : list_.pairs();
}

ForceEvaluation ForceField::compute(const double* position, double* force) {
    const Packing& p = *packing_;
    std::fill(force, force + 2 * p.size(), 0.0);
    if (law_.sides == Sides::single) list_.update(p, position);
    const auto& pr = pairs();
    return detail::dispatch_forces(law_, pr.data(), pr.size(), position, p.diameter.data(), p.box.edges[0],
                                   p.box.edges[1], force);
}

double ForceField::energy(const double* position) {
    std::vector<double> scratch(2 * packing_->size());
    return compute(position, scratch.data()).energy;
}

}  // namespace jamvib
