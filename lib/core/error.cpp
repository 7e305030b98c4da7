#include "jamvib/error.hpp"

namespace jamvib {
void input_error(const std::string& message) { throw Error(ErrorKind::input, message); }
void numerical_error(const std::string& message) { throw Error(ErrorKind::numerical, message); }
}  // namespace jamvib
