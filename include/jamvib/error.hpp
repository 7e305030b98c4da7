#pragma once
/// \file error.hpp
/// The one exception type of jamvib and the checks that raise it.
///
/// User input (files, flags, scene values) is validated always with
/// JAMVIB_VERIFY / jamvib::input_error; internal invariants use JAMVIB_ASSERT,
/// which compiles away in release builds (the MFEM_VERIFY / MFEM_ASSERT split).
#include <stdexcept>
#include <string>

namespace jamvib {

/// What went wrong, so that the CLI can choose an exit status:
/// `input` -> 2 (bad file, value or flag), everything else -> 1.
enum class ErrorKind { input, numerical, external, internal };

/// The exception jamvib throws. The message names the offending file, dataset,
/// flag or value and is meant to be shown to a user as it is.
class Error : public std::runtime_error {
public:
    Error(ErrorKind kind, const std::string& message) : std::runtime_error(message), kind_(kind) {}
    [[nodiscard]] ErrorKind kind() const noexcept { return kind_; }

private:
    ErrorKind kind_;
};

/// Throws an ErrorKind::input error with \p message.
[[noreturn]] void input_error(const std::string& message);
/// Throws an ErrorKind::numerical error with \p message (e.g. a minimizer that did not converge).
[[noreturn]] void numerical_error(const std::string& message);

/// \p value for a message, to 6 significant digits ("3e-07", "1.5", "-inf"): std::to_string
/// prints doubles in fixed point, so the energies, Δφ and tolerances of this field (1e-16,
/// 1e-8) would all read "0.000000".
std::string format_number(double value);

}  // namespace jamvib

/// Always-on check of user input: throws jamvib::Error(ErrorKind::input, msg).
#define JAMVIB_VERIFY(cond, msg)                 \
    do {                                         \
        if (!(cond)) ::jamvib::input_error(msg); \
    } while (0)

#ifndef NDEBUG
/// Debug-only check of an internal invariant.
#define JAMVIB_ASSERT(cond)                                                                                           \
    do {                                                                                                              \
        if (!(cond))                                                                                                  \
            throw ::jamvib::Error(                                                                                    \
                ::jamvib::ErrorKind::internal,                                                                        \
                std::string("internal invariant failed: " #cond " at ") + __FILE__ + ":" + std::to_string(__LINE__)); \
    } while (0)
#else
#define JAMVIB_ASSERT(cond) ((void)0)
#endif
