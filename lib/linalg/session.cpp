#include <mpi.h>
#include <slepcsys.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <thread>

#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib {

namespace {
bool we_initialized = false;
int sessions = 0;
// A private duplicate of MPI_COMM_WORLD for agree_on_outcome: its collectives can never be
// matched with a collective another rank is blocked in on MPI_COMM_WORLD.
MPI_Comm outcome_comm = MPI_COMM_NULL;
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
    MPI_Comm_dup(MPI_COMM_WORLD, &outcome_comm);
    for (std::size_t k = 0; k < options.size(); ++k) {
        const std::string& key = options[k];
        const bool has_value = k + 1 < options.size()
                               && !(options[k + 1].size() > 1 && options[k + 1][0] == '-'
                                    && std::isalpha(static_cast<unsigned char>(options[k + 1][1])));
        if (PetscOptionsSetValue(nullptr, key.c_str(), has_value ? options[k + 1].c_str() : nullptr) != 0)
            input_error("PETSc option " + key + " could not be set");
        if (has_value) ++k;
    }
}

Session::~Session() {
    if (--sessions > 0 || !we_initialized) return;
    if (outcome_comm != MPI_COMM_NULL) MPI_Comm_free(&outcome_comm);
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

void throw_if_any_rank_failed(const std::exception_ptr& failure) {
    if (world_size() <= 1) {
        if (failure) std::rethrow_exception(failure);
        return;
    }
    int kind = int(ErrorKind::external);
    std::string message;
    if (failure) {
        try {
            std::rethrow_exception(failure);
        } catch (const Error& e) {
            kind = int(e.kind());
            message = e.what();
        } catch (const std::bad_alloc&) {
            message = "out of memory";
        } catch (const std::exception& e) {
            message = e.what();
        } catch (...) {
            message = "unknown failure";
        }
    }
    const int size = world_size();
    int first = failure ? world_rank() : size;
    MPI_Allreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
    if (first >= size) return;
    int header[2] = {kind, int(message.size())};
    MPI_Bcast(header, 2, MPI_INT, first, MPI_COMM_WORLD);
    message.resize(std::size_t(header[1]));
    if (header[1] > 0) MPI_Bcast(message.data(), header[1], MPI_CHAR, first, MPI_COMM_WORLD);
    throw Error(ErrorKind(header[0]), message);
}

Outcome agree_on_outcome(int status, const std::string& message, double timeout_seconds) {
    Outcome out{true, status != 0, status, message, status != 0 ? world_rank() : -1};
    if (world_size() <= 1 || outcome_comm == MPI_COMM_NULL) return out;
    const int rank = world_rank(), size = world_size();
    // 1. The lowest failing rank (size: none). A rank that succeeded waits as long as the
    // slowest rank works; a failed rank waits only timeout_seconds, since the others may be
    // blocked in a collective that waits for it.
    int first = status != 0 ? rank : size;
    MPI_Request request = MPI_REQUEST_NULL;
    MPI_Iallreduce(MPI_IN_PLACE, &first, 1, MPI_INT, MPI_MIN, outcome_comm, &request);
    // Polled with short sleeps rather than MPI_Wait, which spins: ranks with nothing to do
    // (vibrate and pack run on rank 0) idle here for the whole command.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_seconds);
    for (int done = 0;;) {
        MPI_Test(&request, &done, MPI_STATUS_IGNORE);
        if (done) break;
        if (status != 0 && std::chrono::steady_clock::now() > deadline) {
            out.agreed = false;
            return out;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    if (first >= size) return out;
    // 2. Every rank is here: the first failing rank's status and message go to all.
    int header[2] = {status, int(message.size())};
    MPI_Bcast(header, 2, MPI_INT, first, outcome_comm);
    std::string text = message;
    text.resize(std::size_t(header[1]));
    if (header[1] > 0) MPI_Bcast(text.data(), header[1], MPI_CHAR, first, outcome_comm);
    return Outcome{true, true, header[0], text, first};
}

void abort_all_ranks(int status) {
    if (world_size() > 1) MPI_Abort(MPI_COMM_WORLD, status);
    std::_Exit(status);
}

std::vector<std::string> unused_petsc_options() {
    std::vector<std::string> out;
    if (!Session::active()) return out;
    PetscInt n = 0;
    char** names = nullptr;
    char** values = nullptr;
    if (PetscOptionsLeftGet(nullptr, &n, &names, &values) != 0) return out;
    for (PetscInt k = 0; k < n; ++k) out.push_back(std::string("-") + names[k]);
    PetscOptionsLeftRestore(nullptr, &n, &names, &values);
    return out;
}

std::vector<std::string> petsc_options_unused_on_every_rank() {
    std::vector<std::string> mine = unused_petsc_options();
    if (world_size() <= 1 || !Session::active()) return mine;
    // Rank 0's unused options, as NUL-separated names, to every rank.
    std::string names;
    if (world_rank() == 0)
        for (const std::string& o : mine) names += o + '\0';
    long long length = static_cast<long long>(names.size());
    MPI_Bcast(&length, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
    names.resize(std::size_t(length));
    if (length > 0) MPI_Bcast(names.data(), int(length), MPI_CHAR, 0, MPI_COMM_WORLD);
    std::vector<std::string> candidates;
    for (std::size_t start = 0; start < names.size();) {
        const std::size_t end = names.find('\0', start);
        candidates.push_back(names.substr(start, end - start));
        start = end + 1;
    }
    if (candidates.empty()) return {};
    // An option is used if any rank read it (not in that rank's own unused list).
    std::vector<int> used(candidates.size(), 0);
    for (std::size_t k = 0; k < candidates.size(); ++k)
        used[k] = std::find(mine.begin(), mine.end(), candidates[k]) == mine.end() ? 1 : 0;
    MPI_Allreduce(MPI_IN_PLACE, used.data(), int(used.size()), MPI_INT, MPI_MAX, MPI_COMM_WORLD);
    std::vector<std::string> out;
    for (std::size_t k = 0; k < candidates.size(); ++k)
        if (!used[k]) out.push_back(candidates[k]);
    return out;
}

}  // namespace jamvib
