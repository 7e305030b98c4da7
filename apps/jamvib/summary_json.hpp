#pragma once
#include <nlohmann/json.hpp>

#include "jamvib/analysis.hpp"
#include "jamvib/packing.hpp"

namespace jamvib::cli {

/// The JSON summary of a packing shared by `pack` and `info`.
inline nlohmann::json summary_json(const Packing& p, const PackingSummary& s) {
    auto finite_or_null = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
    return {{"n", s.n},
            {"phi", s.phi},
            {"phi_j", finite_or_null(s.phi_j)},
            {"delta_phi", finite_or_null(s.delta_phi)},
            {"alpha", s.alpha},
            {"sides", to_string(p.parameters.sides)},
            {"seed", p.parameters.seed},
            {"n_contacts", s.n_contacts},
            {"n_rattlers", s.n_rattlers},
            {"n_nonrattlers", s.n_nonrattlers},
            {"isostatic_contacts", s.isostatic_contacts},
            {"isostatic", s.n_contacts == s.isostatic_contacts},
            {"max_force_residual", s.max_force_residual},
            {"mean_contact_force", s.mean_contact_force},
            {"energy", s.energy},  // total V
            {"n_mobile", p.mobile_count()},
            {"energy_per_particle", p.mobile_count() ? s.energy / double(p.mobile_count()) : 0.0},  // V per mobile disk
            {"pressure", s.pressure}};
}

}  // namespace jamvib::cli
