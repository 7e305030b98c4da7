#include "trajectory.hpp"

#include <optional>
#include <string>

#include "h5md.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"

namespace jamvib::h5md {

namespace {
constexpr const char* kAll = "/particles/all";
constexpr const char* kElements[] = {"position", "velocity"};
}  // namespace

TrajectoryWriter::TrajectoryWriter(h5::File& file_, const Packing& p) : n_(p.size()) {
    const std::string all = kAll;
    const hsize_t n = n_;
    file_.make_group(all + "/box");
    file_.write_attribute(all + "/box", "dimension", std::int64_t(2));
    const std::string b = p.box.periodic ? "periodic" : "none";
    file_.write_attribute(all + "/box", "boundary", std::vector<std::string>{b, b});
    // The box of an NVE run does not change: a time-independent edges dataset.
    file_.write(all + "/box/edges", std::vector<double>{p.box.edges[0], p.box.edges[1]}, {2}, unit::length);
    file_.write(all + "/diameter", p.diameter, {n}, unit::length);
    std::vector<double> mass = p.mass;
    if (mass.size() != n_) mass.assign(n_, 1.0);
    file_.write(all + "/mass", mass, {n}, unit::mass);
    if (p.species.size() == n_) file_.write(all + "/species", p.species, {n});
    const char* value_unit[] = {unit::length, unit::velocity};
    for (int e = 0; e < 2; ++e) {
        const std::string g = all + "/" + kElements[e];
        series_.push_back(file_.create_series(g + "/value", {n, 2}, false, value_unit[e]));
        series_.push_back(file_.create_series(g + "/step", {}, true));
        series_.push_back(file_.create_series(g + "/time", {}, false, unit::time));
    }
}

void TrajectoryWriter::append(const TrajectoryFrame& frame) {
    JAMVIB_ASSERT(frame.position.size() == 2 * n_ && frame.velocity.size() == 2 * n_);
    const std::vector<double>* values[] = {&frame.position, &frame.velocity};
    for (std::size_t e = 0; e < 2; ++e) {
        series_[3 * e].append(*values[e]);
        series_[3 * e + 1].append(std::vector<std::int64_t>{std::int64_t(frame.step)});
        series_[3 * e + 2].append(std::vector<double>{frame.time});
    }
    ++frames_;
}

}  // namespace jamvib::h5md

namespace jamvib {

struct TrajectoryFile::Impl {
    AtomicOutput out;
    h5::File file;
    std::optional<h5md::TrajectoryWriter> writer;
    std::size_t frames = 0;
    Impl(const std::string& path, const Packing& p) : out(path), file(h5md::create_file(out.temporary_path())) {
        writer.emplace(file, p);
    }
};

TrajectoryFile::TrajectoryFile(const std::string& path, const Packing& packing)
    : impl_(std::make_unique<Impl>(path, packing)) {}
TrajectoryFile::~TrajectoryFile() = default;

void TrajectoryFile::append(const TrajectoryFrame& frame) {
    JAMVIB_VERIFY(impl_->writer, "trajectory: " + impl_->out.path() + " was already committed");
    impl_->writer->append(frame);
    ++impl_->frames;
}

std::size_t TrajectoryFile::frames() const noexcept { return impl_->frames; }

void TrajectoryFile::commit() {
    JAMVIB_VERIFY(impl_->writer, "trajectory: " + impl_->out.path() + " was already committed");
    impl_->writer.reset();  // its datasets are closed before the file
    impl_->file.close();
    impl_->out.commit();
}

}  // namespace jamvib
