#pragma once
// A packing split over the MPI ranks for the tests of the routes that take a PackingSlab.
#include <cstddef>
#include <cstdint>

#include "jamvib/packing.hpp"
#include "jamvib/packing_slab.hpp"
#include "jamvib/parallel.hpp"

namespace testing_slabs {

/// Rank r's part of \p p when every rank takes the disks i with i mod P = r and the network
/// pairs k with k mod P = r + 1 mod P: a split unlike the spatial one, so that nearly every
/// disk and pair moves.
inline jamvib::PackingSlab scrambled_slab(const jamvib::Packing& p, bool contacts, bool rattlers) {
    const auto P = std::size_t(jamvib::world_size()), r = std::size_t(jamvib::world_rank());
    jamvib::PackingSlab s;
    s.box = p.box;
    s.parameters = p.parameters;
    s.total = p.size();
    for (std::size_t i = r; i < p.size(); i += P) {
        s.index.push_back(std::uint32_t(i));
        s.position.insert(s.position.end(), {p.position[2 * i], p.position[2 * i + 1]});
        s.diameter.push_back(p.diameter[i]);
        s.mass.push_back(p.mass[i]);
        s.fixed.push_back(p.fixed[i]);
        s.rattler.push_back(rattlers ? p.rattler[i] : 0);
    }
    if (contacts)
        for (std::size_t k = (r + 1) % P; k < p.contacts.size(); k += P) s.contacts.push_back(p.contacts[k]);
    s.contacts_given = contacts;
    s.rattlers_given = rattlers;
    return s;
}

}  // namespace testing_slabs
