// CollectiveOutput: one AtomicOutput temporary, made by rank 0, that every rank writes.
#include <mpi.h>

#include <exception>

#include "io/temporaries.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib {

CollectiveOutput::CollectiveOutput(const std::string& path) : path_(path) {
    std::exception_ptr failure;
    if (world_rank() == 0) {
        try {
            owner_ = std::make_unique<AtomicOutput>(path_);
            temporary_ = owner_->temporary_path();
        } catch (...) {
            failure = std::current_exception();
        }
    }
    throw_if_any_rank_failed(failure);  // rank 0's message on every rank
    if (world_size() <= 1) return;
    long long length = static_cast<long long>(temporary_.size());
    MPI_Bcast(&length, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    temporary_.resize(std::size_t(length));
    MPI_Bcast(temporary_.data(), int(length), MPI_CHAR, 0, MPI_COMM_WORLD);
    // Any rank a signal reaches removes it (rank 0's AtomicOutput registered it there).
    if (world_rank() != 0) detail::register_temporary(temporary_, path_);
}

CollectiveOutput::~CollectiveOutput() {
    if (!committed_ && world_rank() != 0) detail::unregister_temporary(temporary_);
    // owner_ (rank 0) removes the temporary unless committed.
}

void CollectiveOutput::commit() {
    barrier();  // every rank has closed the file
    std::exception_ptr failure;
    if (owner_) {
        try {
            owner_->commit();
        } catch (...) {
            failure = std::current_exception();
        }
    }
    throw_if_any_rank_failed(failure);
    committed_ = true;
    if (world_rank() != 0) detail::unregister_temporary(temporary_);
}

}  // namespace jamvib
