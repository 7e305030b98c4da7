// Streaming observers of an MD run: VACF spectrum (FFTW) and displacement covariance (Eigen).
#include "jamvib/observers.hpp"

#include <fftw3.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <utility>

#include "core/thread_policy.hpp"
#include "core/thread_team.hpp"
#include "jamvib/error.hpp"

namespace jamvib {

ObserverSelection ObserverSelection::parse(const std::string& text, const std::string& what) {
    ObserverSelection s;
    if (text == "none" || text.empty()) return s;
    std::stringstream in(text);
    std::string item;
    while (std::getline(in, item, ',')) {
        if (item == "vacf") s.vacf = true;
        else if (item == "covariance") s.covariance = true;
        else if (item == "contacts") s.contacts = true;
        else input_error(what + ": unknown observer '" + item + "' (expected vacf, covariance, contacts or none)");
    }
    return s;
}

std::string ObserverSelection::to_string() const {
    std::string out;
    auto add = [&](bool on, const char* name) {
        if (!on) return;
        if (!out.empty()) out += ",";
        out += name;
    };
    add(vacf, "vacf");
    add(covariance, "covariance");
    add(contacts, "contacts");
    return out.empty() ? "none" : out;
}

namespace {
/// Move-only owner of an FFTW plan and its buffers.
struct FftPlan {
    double* in = nullptr;
    fftw_complex* out = nullptr;
    fftw_plan plan = nullptr;
    FftPlan() = default;
    explicit FftPlan(std::size_t n) {
        in = fftw_alloc_real(n);
        out = fftw_alloc_complex(n / 2 + 1);
        if (!in || !out) {
            release();
            throw Error(ErrorKind::external,
                        "vacf: FFTW could not allocate a transform of length " + std::to_string(n));
        }
        plan = fftw_plan_dft_r2c_1d(int(n), in, out, FFTW_ESTIMATE);
        if (!plan) {
            release();
            throw Error(ErrorKind::external, "vacf: FFTW could not plan a transform of length " + std::to_string(n));
        }
    }
    FftPlan(FftPlan&& o) noexcept
        : in(std::exchange(o.in, nullptr)), out(std::exchange(o.out, nullptr)), plan(std::exchange(o.plan, nullptr)) {}
    FftPlan& operator=(FftPlan&& o) noexcept {
        if (this != &o) {
            release();
            in = std::exchange(o.in, nullptr);
            out = std::exchange(o.out, nullptr);
            plan = std::exchange(o.plan, nullptr);
        }
        return *this;
    }
    FftPlan(const FftPlan&) = delete;
    FftPlan& operator=(const FftPlan&) = delete;
    ~FftPlan() { release(); }
    void release() noexcept {
        if (plan) fftw_destroy_plan(plan);
        if (in) fftw_free(in);
        if (out) fftw_free(out);
        plan = nullptr;
        in = nullptr;
        out = nullptr;
    }
};
}  // namespace

namespace {
/// Components from which a segment's transforms run on more than one thread: a hand-off costs
/// ~1 µs, one transform of 2L ≥ 16 points already ~0.1 µs and L is hundreds in practice.
constexpr std::size_t vacf_threaded_from = 256;
}  // namespace

struct VacfAccumulator::Impl {
    std::size_t dofs, length, filled = 0, segments = 0;
    double interval;
    std::vector<double> buffer;  // [dofs][length]
    std::vector<double> window;  // Hann, [length]
    std::vector<double> power;   // [length + 1]
    FftPlan fft;
    // Part t of the team transforms the components team->range(dofs, t): part 0 with fft
    // into power, part t ≥ 1 with the buffers of part_fft[t − 1] (one plan, executed on
    // other arrays: fftw_execute_dft_r2c is thread-safe) into part_power[t − 1], added to
    // power in part order, so the spectrum is reproducible for a given team size.
    std::optional<detail::ThreadTeam> team;
    std::vector<FftPlan> part_fft;
    std::vector<std::vector<double>> part_power;

