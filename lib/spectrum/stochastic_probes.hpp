#pragma once
// Internal: what the two stochastic estimators of D(ω) (kpm.cpp, slq.cpp) share: the checked
// options, the distributed K with its translations, and the Rademacher probes keyed by
// (seed, probe, disk, component), so that both see the same probes on any number of ranks.
#include <cstddef>
#include <string>
#include <vector>

#include "hessian/hessian_petsc.hpp"
#include "jamvib/kpm.hpp"

namespace jamvib::detail {

/// K of one packing and the subspace the estimators work in.
struct StochasticOperator {
    DistributedHessian hessian;
    std::vector<petsc::VecHandle> translations;  ///< orthonormal, projected out of every probe
    std::size_t dimension = 0;                   ///< D' = 2·kept disks − translations
};

/// Checks \p options (input errors naming \p who and the value) and assembles K on the ranks
/// the options ask for. Collective when options.distributed.
StochasticOperator stochastic_operator(const Packing& packing, const PairLaw& law, const KpmOptions& options,
                                       const char* who);

/// The same from a packing held in parts (place_slab; \p source names it in messages), K on
/// every rank of the Session (collective).
StochasticOperator stochastic_operator(const PackingSlab& slab, const PairLaw& law, const KpmOptions& options,
                                       const char* who, const std::string& source);

/// kpm_moments and slq_quadrature on an operator already made (seconds left 0).
KpmMoments kpm_moments(const StochasticOperator& op, const KpmOptions& options);
KpmMoments slq_quadrature(const StochasticOperator& op, const KpmOptions& options);

/// Fills \p v with probe \p probe (±1 per row) and projects the translations out.
void fill_probe(Vec v, const StochasticOperator& op, std::uint64_t seed, std::size_t probe);

/// v ← v − Σ_t (tᵀv) t over the translations.
void project_translations(Vec v, const StochasticOperator& op);

/// xᵀy over every rank of the vectors' communicator.
double dot(Vec x, Vec y);

}  // namespace jamvib::detail
