// The criteria of linear response (include/jamvib/linear_response.hpp) and the energy grid
// that applies them.
#include "jamvib/linear_response.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <numbers>

#include "jamvib/error.hpp"
#include "jamvib/parallel.hpp"
#include "md/energy_grid.hpp"

namespace jamvib {

namespace {

constexpr double unmeasured = std::numeric_limits<double>::infinity();

// A row as doubles, so that the rows of all ranks are gathered by one sum (every other
// rank contributes zeros).
constexpr std::size_t row_fields = 10;

void pack_row(const HarmonicComparison& r, double* d) {
    const double v[row_fields] = {r.energy_per_particle,   r.kinetic_temperature,
                                  r.harmonic_weight,       r.peak_offset_bins,
                                  r.omega_c_error,         r.overlap,
                                  r.contacts_missing_mean, r.contact_broken ? 1.0 : 0.0,
                                  r.energy_drift,          r.contacts_mean};
    std::copy(v, v + row_fields, d);
}

HarmonicComparison unpack_row(const double* d) {
    HarmonicComparison r;
    r.energy_per_particle = d[0];
    r.kinetic_temperature = d[1];
    r.harmonic_weight = d[2];
    r.peak_offset_bins = d[3];
    r.omega_c_error = d[4];
    r.overlap = d[5];
    r.contacts_missing_mean = d[6];
    r.contact_broken = d[7] != 0.0;
    r.energy_drift = d[8];
    r.contacts_mean = d[9];
    return r;
}

// (1) The fraction of D(ω^v) within the window of the nearest predicted frequency (each grid
// point counted once).
double harmonic_weight(const MdResult& r, const std::vector<double>& predicted, double halfwidth) {
    const std::vector<double>& om = r.vacf_omega;
    const std::vector<double>& dv = r.vacf_density;
    double near = 0, total = 0;
    for (std::size_t k = 0; k < om.size(); ++k) {
        total += dv[k];
        const auto it = std::lower_bound(predicted.begin(), predicted.end(), om[k]);
        double dist = unmeasured;
        if (it != predicted.end()) dist = std::min(dist, *it - om[k]);
        if (it != predicted.begin()) dist = std::min(dist, om[k] - *(it - 1));
        if (dist <= halfwidth) near += dv[k];
    }
    return total > 0 ? near / total : 0.0;
}

// (2) The worst peak offset, in native bins, over the isolated predicted frequencies.
double peak_offset(const MdResult& r, const std::vector<double>& predicted, const HarmonicTolerances& t) {
    const std::vector<double>& om = r.vacf_omega;
    const std::vector<double>& dv = r.vacf_density;
    const double res = r.vacf_resolution;
    const std::size_t f = om.size();
    double worst = 0;
    for (std::size_t l = 0; l < predicted.size(); ++l) {
        const double w = predicted[l];
        const double gap_lo = l > 0 ? w - predicted[l - 1] : unmeasured;
        const double gap_hi = l + 1 < predicted.size() ? predicted[l + 1] - w : unmeasured;
        if (predicted.size() > 1 && std::min(gap_lo, gap_hi) < t.isolation_bins * res) continue;
        std::size_t best = f;
        for (std::size_t k = 0; k < f; ++k)
            if (std::abs(om[k] - w) <= t.window_halfwidth_bins * res && (best == f || dv[k] > dv[best])) best = k;
        if (predicted.size() == 1) best = std::size_t(std::max_element(dv.begin(), dv.end()) - dv.begin());
        worst = std::max(worst, best < f ? std::abs(om[best] - w) / res : unmeasured);
    }
    return worst;
}

// (3) The worst relative error of ω^c against ω^d.
double omega_c_error(const MdResult& r, const std::vector<double>& predicted) {
    const std::vector<double>& wc = r.covariance_frequencies;
    if (predicted.size() == 1) return wc.empty() ? unmeasured : std::abs(wc[0] / predicted[0] - 1.0);
    double err = wc.size() != predicted.size() ? unmeasured : 0.0;
    for (std::size_t k = 0; k < predicted.size() && k < wc.size(); ++k) {
        const double q = wc[k] / predicted[k];
        err = std::max(err, std::isfinite(q) ? std::abs(q - 1.0) : unmeasured);
    }
    return err;
}

// (4) ∫ min(D_v, D_d) dω with D_d the prediction through the same Hann-windowed estimator
// (each frequency and its negative image), normalized on the VACF grid.
double overlap(const MdResult& r, const std::vector<double>& predicted) {
    const std::vector<double>& om = r.vacf_omega;
    const std::vector<double>& dv = r.vacf_density;
    const double res = r.vacf_resolution;
    const std::size_t f = om.size();
    const double dw = f > 1 ? om[1] - om[0] : 1.0;
    std::vector<double> dd(f, 0.0);
    for (double w : predicted)
        for (std::size_t k = 0; k < f; ++k) dd[k] += hann_power((om[k] - w) / res) + hann_power((om[k] + w) / res);
    double sd = 0;
    for (double x : dd) sd += x * dw;
    double sum = 0;
    for (std::size_t k = 0; k < f; ++k) sum += std::min(dv[k], sd > 0 ? dd[k] / sd : 0.0) * dw;
    return sum;
}

}  // namespace

bool HarmonicComparison::holds(const HarmonicTolerances& t) const {
    return harmonic_weight >= t.min_weight && peak_offset_bins <= t.max_peak_offset_bins
           && omega_c_error <= t.max_omega_c_error && overlap >= t.min_overlap && !contact_broken;
}

std::string HarmonicComparison::failures(const HarmonicTolerances& t) const {
    std::string f;
    auto add = [&f](const char* s) { f += f.empty() ? s : std::string(",") + s; };
    if (harmonic_weight < t.min_weight) add("weight");
    if (peak_offset_bins > t.max_peak_offset_bins) add("peak");
    if (omega_c_error > t.max_omega_c_error) add("omega_c");
    if (overlap < t.min_overlap) add("overlap");
    if (contact_broken) add("contacts");
    return f;
}

double hann_power(double x) {
    x = std::abs(x);
    if (x < 1e-9) return 1.0;
    if (std::abs(x - 1.0) < 1e-9) return 0.25;  // the removable singularity of the formula
    const double a = std::sin(std::numbers::pi * x) / (std::numbers::pi * x) / (1.0 - x * x);
    return a * a;
}

std::vector<double> predicted_frequencies(const Spectrum& spectrum, const Perturbation& perturbation) {
    if (perturbation.kind != PerturbationKind::mode) return spectrum.frequencies;
    JAMVIB_VERIFY(perturbation.mode >= 1 && perturbation.mode <= spectrum.size(),
                  "linear response: mode " + std::to_string(perturbation.mode) + " is outside 1.."
                      + std::to_string(spectrum.size()));
    return {spectrum.frequencies[perturbation.mode - 1]};
}

double all_modes_periods(const Spectrum& spectrum) {
    double gap = unmeasured;
    for (std::size_t k = 1; k < spectrum.size(); ++k)
        gap = std::min(gap, spectrum.frequencies[k] - spectrum.frequencies[k - 1]);
    const double omega_1 = spectrum.size() ? spectrum.frequencies[0] : 0.0;
    return std::clamp(8.0 * omega_1 / std::max(gap, 1e-300), 64.0, 2000.0);
}

HarmonicComparison compare_with_harmonic(const MdResult& r, const std::vector<double>& predicted,
                                         const HarmonicTolerances& t) {
    HarmonicComparison c;
    c.energy_per_particle = r.perturbation.energy_per_particle;
    c.kinetic_temperature = r.kinetic_temperature;
    c.energy_drift = r.energy.drift;
    c.contacts_missing_mean = r.contacts_missing_mean;
    c.contact_broken = r.contact_broken;
    c.contacts_mean = r.contacts_mean;
    c.harmonic_weight = harmonic_weight(r, predicted, t.window_halfwidth_bins * r.vacf_resolution);
    c.peak_offset_bins = peak_offset(r, predicted, t);
    c.omega_c_error = omega_c_error(r, predicted);
    c.overlap = overlap(r, predicted);
    return c;
}

LinearResponseResult validate_linear_response(const Packing& packing, const Spectrum& spectrum,
                                              const LinearResponseOptions& options) {
    JAMVIB_VERIFY(spectrum.size() > 0, "linear response: the packing has no non-trivial modes");
    for (std::size_t m = 0; m < options.energies.size(); ++m)
        JAMVIB_VERIFY(std::isfinite(options.energies[m]) && options.energies[m] > 0,
                      "linear response: energy " + format_number(options.energies[m])
                          + " per mobile disk is not a positive number");
    const std::vector<double> predicted = predicted_frequencies(spectrum, options.perturbation);
    MdOptions md = options.md;
    md.observe = ObserverSelection{true, true, true};
    Perturbation pert = options.perturbation;
    const std::size_t count = options.energies.size();
    detail::EnergyGridFigures figures;
    const std::vector<double> table = detail::run_energy_grid(
        count, row_fields, options.distribute, options.progress, figures, [&](std::size_t m, double* row) {
            pert.energy_per_particle = options.energies[m];
            MdResult r = run_vibration(packing, spectrum, pert, md);
            pack_row(compare_with_harmonic(r, predicted, options.tolerances), row);
            return r;
        });
    LinearResponseResult out;
    for (std::size_t m = 0; m < count; ++m) out.rows.push_back(unpack_row(table.data() + m * row_fields));
    out.breakdown = detail::first_failing_row(out.rows, options.tolerances);
    out.holds_at_lowest_energy = count > 0 && out.breakdown > 0;
    out.steps = figures.steps;
    out.timestep = figures.timestep;
    out.periods = md.periods;
    out.seconds = figures.seconds;
    out.ns_per_particle_step = figures.ns_per_particle_step;
    return out;
}

}  // namespace jamvib