    // The windowed, zero-padded transforms of the components [b, e) added to \p sum.
    void transform(std::size_t b, std::size_t e, double* in, fftw_complex* out, double* sum) const noexcept {
        const std::size_t n2 = 2 * length;
        for (std::size_t d = b; d < e; ++d) {
            const double* row = buffer.data() + d * length;
            for (std::size_t t = 0; t < length; ++t) in[t] = row[t] * window[t];
            std::fill(in + length, in + n2, 0.0);
            fftw_execute_dft_r2c(fft.plan, in, out);
            for (std::size_t k = 0; k <= length; ++k) sum[k] += out[k][0] * out[k][0] + out[k][1] * out[k][1];
        }
    }
};

VacfAccumulator::VacfAccumulator(std::size_t dofs, std::size_t segment_samples, double sample_interval,
                                 unsigned threads)
    : impl_(std::make_unique<Impl>()) {
    JAMVIB_VERIFY(segment_samples >= 8,
                  "vacf: a segment needs at least 8 samples, got " + std::to_string(segment_samples));
    JAMVIB_VERIFY(sample_interval > 0, "vacf: the sample interval must be positive");
    JAMVIB_VERIFY(double(dofs) * double(segment_samples) <= 1.5e8,
                  "vacf: " + std::to_string(dofs) + " components x " + std::to_string(segment_samples)
                      + " samples per segment exceed the 1.2 GB buffer limit; use fewer segment periods");
    Impl& s = *impl_;
    s.dofs = dofs;
    s.length = segment_samples;
    s.interval = sample_interval;
    s.buffer.assign(dofs * segment_samples, 0.0);
    s.window.resize(segment_samples);
    for (std::size_t t = 0; t < segment_samples; ++t)
        s.window[t] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * (double(t) + 0.5) / double(segment_samples));
    s.power.assign(segment_samples + 1, 0.0);
    s.fft = FftPlan(2 * segment_samples);
    s.team.emplace(detail::threads_for(dofs, threads, vacf_threaded_from));
    for (unsigned t = 1; t < s.team->size(); ++t) {
        s.part_fft.emplace_back(2 * segment_samples);  // (plans are made here, on one thread)
        s.part_power.emplace_back(segment_samples + 1, 0.0);
    }
}
VacfAccumulator::~VacfAccumulator() = default;
VacfAccumulator::VacfAccumulator(VacfAccumulator&&) noexcept = default;
VacfAccumulator& VacfAccumulator::operator=(VacfAccumulator&&) noexcept = default;

void VacfAccumulator::add(const double* velocity) {
    Impl& s = *impl_;
    for (std::size_t d = 0; d < s.dofs; ++d) s.buffer[d * s.length + s.filled] = velocity[d];
    if (++s.filled < s.length) return;
    // Wiener–Khinchin: |FFT of the zero-padded (2L) windowed series|² is the transform of
    // its linear autocorrelation; summing over components averages over particles.
    if (s.team->size() == 1) {
        s.transform(0, s.dofs, s.fft.in, s.fft.out, s.power.data());
    } else {
        auto part = [&s](unsigned t) {
            const auto [b, e] = s.team->range(s.dofs, t);
            if (t == 0) {
                s.transform(b, e, s.fft.in, s.fft.out, s.power.data());
                return;
            }
            std::vector<double>& sum = s.part_power[t - 1];
            std::fill(sum.begin(), sum.end(), 0.0);
            s.transform(b, e, s.part_fft[t - 1].in, s.part_fft[t - 1].out, sum.data());
        };
        s.team->run(part);
        for (const std::vector<double>& sum : s.part_power)
            for (std::size_t k = 0; k <= s.length; ++k) s.power[k] += sum[k];
    }
    s.filled = 0;
    ++s.segments;
}

std::size_t VacfAccumulator::segments() const noexcept { return impl_->segments; }

double VacfAccumulator::resolution() const noexcept {
    return 2.0 * std::numbers::pi / (double(impl_->length) * impl_->interval);
}

std::vector<double> VacfAccumulator::omega() const {
    const Impl& s = *impl_;
    std::vector<double> w(s.length + 1);
    const double dw = std::numbers::pi / (double(s.length) * s.interval);
    for (std::size_t k = 0; k <= s.length; ++k) w[k] = double(k) * dw;
    return w;
}

