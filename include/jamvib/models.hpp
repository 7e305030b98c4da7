#pragma once
/// \file models.hpp
/// Small model systems, written as ordinary packings so that every other stage (modes,
/// vibrate, sweep) works on them unchanged.
///
/// The appendix model of the paper (Fig. 5 a): one mobile disk confined by three fixed
/// disks of the same size at bond angles θ₁₂, θ₂₃, θ₃₁ (108°, 115.2°, 136.8°), compressed
/// from the just-touching configuration by growing every diameter to σ′ = (1+Δ)σ and
/// minimized, with single- or double-sided Hertzian springs (paper Eq. A1).
#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "jamvib/law.hpp"
#include "jamvib/minimize.hpp"
#include "jamvib/packing.hpp"

namespace jamvib {

/// Parameters of the three-disk model.
struct ThreeDiskOptions {
    /// Bond angles θ₁₂, θ₂₃, θ₃₁ in degrees between the directions from the mobile disk to
    /// the fixed disks; each in (60°, 180°) (so the fixed disks do not overlap each other
    /// and the mobile disk is confined) and summing to 360°.
    std::array<double, 3> bond_angles_deg{108.0, 115.2, 136.8};
    double compression = 2e-2;  ///< Δ: σ′ = (1+Δ)σ, in (0, 0.1]
    double alpha = 1.5;         ///< law exponent (3/2: Hertz)
    Sides sides = Sides::single;
    double diameter = 1.0;  ///< σ of all four disks before compression

    /// Throws an input error naming the offending option.
    void validate() const;
};

/// Index of the mobile disk in the model's packing (the fixed disks are 1, 2, 3).
inline constexpr std::size_t three_disk_mobile = 0;

/// The model packing: 4 disks in an open box (Box.periodic = false), disks 1..3 fixed,
/// the mobile disk 0 at its minimized position, contacts = the three bonds. For
/// double-sided laws the reference network is the three bonds of the just-touching state.
/// parameters.alpha and parameters.sides record the law; parameters.delta_phi holds Δ.
Packing make_three_disk(const ThreeDiskOptions& options, MinimizeResult* result = nullptr);

/// The pair law the model is balanced for.
PairLaw three_disk_law(const ThreeDiskOptions& options);

/// |Σ_j F_ij| on the mobile disk and its number of contacts over a grid of its positions
/// (the paper's Fig. 5 b,c). Rows are y, columns x: value(iy, ix) at (x[ix], y[iy]).
struct ForceMap {
    std::vector<double> x, y;             ///< grid coordinates (same frame as the packing)
    std::vector<double> force_magnitude;  ///< [ny × nx] |Σ_j F_ij| in ε/σ
    std::vector<std::int8_t> contacts;    ///< [ny × nx] number of j with r_ij < σ_ij
    std::array<double, 2> equilibrium{};  ///< minimized position of the mobile disk
    std::vector<double> fixed_position;   ///< [3 × 2] centres of the fixed disks
    double contact_distance = 0;          ///< σ′ = (1+Δ)σ
};

/// Evaluates the map on an (nx × ny) grid centred on the equilibrium, spanning
/// ±half_width (in σ) in x and y. For double-sided laws every bond of the reference
/// network pulls or pushes at every grid point; for single-sided laws only overlaps push.
ForceMap three_disk_force_map(const Packing& model, const PairLaw& law, std::size_t nx, std::size_t ny,
                              double half_width);

/// Writes a force map to HDF5 under \p group (datasets x, y, force_magnitude, contacts,
/// equilibrium, fixed_position; attribute contact_distance).
void write_force_map(const std::string& path, const ForceMap& map, const std::string& group = "/force_map");

}  // namespace jamvib
