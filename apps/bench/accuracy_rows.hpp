#pragma once
// jamvib-bench-accuracy: one measured setting of a knob (a row of the report), the Pareto
// marking over a knob's rows and the timing helpers every knob uses.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "jamvib/error.hpp"
#include "jamvib/jamming.hpp"
#include "jamvib/md.hpp"
#include "jamvib/spectrum.hpp"

namespace jamvib::bench::accuracy {

using clock_type = std::chrono::steady_clock;

inline double since(clock_type::time_point t0) { return std::chrono::duration<double>(clock_type::now() - t0).count(); }

struct Row {
    std::string knob, setting, error_name;
    double value = 0, error = 0, seconds = 0;
    std::string error2_name;  ///< a second accuracy objective of the knob, if any
    double error2 = std::numeric_limits<double>::quiet_NaN();
    /// Errors below this are not resolved by the measurement (e.g. rounding of the inputs)
    /// and count as equal to it when comparing rows; 1e-13 unless a knob measures its own.
    double error_floor = 1e-13;
    /// The same for error2; NaN: error_floor.
    double error2_floor = std::numeric_limits<double>::quiet_NaN();
    /// Wall-time differences below this are not resolved (single timings of a few ms on the
    /// shared machine); rows timed over k repeats in one block resolve 2 ms / k.
    double time_resolution = 2e-3;
    std::size_t n = 0;          ///< disks of the system the row measures
    double seconds_spread = 0;  ///< slowest − fastest of the timed repeats (0: one run)
    int repeats = 1;            ///< timed runs behind `seconds`
    bool is_default = false, pareto = false;
    nlohmann::json extra = nlohmann::json::object();
};

/// A packing from the library protocol; tries a few seeds (the protocol can miss a target).
inline Packing jammed(std::size_t n, double delta_phi, double alpha, std::uint64_t seed = 1) {
    for (std::uint64_t s = seed; s < seed + 12; ++s) {
        JammingOptions o;
        o.n = n;
        o.delta_phi = delta_phi;
        o.alpha = alpha;
        o.seed = s;
        try {
            return make_jammed_packing(o);
        } catch (const Error&) {}
    }
    numerical_error("accuracy: no seed jammed for N = " + std::to_string(n));
}

/// Marks rows of each knob that no other row of that knob dominates beyond measurement
/// noise. b dominates a if b is no worse in any objective (wall time ≤ 1.2× or within
/// time_resolution, every error ≤ 1.1×) and clearly better in one: > 20% and more than
/// time_resolution faster, or an error > 2× smaller. time_resolution is 2 ms unless the rows
/// were timed in blocks of repeats, and never less than either row's measured spread between
/// its fastest and slowest repeat, so no timing difference below the spread decides a point.
/// The objectives are the wall time, the error and, where a knob measures a second one
/// (record_length: resolution and noise of D(ω^v)), error2. (Repeated runs on the shared
/// 2-core machine vary by ~10–20% in time; errors below 1e-13 are rounding.)
inline void mark_pareto(std::vector<Row>& rows) {
    for (Row& a : rows) {
        a.pareto = true;
        for (const Row& b : rows) {
            if (&a == &b || a.knob != b.knob) continue;
            const double floor = std::max(a.error_floor, b.error_floor);
            auto floor2_of = [](const Row& r) {
                return std::isfinite(r.error2_floor) ? r.error2_floor : r.error_floor;
            };
            const double floor2 = std::max(floor2_of(a), floor2_of(b));
            const double resolution = std::max(a.time_resolution, b.time_resolution);
            auto err = [floor](double e) { return std::max(e, floor); };
            auto err2 = [floor2](double e) { return std::max(e, floor2); };
            const bool two = std::isfinite(a.error2) && std::isfinite(b.error2);
            // Times closer than the resolution (at least either row's measured spread) are
            // equal in both directions: neither faster nor slower decides a point.
            const bool time_tie = std::abs(a.seconds - b.seconds) <= resolution;
            const bool no_worse = (time_tie || b.seconds <= 1.2 * a.seconds) && err(b.error) <= 1.1 * err(a.error)
                                  && (!two || err2(b.error2) <= 1.1 * err2(a.error2));
            const bool clearly = (!time_tie && b.seconds < 0.8 * a.seconds) || err(b.error) < 0.5 * err(a.error)
                                 || (two && err2(b.error2) < 0.5 * err2(a.error2));
            if (no_worse && clearly) a.pareto = false;
        }
    }
}

/// Best and worst wall time of a few repeats of one setting.
struct Timing {
    double best = std::numeric_limits<double>::infinity(), worst = 0;
    int repeats = 0;
};

/// Runs \p f \p repeats times and returns the last result; \p t gets the best and the
/// worst wall time. Rows at user sizes take their time from this: the spread is what
/// mark_pareto must not decide by.
template <class F>
auto timed(int repeats, Timing& t, F&& f) {
    t = Timing{};
    for (int k = 1;; ++k) {
        const auto t0 = clock_type::now();
        auto r = f();
        const double s = since(t0);
        t.best = std::min(t.best, s);
        t.worst = std::max(t.worst, s);
        t.repeats = k;
        if (k >= repeats) return r;
    }
}

/// Copies \p t into \p row: the best time, its spread, and a time resolution no smaller
/// than the spread (two rows closer in time than their measured spread are not ordered).
inline void set_timing(Row& row, const Timing& t) {
    row.seconds = t.best;
    row.seconds_spread = t.worst - t.best;
    row.repeats = t.repeats;
    row.time_resolution = std::max(row.time_resolution, row.seconds_spread);
}

/// Runs \p f \p repeats times and returns the last result with the fastest wall time in
/// \p seconds: runs of tens of ms vary up to 3× on the shared machine (measured), and
/// one slow run must not decide the front.
template <class F>
auto best_of(int repeats, double& seconds, F&& f) {
    seconds = std::numeric_limits<double>::infinity();
    for (int k = 1;; ++k) {
        const auto t0 = clock_type::now();
        auto r = f();
        seconds = std::min(seconds, since(t0));
        if (k >= repeats) return r;
    }
}

inline double peak_omega(const MdResult& r) {
    const auto it = std::max_element(r.vacf_density.begin(), r.vacf_density.end());
    return r.vacf_omega[std::size_t(it - r.vacf_density.begin())];
}

/// Wasserstein-1 distance ∫|F_a − F_b| dω between the sampled density \p density on the
/// grid \p omega (each point carries D·Δω, renormalized to 1) and equal point masses at
/// \p lines: how far, on average, spectral weight sits from where it belongs.
inline double wasserstein_to_lines(const std::vector<double>& omega, const std::vector<double>& density,
                                   const std::vector<double>& lines) {
    std::vector<std::pair<double, double>> mass;  // (position, +a or −b)
    double total = 0;
    for (double d : density) total += d;
    JAMVIB_VERIFY(total > 0 && !lines.empty(), "accuracy: empty spectrum");
    for (std::size_t i = 0; i < omega.size(); ++i) mass.emplace_back(omega[i], density[i] / total);
    for (double w : lines) mass.emplace_back(w, -1.0 / double(lines.size()));
    std::sort(mass.begin(), mass.end());
    double cdf = 0, w1 = 0;
    for (std::size_t i = 0; i + 1 < mass.size(); ++i) {
        cdf += mass[i].second;
        w1 += std::abs(cdf) * (mass[i + 1].first - mass[i].first);
    }
    return w1;
}

inline MdResult vibrate(const Packing& p, const Spectrum& s, PerturbationKind kind, std::size_t mode, double e,
                        MdOptions o) {
    Perturbation pert;
    pert.kind = kind;
    pert.mode = mode;
    pert.energy_per_particle = e;
    return run_vibration(p, s, pert, o);
}

}  // namespace jamvib::bench::accuracy
