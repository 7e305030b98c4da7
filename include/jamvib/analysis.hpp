#pragma once
/// \file analysis.hpp
/// What a packing knows: contacts, rattlers, energy, pressure, force balance.
#include <cstddef>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

/// All pairs with r < σ_ij at the packing's positions (O(N) cell list).
std::vector<Contact> find_contacts(const Packing& packing);

/// Iteratively flags disks with fewer than 3 contacts to non-rattlers as rattlers
/// (d + 1 = 3 constraints are needed to fix a disk in 2D). Fixed disks are never rattlers
/// and count as contacts for their neighbours.
std::vector<std::int8_t> find_rattlers(const Packing& packing, const std::vector<Contact>& contacts);

/// Recomputes packing.contacts (r < σ_ij) and packing.rattler from the positions.
void refresh_network(Packing& packing);

/// A summary of a packing under a pair law (the `--json` fields of `jamvib info`).
struct PackingSummary {
    std::size_t n = 0;
    double phi = 0, phi_j = 0, delta_phi = 0, alpha = 1;
    std::size_t n_contacts = 0;  ///< contacts between non-rattlers
    std::size_t n_rattlers = 0;
    std::size_t n_nonrattlers = 0;       ///< N′
    std::size_t isostatic_contacts = 0;  ///< 2N′ − 1 (periodic 2D) or 2N′ (open box with fixed disks)
    double max_force_residual = 0;       ///< max_i |Σ_j F_ij| / ⟨|F_ij|⟩ over mobile non-rattlers
    double max_force = 0;                ///< max_i |Σ_j F_ij| (absolute)
    double mean_contact_force = 0;       ///< ⟨|F_ij|⟩ over contacts
    double energy = 0;                   ///< total V
    double pressure = 0;                 ///< virial pressure W/(2A)
};

/// Computes the summary with the packing's stored contacts and rattlers.
PackingSummary summarize(const Packing& packing, const PairLaw& law);

/// Magnitudes |F_ij| of all pair forces between non-rattlers of the reference network.
std::vector<double> contact_force_magnitudes(const Packing& packing, const PairLaw& law);

}  // namespace jamvib
