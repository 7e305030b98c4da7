#include "linalg/petsc_options.hpp"

#include <petscsys.h>

#include <cctype>

#include "jamvib/error.hpp"
#include "linalg/petsc_handles.hpp"

namespace jamvib::petsc {

namespace {

bool is_option_word(const std::string& w) {
    return w.size() > 1 && w[0] == '-' && std::isalpha(static_cast<unsigned char>(w[1]));
}

}  // namespace

std::vector<OptionPair> parse_options(const std::vector<std::string>& words, const std::string& what) {
    std::vector<OptionPair> out;
    for (std::size_t k = 0; k < words.size(); ++k) {
        if (!is_option_word(words[k])) input_error(what + ": expected a PETSc option (-name), got '" + words[k] + "'");
        if (k + 1 < words.size() && !is_option_word(words[k + 1])) {
            out.emplace_back(words[k], words[k + 1]);
            ++k;
        } else {
            out.emplace_back(words[k], std::nullopt);
        }
    }
    return out;
}

ScopedOptions::ScopedOptions(std::vector<OptionPair> options, std::string what)
    : options_(std::move(options)), what_(std::move(what)) {
    for (const auto& [name, value] : options_) {
        const char* old = nullptr;
        PetscBool set = PETSC_FALSE;
        JAMVIB_PETSC(PetscOptionsFindPair(nullptr, nullptr, name.c_str(), &old, &set));
        previous_.push_back(
            set ? std::optional<OptionPair>(OptionPair(name, old ? std::optional<std::string>(old) : std::nullopt))
                : std::nullopt);
        // Cleared first, so that the entry starts unused whatever the name held before.
        JAMVIB_PETSC(PetscOptionsClearValue(nullptr, name.c_str()));
        if (PetscOptionsSetValue(nullptr, name.c_str(), value ? value->c_str() : nullptr) != 0)
            input_error(what_ + ": PETSc option " + name + " could not be set");
    }
}

ScopedOptions::~ScopedOptions() {
    // Never throws: a failure to restore leaves the scope's value, which is all PETSc can do.
    for (std::size_t i = options_.size(); i-- > 0;) {
        PetscOptionsClearValue(nullptr, options_[i].first.c_str());
        if (const auto& old = previous_[i])
            PetscOptionsSetValue(nullptr, old->first.c_str(), old->second ? old->second->c_str() : nullptr);
    }
}

void ScopedOptions::verify_used(MPI_Comm comm) const {
    std::vector<int> used(options_.size(), 0);
    for (std::size_t i = 0; i < options_.size(); ++i) {
        PetscBool u = PETSC_FALSE;
        // PETSc keeps the names without their leading '-' and compares them so.
        JAMVIB_PETSC(PetscOptionsUsed(nullptr, options_[i].first.c_str() + 1, &u));
        used[i] = u ? 1 : 0;
    }
    if (!used.empty()) MPI_Allreduce(MPI_IN_PLACE, used.data(), int(used.size()), MPI_INT, MPI_MAX, comm);
    std::string unused;
    for (std::size_t i = 0; i < options_.size(); ++i)
        if (!used[i]) unused += (unused.empty() ? "" : ", ") + options_[i].first;
    if (!unused.empty())
        input_error(what_ + ": option " + unused + " was given but not used by this solve (misspelled, or it does "
                    "not apply to the solver route taken)");
}

}  // namespace jamvib::petsc
