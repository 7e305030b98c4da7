#pragma once
// Internal: streams an MD trajectory into an open H5MD file (data/README.md, "Trajectories").
#include <cstddef>
#include <cstdint>
#include <vector>

#include "h5file.hpp"
#include "jamvib/md.hpp"
#include "jamvib/packing.hpp"

namespace jamvib::h5md {

/// Writes /particles/all of an H5MD 1.1 file for one run: the time-independent box
/// (dimension, boundary, edges), diameter, mass and species, and the time-dependent
/// position and velocity elements ({value [frames, N, 2], step, time}), one frame per
/// append(), each written as it comes (growing, chunked, compressed datasets), so memory
/// stays O(N) whatever the number of frames. Positions are unwrapped (TrajectoryFrame).
class TrajectoryWriter {
public:
    /// \p file must outlive the writer; \p packing gives the particles and the box.
    TrajectoryWriter(h5::File& file, const Packing& packing);
    /// Appends one frame (position, velocity, step, time).
    void append(const TrajectoryFrame& frame);
    /// Frames written so far.
    [[nodiscard]] std::size_t frames() const noexcept { return frames_; }

private:
    std::size_t n_;
    /// value, step and time of position, then of velocity.
    std::vector<h5::Series> series_;
    std::size_t frames_ = 0;
};

}  // namespace jamvib::h5md
