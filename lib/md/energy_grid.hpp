#pragma once
// Internal: one MD run per energy of a grid, dealt over the ranks, for the linear-response
// checks (validate_linear_response, validate_dos).
#include <cstddef>
#include <exception>
#include <functional>
#include <vector>

#include "jamvib/md.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib::detail {

/// The figures of the grid's runs: summed wall seconds, and rank 0's step count, timestep,
/// speed and VACF resolution, which stand for all (every energy runs the same length).
struct EnergyGridFigures {
    double seconds = 0, ns_per_particle_step = 0, timestep = 0, vacf_resolution = 0;
    std::size_t steps = 0;
};

/// Calls \p run_row(m, row) for every energy m < \p count, which runs it and fills its \p fields
/// doubles at row, returning the run. With \p distribute the energies are dealt round robin
/// over MPI_COMM_WORLD and the rows summed over the ranks (collective; a failure on any rank
/// throws on all); else every energy runs here and a failure is rethrown. Returns the
/// count × fields table, on every rank.
template <typename RunRow>
std::vector<double> run_energy_grid(std::size_t count, std::size_t fields, bool distribute,
                                    const std::function<void(std::size_t, std::size_t)>& progress,
                                    EnergyGridFigures& figures, RunRow run_row) {
    const int rank = distribute ? world_rank() : 0;
    const int size = distribute ? world_size() : 1;
    std::vector<double> table(count * fields, 0.0);
    EnergyGridFigures f;
    std::exception_ptr failure;
    for (std::size_t m = 0; m < count && !failure; ++m) {
        if (int(m % std::size_t(size)) != rank) continue;
        try {
            const MdResult r = run_row(m, table.data() + m * fields);
            f.seconds += r.seconds;
            f.ns_per_particle_step = r.ns_per_particle_step;
            f.steps = r.steps;
            f.timestep = r.timestep;
            f.vacf_resolution = r.vacf_resolution;
        } catch (...) {
            failure = std::current_exception();
        }
        if (progress) progress(m + 1, count);
    }
    if (distribute) {
        throw_if_any_rank_failed(failure);
        allreduce_sum(table);
        f.seconds = allreduce_sum(f.seconds);
        if (rank != 0) f.steps = 0, f.timestep = 0, f.ns_per_particle_step = 0, f.vacf_resolution = 0;
        f.steps = std::size_t(allreduce_sum(double(f.steps)));
        f.timestep = allreduce_sum(f.timestep);
        f.ns_per_particle_step = allreduce_sum(f.ns_per_particle_step);
        f.vacf_resolution = allreduce_sum(f.vacf_resolution);
    } else if (failure) {
        std::rethrow_exception(failure);
    }
    figures = f;
    return table;
}

/// The index of the first row (in grid order) that does not hold under \p tolerances, or the
/// row count if every one holds (a result's `breakdown`).
template <typename Rows, typename Tolerances>
std::size_t first_failing_row(const Rows& rows, const Tolerances& tolerances) {
    for (std::size_t m = 0; m < rows.size(); ++m)
        if (!rows[m].holds(tolerances)) return m;
    return rows.size();
}

}  // namespace jamvib::detail
