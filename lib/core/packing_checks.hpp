#pragma once
// Internal: the per-disk part of Packing::validate, for parts of a packing (slabs) whose
// disk 0 is disk `first` of the whole.
#include <cmath>
#include <cstddef>
#include <string>
#include <vector>

#include "jamvib/packing.hpp"

namespace jamvib::detail {

/// Diameters and masses positive and finite, positions finite (Packing::validate's checks of
/// each disk, after its sizes); messages name disk first + i and \p source.
void check_disk_values(const Packing& p, const std::string& source, std::size_t first);

/// Each pair's indices in [0, n) and distinct (Packing::validate's check of the network);
/// messages name \p source.
void check_contact_indices(const std::vector<Contact>& contacts, std::size_t n, const std::string& source);

/// A compensated (Neumaier) sum: error O(ε) whatever the number of terms, so that a sum over
/// the ranks' parts (added part by part) agrees with one over the whole to a few ulp.
struct CompensatedSum {
    double sum = 0, compensation = 0;
    void add(double x) noexcept {
        const double t = sum + x;
        compensation += std::abs(sum) >= std::abs(x) ? (sum - t) + x : (x - t) + sum;
        sum = t;
    }
    [[nodiscard]] double value() const noexcept { return sum + compensation; }
};

/// The first of the items of rank \p rank when \p n items are split evenly over \p ranks
/// ranks in order (the first n mod ranks ranks take one more).
constexpr std::size_t even_split_first(std::size_t n, std::size_t rank, std::size_t ranks) noexcept {
    return rank * (n / ranks) + (rank < n % ranks ? rank : n % ranks);
}

/// The rank whose items hold item \p item (< n) of that split: even_split_first's inverse.
constexpr std::size_t even_split_rank(std::size_t item, std::size_t n, std::size_t ranks) noexcept {
    const std::size_t base = n / ranks, extra = n % ranks;
    return item < extra * (base + 1) ? item / (base + 1) : extra + (item - extra * (base + 1)) / base;
}

}  // namespace jamvib::detail
