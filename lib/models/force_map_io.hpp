#pragma once
// Internal: writes a three-disk force map into an open HDF5 file (used by
// write_force_map and by the scene runner, which assembles one result file).
#include <string>

#include "io/h5file.hpp"
#include "jamvib/models.hpp"

namespace jamvib {

void write_force_map(h5::File& file, const ForceMap& map, const std::string& group);

}  // namespace jamvib
