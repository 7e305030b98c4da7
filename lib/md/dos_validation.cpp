// Linear response at large N: the D(ω^v) of an equipartition kick against a stochastic
// estimate of D(ω^d) (include/jamvib/linear_response.hpp), bin by bin with both error bars.
#include <algorithm>
#include <cmath>
#include <exception>
#include <numbers>

#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/linear_response.hpp"
#include "jamvib/parallel.hpp"
#include "md/energy_grid.hpp"

namespace jamvib {

namespace {

// W1, χ²/B and the bins beyond the tolerance, from the densities and errors of a row.
void finish(DosComparison& c, const HarmonicDos& h, const DosTolerances& t) {
    const std::size_t nb = h.density.size();
    double cv = 0, cd = 0, w1 = 0, chi2 = 0;
    std::size_t counted = 0;
    c.exceeding.clear();
    for (std::size_t b = 0; b < nb; ++b) {
        const double width = h.edges[b + 1] - h.edges[b];
        cv += c.density[b] * width;
        cd += h.density[b] * width;
        w1 += std::abs(cv - cd) * width;
        const double sd = std::isfinite(h.error[b]) ? h.error[b] : 0.0;
        const double sigma = std::sqrt(sd * sd + c.error[b] * c.error[b]);
        const double diff = std::abs(c.density[b] - h.density[b]);
        if (sigma > 0) {
            chi2 += (diff / sigma) * (diff / sigma);
            ++counted;
        }
        if (diff > t.sigmas * sigma) c.exceeding.push_back(b);
    }
    c.wasserstein = w1 / h.edges.back();
    c.chi2_per_bin = counted ? chi2 / double(counted) : 0.0;
}

constexpr std::size_t scalar_fields = 5;

}  // namespace

HarmonicDos harmonic_dos(const Packing& packing, const PairLaw& law, std::size_t bins, const KpmOptions& options) {
    JAMVIB_VERIFY(bins >= 1 && bins <= 100'000,
                  "--bins: the comparison needs 1 .. 1e5 bins, got " + std::to_string(bins));
    const KpmMoments k = stochastic_dos(packing, law, options);
    const double top = kpm_omega_limit({&k});
    std::vector<double> edges(bins + 1);
    for (std::size_t b = 0; b <= bins; ++b) edges[b] = top * double(b) / double(bins);
    const KpmDensity d = kpm_density({&k}, edges);
    HarmonicDos h;
    h.method = k.method;
    h.edges = d.edges;
    h.density = d.density;
    h.error = d.error;
    h.dimension = k.dimension;
    h.moments = k.moments.size();
    h.probes = k.probe_weights.size();
    h.matvecs = k.matvecs;
    h.resolution = d.resolution;
    h.seconds = k.seconds;
    return h;
}

bool DosComparison::spectrum_holds(const DosTolerances& t) const {
    const double bins = double(std::max<std::size_t>(1, density.size()));
    return chi2_per_bin <= 1.0 + t.chi2_sigmas * std::sqrt(2.0 / bins);
}

bool DosComparison::holds(const DosTolerances& t) const { return !contact_broken && spectrum_holds(t); }

DosComparison compare_with_dos(const MdResult& r, const HarmonicDos& h, const DosTolerances& t) {
    const std::size_t nb = h.density.size();
    JAMVIB_VERIFY(nb >= 1 && h.edges.size() == nb + 1 && h.dimension > 0, "dos comparison: empty harmonic D(omega)");
    JAMVIB_VERIFY(!r.vacf_omega.empty() && r.vacf_density.size() == r.vacf_omega.size(),
                  "dos comparison: the run did not observe the VACF");
    const double width = h.edges[1] - h.edges[0];
    JAMVIB_VERIFY(r.vacf_resolution <= 0.25 * width * (1 + 1e-9),
                  "dos comparison: the VACF resolution " + format_number(r.vacf_resolution)
                      + " is coarser than a quarter of a bin (" + format_number(0.25 * width)
                      + "): run longer (--steps) or use fewer --bins");
    DosComparison c;
    c.energy_per_particle = r.perturbation.energy_per_particle;
    c.kinetic_temperature = r.kinetic_temperature;
    c.energy_drift = r.energy.drift;
    c.contacts_missing_mean = r.contacts_missing_mean;
    c.contact_broken = r.contact_broken;
    // Each grid point's weight D(ω_k) dω to the bin that holds ω_k; the VACF density is
    // normalized over its own grid (to the Nyquist frequency), so weight above ω_top is lost.
    const std::vector<double>& om = r.vacf_omega;
    const double dw = om.size() > 1 ? om[1] - om[0] : 0.0;
    c.density.assign(nb, 0.0);
    for (std::size_t k = 0; k < om.size(); ++k) {
        if (om[k] > h.edges.back()) break;
        const std::size_t b = std::min(nb - 1, std::size_t(om[k] / width));
        c.density[b] += r.vacf_density[k] * dw;
    }
    c.error.assign(nb, 0.0);
    for (std::size_t b = 0; b < nb; ++b) {
        c.density[b] /= width;
        c.error[b] = std::sqrt(2.0 * std::max(h.density[b], c.density[b]) / (width * double(h.dimension)));
    }
    finish(c, h, t);
    return c;
}

DosRunLength dos_comparison_run(const HarmonicDos& h, double omega_1, double timestep) {
    JAMVIB_VERIFY(h.edges.size() >= 2 && omega_1 > 0 && timestep > 0, "dos comparison: bad bins, omega_1 or timestep");
    const double width = h.edges[1] - h.edges[0];
    const double segment = 9.0 * std::numbers::pi / width, t1 = 2.0 * std::numbers::pi / omega_1;
    DosRunLength out;
    out.steps = std::size_t(std::ceil((segment + std::min(t1, segment)) / timestep)) + 1;
    out.segment_periods = segment / t1;
    return out;
}

DosValidationResult validate_dos(const Packing& packing, const Spectrum& spectrum, const HarmonicDos& h,
                                 const DosValidationOptions& options) {
    JAMVIB_VERIFY(options.perturbation.kind == PerturbationKind::random,
                  "dos validation: the comparison with D(omega) needs an equipartition (random) kick");
    for (double e : options.energies)
        JAMVIB_VERIFY(std::isfinite(e) && e > 0,
                      "dos validation: energy " + format_number(e) + " per mobile disk is not a positive number");
    MdOptions md = options.md;
    md.observe = ObserverSelection{true, false, true};
    JAMVIB_VERIFY(std::isfinite(options.nyquist_factor) && options.nyquist_factor >= 1,
                  "dos validation: the Nyquist factor must be >= 1, got " + format_number(options.nyquist_factor));
    md.nyquist_factor = options.nyquist_factor;
    Perturbation pert = options.perturbation;
    const std::size_t count = options.energies.size(), nb = h.density.size();
    const std::size_t fields = scalar_fields + 2 * nb;
    detail::EnergyGridFigures figures;
    const std::vector<double> table = detail::run_energy_grid(
        count, fields, options.distribute, options.progress, figures, [&](std::size_t m, double* row) {
            pert.energy_per_particle = options.energies[m];
            MdResult r = run_vibration(packing, spectrum, pert, md);
            const DosComparison c = compare_with_dos(r, h, options.tolerances);
            row[0] = c.energy_per_particle;
            row[1] = c.kinetic_temperature;
            row[2] = c.energy_drift;
            row[3] = c.contacts_missing_mean;
            row[4] = c.contact_broken ? 1.0 : 0.0;
            std::copy(c.density.begin(), c.density.end(), row + scalar_fields);
            std::copy(c.error.begin(), c.error.end(), row + scalar_fields + nb);
            return r;
        });
    DosValidationResult out;
    for (std::size_t m = 0; m < count; ++m) {
        const double* row = table.data() + m * fields;
        DosComparison c;
        c.energy_per_particle = row[0];
        c.kinetic_temperature = row[1];
        c.energy_drift = row[2];
        c.contacts_missing_mean = row[3];
        c.contact_broken = row[4] != 0.0;
        c.density.assign(row + scalar_fields, row + scalar_fields + nb);
        c.error.assign(row + scalar_fields + nb, row + fields);
        finish(c, h, options.tolerances);
        out.rows.push_back(std::move(c));
    }
    out.breakdown = detail::first_failing_row(out.rows, options.tolerances);
    out.holds_at_lowest_energy = count > 0 && out.breakdown > 0;
    out.steps = figures.steps;
    out.timestep = figures.timestep;
    out.vacf_resolution = figures.vacf_resolution;
    out.seconds = figures.seconds;
    out.ns_per_particle_step = figures.ns_per_particle_step;
    return out;
}

void write_dos_validation(const std::string& path, const DosValidationRecord& rec, const HarmonicDos& h,
                          const DosValidationResult& r) {
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        const std::string g = "/dos_validation";
        f.make_group(g);
        const hsize_t nb = h.density.size(), ne = r.rows.size();
        f.write_attribute(g, "packing_file", rec.packing_file);
        f.write_attribute(g, "alpha", rec.law.alpha);
        f.write_attribute(g, "sides", to_string(rec.law.sides));
        f.write_attribute(g, "n", std::int64_t(rec.n));
        f.write_attribute(g, "n_mobile", std::int64_t(rec.n_mobile));
        f.write_attribute(g, "perturbation", std::string("random"));
        f.write_attribute(g, "seed", std::int64_t(rec.seed));
        f.write_attribute(g, "method", to_string(h.method));
        f.write_attribute(g, "moments", std::int64_t(h.moments));
        f.write_attribute(g, "probes", std::int64_t(h.probes));
        f.write_attribute(g, "matvecs", std::int64_t(h.matvecs));
        f.write_attribute(g, "dimension", std::int64_t(h.dimension));
        f.write_attribute(g, "resolution", h.resolution);
        f.write_attribute(g, "steps", std::int64_t(r.steps));
        f.write_attribute(g, "timestep", r.timestep);
        f.write_attribute(g, "vacf_resolution", r.vacf_resolution);
        f.write_attribute(g, "sigmas", rec.tolerances.sigmas);
        f.write_attribute(g, "chi2_sigmas", rec.tolerances.chi2_sigmas);
        f.write_attribute(g, "breakdown", std::int64_t(r.breakdown));
        f.write_attribute(g, "holds_at_lowest_energy", std::int64_t(r.holds_at_lowest_energy ? 1 : 0));
        f.write(g + "/edges", h.edges, {nb + 1}, h5md::unit::frequency);
        f.write(g + "/harmonic_density", h.density, {nb}, h5md::unit::per_frequency);
        f.write(g + "/harmonic_error", h.error, {nb}, h5md::unit::per_frequency);
        std::vector<double> energy, temperature, w1, chi2, missing, drift, broken, holds, spectrum_holds, md_density,
            md_error, exceeding;
        for (const DosComparison& c : r.rows) {
            energy.push_back(c.energy_per_particle);
            temperature.push_back(c.kinetic_temperature);
            w1.push_back(c.wasserstein);
            chi2.push_back(c.chi2_per_bin);
            missing.push_back(c.contacts_missing_mean);
            drift.push_back(c.energy_drift);
            broken.push_back(c.contact_broken ? 1.0 : 0.0);
            holds.push_back(c.holds(rec.tolerances) ? 1.0 : 0.0);
            spectrum_holds.push_back(c.spectrum_holds(rec.tolerances) ? 1.0 : 0.0);
            md_density.insert(md_density.end(), c.density.begin(), c.density.end());
            md_error.insert(md_error.end(), c.error.begin(), c.error.end());
            std::vector<double> flags(nb, 0.0);
            for (std::size_t b : c.exceeding) flags[b] = 1.0;
            exceeding.insert(exceeding.end(), flags.begin(), flags.end());
        }
        f.write(g + "/energy_per_particle", energy, {ne}, h5md::unit::energy);
        f.write(g + "/kinetic_temperature", temperature, {ne}, h5md::unit::energy);
        f.write(g + "/wasserstein", w1, {ne}, h5md::unit::dimensionless);
        f.write(g + "/chi2_per_bin", chi2, {ne}, h5md::unit::dimensionless);
        f.write(g + "/contacts_missing_mean", missing, {ne}, h5md::unit::dimensionless);
        f.write(g + "/energy_drift", drift, {ne}, h5md::unit::dimensionless);
        f.write(g + "/contact_broken", broken, {ne}, h5md::unit::dimensionless);
        f.write(g + "/holds", holds, {ne}, h5md::unit::dimensionless);
        f.write(g + "/spectrum_holds", spectrum_holds, {ne}, h5md::unit::dimensionless);
        f.write(g + "/md_density", md_density, {ne, nb}, h5md::unit::per_frequency);
        f.write(g + "/md_error", md_error, {ne, nb}, h5md::unit::per_frequency);
        f.write(g + "/exceeding", exceeding, {ne, nb}, h5md::unit::dimensionless);
        f.close();
    }
    out.commit();
}

}  // namespace jamvib
