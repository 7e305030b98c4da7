#include "jamvib/error.hpp"

#include <cstdio>

namespace jamvib {
void input_error(const std::string& message) { throw Error(ErrorKind::input, message); }
void numerical_error(const std::string& message) { throw Error(ErrorKind::numerical, message); }

std::string format_number(double value) {
    char buffer[32];
    std::snprintf(buffer, sizeof buffer, "%.6g", value);
    return buffer;
}
}  // namespace jamvib
