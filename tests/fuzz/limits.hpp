#pragma once
// Resource bounds shared by the deterministic fuzz drivers: an address-space cap, so that an
// unbounded allocation fails as std::bad_alloc instead of exhausting the machine, and a
// per-input alarm, whose default action kills a hung input (ctest reports the signal).
#include <sys/resource.h>

namespace jamvib::fuzz {

/// Caps the address space at what is in use now plus \p extra bytes; exits with status 1 if
/// the cap cannot be set. Under AddressSanitizer (terabytes of shadow reserved, allocations
/// checked by ASan itself) it does nothing.
void cap_address_space(rlim_t extra);

/// Arms (or, with 0, disarms) the alarm for the next input.
void arm_alarm(unsigned seconds);

}  // namespace jamvib::fuzz