std::vector<double> VacfAccumulator::density() const {
    const Impl& s = *impl_;
    std::vector<double> d = s.power;
    const double dw = std::numbers::pi / (double(s.length) * s.interval);
    double total = 0.0;
    for (double x : d) total += x;
    if (total > 0)
        for (double& x : d) x /= total * dw;
    return d;
}

struct CovarianceAccumulator::Impl {
    std::size_t dofs, samples = 0, block_fill = 0;
    double weights = 0;
    static constexpr std::size_t block = 64;
    Eigen::MatrixXd sum;    // lower triangle accumulated
    Eigen::MatrixXd chunk;  // [dofs × block]
    void flush() {
        if (block_fill == 0) return;
        sum.selfadjointView<Eigen::Lower>().rankUpdate(chunk.leftCols(Eigen::Index(block_fill)));
        block_fill = 0;
    }
};

CovarianceAccumulator::CovarianceAccumulator(std::size_t dofs) : impl_(std::make_unique<Impl>()) {
    JAMVIB_VERIFY(dofs <= 20000, "covariance: " + std::to_string(dofs) + " degrees of freedom need a dense "
                                     + std::to_string(dofs) + "^2 matrix; limit 20000");
    impl_->dofs = dofs;
    impl_->sum = Eigen::MatrixXd::Zero(Eigen::Index(dofs), Eigen::Index(dofs));
    impl_->chunk = Eigen::MatrixXd::Zero(Eigen::Index(dofs), Eigen::Index(Impl::block));
}
CovarianceAccumulator::~CovarianceAccumulator() = default;
CovarianceAccumulator::CovarianceAccumulator(CovarianceAccumulator&&) noexcept = default;
CovarianceAccumulator& CovarianceAccumulator::operator=(CovarianceAccumulator&&) noexcept = default;

void CovarianceAccumulator::add(const double* x, double weight) {
    Impl& s = *impl_;
    const double w = std::sqrt(std::max(weight, 0.0));
    for (std::size_t d = 0; d < s.dofs; ++d) s.chunk(Eigen::Index(d), Eigen::Index(s.block_fill)) = w * x[d];
    s.weights += std::max(weight, 0.0);
    ++s.samples;
    if (++s.block_fill == Impl::block) s.flush();
}

std::size_t CovarianceAccumulator::samples() const noexcept { return impl_->samples; }

std::vector<double> CovarianceAccumulator::eigenvalues(const std::vector<std::vector<double>>& constraints) const {
    // Flushing a copy keeps this const.
    Impl s = *impl_;
    s.flush();
    const auto n = Eigen::Index(s.dofs);
    if (n == 0 || s.samples == 0 || !(s.weights > 0)) return {};
    Eigen::MatrixXd c = s.sum.selfadjointView<Eigen::Lower>();
    c /= s.weights;
    // P C P with P = I − Σ t tᵀ; the constraint directions then have eigenvalue 0 and are
    // removed by pushing them to −tr(C) (below every eigenvalue of a covariance, which is
    // ≥ 0). The shift must be on the scale of C: a shift of −1 on a C of norm ~1e-15 would
    // leave the eigen-solver an absolute accuracy of ~1e-16, destroying every c_k ≲ 1e-15
    // (measured: ω^c of the stiffest modes off by up to 5× at E/N = 1e-16).
    Eigen::MatrixXd t(n, Eigen::Index(constraints.size()));
    for (std::size_t k = 0; k < constraints.size(); ++k) {
        JAMVIB_VERIFY(constraints[k].size() == s.dofs, "covariance: constraint of wrong length");
        for (Eigen::Index d = 0; d < n; ++d) t(d, Eigen::Index(k)) = constraints[k][std::size_t(d)];
    }
    if (!constraints.empty()) {
        const Eigen::MatrixXd p = Eigen::MatrixXd::Identity(n, n) - t * t.transpose();
        const double scale = std::max(c.trace(), std::numeric_limits<double>::min());
        c = p * c * p;
        c -= scale * (t * t.transpose());
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(c, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) numerical_error("covariance: eigen-decomposition failed");
    std::vector<double> out;
    const Eigen::VectorXd& w = es.eigenvalues();  // ascending
    for (Eigen::Index k = n - 1; k >= Eigen::Index(constraints.size()); --k) out.push_back(w(k));
    return out;
}

}  // namespace jamvib
