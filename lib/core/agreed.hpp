#pragma once
// Internal: a step that every rank of MPI_COMM_WORLD runs up to the next collective, its
// failure on any rank thrown on all (the lowest failing rank's), so that no rank goes on to
// that collective alone.
#include <exception>

#include "jamvib/parallel.hpp"

namespace jamvib::detail {

template <typename Step>
void agreed_over_ranks(Step step) {
    std::exception_ptr failure;
    try {
        step();
    } catch (...) {
        failure = std::current_exception();
    }
    throw_if_any_rank_failed(failure);
}

}  // namespace jamvib::detail
