#pragma once
// Internal: PETSc options for the scope of one call (SpectrumRequest::solver_options), set in
// PETSc's global options database, which every *SetFromOptions reads, and restored after.
#include <mpi.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace jamvib::petsc {

/// An option and its value (none for a flag such as -eps_view).
using OptionPair = std::pair<std::string, std::optional<std::string>>;

/// Splits command-line style words ("-key value -flag ...") into options: a word is a value
/// unless it starts with '-' and a letter (so "-1e-3" is a value). Throws Error(input) naming
/// \p what and the word for a word that is neither an option nor the value of one.
std::vector<OptionPair> parse_options(const std::vector<std::string>& words, const std::string& what);

/// Sets \p options in PETSc's global database for its lifetime; the destructor restores what
/// each name held before (its value, or its absence). Not copyable or movable; PETSc must
/// stay initialized for its lifetime.
class ScopedOptions {
public:
    ScopedOptions(std::vector<OptionPair> options, std::string what);
    ~ScopedOptions();
    ScopedOptions(const ScopedOptions&) = delete;
    ScopedOptions& operator=(const ScopedOptions&) = delete;

    /// Throws Error(input) naming the options that no PETSc/SLEPc object read while they were
    /// set, on any rank of \p comm (collective over \p comm).
    void verify_used(MPI_Comm comm) const;

private:
    std::vector<OptionPair> options_;
    std::vector<std::optional<OptionPair>> previous_;  ///< [i]: what options_[i]'s name held
    std::string what_;
};

}  // namespace jamvib::petsc
