#include "jamvib/law.hpp"

#include <cmath>

#include "jamvib/error.hpp"

namespace jamvib {

std::string to_string(Sides sides) { return sides == Sides::single ? "single" : "double"; }

Sides parse_sides(const std::string& text, const std::string& what) {
    if (text == "single") return Sides::single;
    if (text == "double") return Sides::double_sided;
    input_error(what + ": expected 'single' or 'double', got '" + text + "'");
}

void PairLaw::validate() const {
    JAMVIB_VERIFY(std::isfinite(alpha) && alpha > 0.0,
                  "pair law: alpha must be a positive finite number, got " + format_number(alpha));
    JAMVIB_VERIFY(std::isfinite(epsilon) && epsilon > 0.0,
                  "pair law: epsilon must be a positive finite number, got " + format_number(epsilon));
}

}  // namespace jamvib
