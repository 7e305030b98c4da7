#pragma once
/// \file packing.hpp
/// A disk packing: box, particles, reference contact network and how it was made.
///
/// Units: ε = 1, small-disk diameter = 1, mass = 1 unless set. Positions are stored
/// interleaved, ξ = {x_0, y_0, x_1, y_1, ...}, the ordering of the dynamical matrix.
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "jamvib/law.hpp"

namespace jamvib {

/// A rectangular box with its lower corner at the origin; periodic (the paper's
/// square cell) or open (e.g. the three-disk model with fixed walls of disks).
struct Box {
    std::array<double, 2> edges{1.0, 1.0};
    bool periodic = true;

    [[nodiscard]] double area() const noexcept { return edges[0] * edges[1]; }
    /// Applies the minimum-image convention to a separation (no-op for open boxes).
    void minimum_image(double& dx, double& dy) const noexcept {
        if (!periodic) return;
        dx -= edges[0] * std::nearbyint(dx / edges[0]);
        dy -= edges[1] * std::nearbyint(dy / edges[1]);
    }
};

/// How a packing was made; stored as attributes of /parameters.
struct PackingParameters {
    double alpha = 1.0;                                           ///< exponent of the law it is balanced for
    Sides sides = Sides::single;                                  ///< sidedness it is balanced for
    double phi_j = std::numeric_limits<double>::quiet_NaN();      ///< jamming onset of this packing
    double delta_phi = std::numeric_limits<double>::quiet_NaN();  ///< φ − φ_J
    std::uint64_t seed = 0;                                       ///< seed of the random initial state
    double diameter_ratio = 1.4;                                  ///< large/small diameter
    /// "FORMAT:PATH" when read from another tool's file (extended XYZ, LAMMPS data), else "".
    std::string imported_from;
};

/// A pair of particle indices, 0-based, i < j.
using Contact = std::array<std::int64_t, 2>;

/// A packing of N disks. The struct holds data only; see analysis.hpp for what can be
/// computed from it and io.hpp for files.
struct Packing {
    Box box;
    std::vector<double> position;       ///< [2N] interleaved x, y
    std::vector<double> position_low;   ///< [2N] or empty: low parts of double-double positions
    std::vector<double> diameter;       ///< [N], > 0
    std::vector<double> mass;           ///< [N], > 0
    std::vector<std::int32_t> species;  ///< [N]
    std::vector<std::int8_t> fixed;     ///< [N], 1 = immobile (walls, three-disk model)
    std::vector<std::int8_t> rattler;   ///< [N], 1 = removed as rattler (fewer than 3 contacts, iteratively)
    std::vector<Contact> contacts;      ///< reference contact network (pairs with r < σ_ij)
    PackingParameters parameters;

    [[nodiscard]] std::size_t size() const noexcept { return diameter.size(); }
    /// Fraction of the box area covered by disks, Σ πσ_i²/4 / A.
    [[nodiscard]] double packing_fraction() const noexcept;
    /// Contact distance σ_ij = (σ_i + σ_j)/2.
    [[nodiscard]] double sigma(std::size_t i, std::size_t j) const noexcept {
        return 0.5 * (diameter[i] + diameter[j]);
    }
    /// Minimum-image separation ξ_i − ξ_j.
    void separation(std::size_t i, std::size_t j, double& dx, double& dy) const noexcept {
        dx = position[2 * i] - position[2 * j];
        dy = position[2 * i + 1] - position[2 * j + 1];
        box.minimum_image(dx, dy);
    }
    /// Fills defaults for empty optional arrays (mass 1, species 0, fixed 0, rattler 0)
    /// and checks every array: sizes, finiteness, positive diameters, masses and edges,
    /// contact indices in range. Throws an input error that names \p source.
    void validate(const std::string& source = "packing");
    /// Whether disk i is marked a rattler (false while the rattler array is empty).
    [[nodiscard]] bool is_rattler(std::size_t i) const noexcept { return rattler.size() == size() && rattler[i]; }
    /// Whether disk i is held fixed (false while the fixed array is empty).
    [[nodiscard]] bool is_fixed(std::size_t i) const noexcept { return fixed.size() == size() && fixed[i]; }
    /// Neither a rattler nor fixed: one of the disks whose force balance a packing's residual
    /// and isostatic count are taken over.
    [[nodiscard]] bool is_mobile_nonrattler(std::size_t i) const noexcept { return !is_rattler(i) && !is_fixed(i); }
    /// Number of particles that are neither rattlers nor fixed.
    [[nodiscard]] std::size_t mobile_nonrattler_count() const noexcept;
    /// Number of particles that are not fixed (rattlers included): the N of every energy
    /// per particle E/N, since fixed disks carry no kinetic or vibrational energy.
    [[nodiscard]] std::size_t mobile_count() const noexcept;
    /// Wraps positions into [0, L) for periodic boxes.
    void wrap_positions() noexcept;
    /// Scales the box and positions by \p factor (affine compression for factor < 1).
    void scale(double factor) noexcept;
};

}  // namespace jamvib
