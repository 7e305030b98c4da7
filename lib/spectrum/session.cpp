#include <mpi.h>
#include <slepcsys.h>

#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib {

namespace {
bool we_initialized = false;
int sessions = 0;
}  // namespace

Session::Session(const std::vector<std::string>& options) {
    if (sessions++ > 0) return;
    PetscBool already = PETSC_FALSE;
    SlepcInitialized(&already);
    if (already) return;
    int argc = 1;
    static char name[] = "jamvib";
    static char* argv_storage[] = {name, nullptr};
    char** argv = argv_storage;
    // Keep PETSc from trapping signals and printing its own banners: errors are ours.
    PetscOptionsSetValue(nullptr, "-no_signal_handler", nullptr);
    if (SlepcInitialize(&argc, &argv, nullptr, nullptr) != 0)
        throw Error(ErrorKind::external, "cannot initialize PETSc/SLEPc");
    PetscPushErrorHandler(PetscReturnErrorHandler, nullptr);
    we_initialized = true;
    for (std::size_t k = 0; k < options.size(); ++k) {
        const std::string& key = options[k];
        const bool has_value = k + 1 < options.size() && !(options[k + 1].size() > 1 && options[k + 1][0] == '-'
                                                           && std::isalpha(static_cast<unsigned char>(options[k + 1][1])));
        if (PetscOptionsSetValue(nullptr, key.c_str(), has_value ? options[k + 1].c_str() : nullptr) != 0)
            input_error("PETSc option " + key + " could not be set");
        if (has_value) ++k;
    }
}

Session::~Session() {
    if (--sessions > 0 || !we_initialized) return;
    SlepcFinalize();  // also finalizes MPI when PETSc initialized it
    we_initialized = false;
}

bool Session::active() {
    PetscBool init = PETSC_FALSE;
    SlepcInitialized(&init);
    return init == PETSC_TRUE;
}

int Session::rank() const { return world_rank(); }
int Session::size() const { return world_size(); }

int world_rank() {
    int init = 0;
    MPI_Initialized(&init);
    if (!init) return 0;
    int fin = 0;
    MPI_Finalized(&fin);
    if (fin) return 0;
    int r = 0;
    MPI_Comm_rank(MPI_COMM_WORLD, &r);
    return r;
}

int world_size() {
    int init = 0;
    MPI_Initialized(&init);
    if (!init) return 1;
    int fin = 0;
    MPI_Finalized(&fin);
    if (fin) return 1;
    int s = 1;
    MPI_Comm_size(MPI_COMM_WORLD, &s);
    return s;
}

void allreduce_sum(std::vector<double>& values) {
    if (world_size() <= 1 || values.empty()) return;
    MPI_Allreduce(MPI_IN_PLACE, values.data(), int(values.size()), MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
}

double allreduce_sum(double value) {
    if (world_size() <= 1) return value;
    MPI_Allreduce(MPI_IN_PLACE, &value, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    return value;
}

void barrier() {
    if (world_size() <= 1) return;
    MPI_Barrier(MPI_COMM_WORLD);
}

bool allreduce_or(bool flag) {
    if (world_size() <= 1) return flag;
    int v = flag ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT, MPI_LOR, MPI_COMM_WORLD);
    return v != 0;
}

void broadcast(std::vector<double>& data) {
    if (world_size() <= 1) return;
    long long count = static_cast<long long>(data.size());
    MPI_Bcast(&count, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    data.resize(std::size_t(count));
    if (count) MPI_Bcast(data.data(), int(count), MPI_DOUBLE, 0, MPI_COMM_WORLD);
}

}  // namespace jamvib
