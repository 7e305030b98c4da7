// Densities of states, force distributions and law ratios over ensembles (issue 3, item 5).
#include "jamvib/spectral_analysis.hpp"

#include <mpi.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>

#include "io/h5file.hpp"
#include "io/h5md.hpp"
#include "jamvib/analysis.hpp"
#include "jamvib/error.hpp"
#include "jamvib/io.hpp"
#include "jamvib/parallel.hpp"

namespace jamvib {

std::vector<double> BinnedDensity::centers() const {
    std::vector<double> c(density.size());
    for (std::size_t b = 0; b < c.size(); ++b) c[b] = 0.5 * (edges[b] + edges[b + 1]);
    return c;
}

double BinnedDensity::integral() const {
    double s = 0.0;
    for (std::size_t b = 0; b < density.size(); ++b) s += density[b] * (edges[b + 1] - edges[b]);
    return s;
}

namespace {

BinnedDensity empty_bins(std::size_t bins, double lo, double hi) {
    JAMVIB_VERIFY(bins > 0, "--bins: need at least one bin");
    JAMVIB_VERIFY(
        std::isfinite(lo) && std::isfinite(hi) && hi > lo,
        "binned density: need a finite range lo < hi, got [" + format_number(lo) + ", " + format_number(hi) + "]");
    BinnedDensity d;
    d.edges.resize(bins + 1);
    for (std::size_t b = 0; b <= bins; ++b) d.edges[b] = lo + (hi - lo) * double(b) / double(bins);
    d.edges[bins] = hi;
    d.density.assign(bins, 0.0);
    return d;
}

}  // namespace

BinnedDensity binned_density(const std::vector<double>& values, std::size_t bins, double lo, double hi) {
    BinnedDensity d = empty_bins(bins, lo, hi);
    d.sets = 1;
    d.samples = values.size();
    if (values.empty()) return d;
    const double width = (hi - lo) / double(bins);
    for (double v : values) {
        JAMVIB_VERIFY(std::isfinite(v), "binned density: value is NaN or Inf");
        if (v < lo || v > hi) continue;
        const std::size_t b = std::min(bins - 1, std::size_t((v - lo) / width));
        d.density[b] += 1.0;
    }
    for (double& x : d.density) x /= double(values.size()) * width;
    return d;
}

BinnedDensity ensemble_density(const std::vector<std::vector<double>>& sets, std::size_t bins, double lo, double hi) {
    BinnedDensity avg = empty_bins(bins, lo, hi);
    for (const auto& set : sets) {
        if (set.empty()) continue;
        const BinnedDensity one = binned_density(set, bins, lo, hi);
        for (std::size_t b = 0; b < bins; ++b) avg.density[b] += one.density[b];
        ++avg.sets;
        avg.samples += set.size();
    }
    if (avg.sets > 0)
        for (double& x : avg.density) x /= double(avg.sets);
    return avg;
}

double ensemble_mean(const std::vector<std::vector<double>>& sets) {
    double sum = 0.0;
    std::size_t count = 0;
    for (const auto& set : sets) {
        for (double v : set) sum += v;
        count += set.size();
    }
    return count ? sum / double(count) : std::numeric_limits<double>::quiet_NaN();
}

std::vector<std::vector<double>> normalized_by_set_mean(const std::vector<std::vector<double>>& sets) {
    std::vector<std::vector<double>> out = sets;
    for (auto& set : out) {
        if (set.empty()) continue;
        double mean = 0.0;
        for (double v : set) mean += v;
        mean /= double(set.size());
        JAMVIB_VERIFY(mean != 0.0, "normalized distribution: a set has mean zero");
        for (double& v : set) v /= mean;
    }
    return out;
}

double law_ratio(const std::vector<std::vector<double>>& test, const std::vector<std::vector<double>>& reference) {
    const double a = ensemble_mean(test), b = ensemble_mean(reference);
    JAMVIB_VERIFY(std::isfinite(a) && std::isfinite(b) && b != 0.0, "law ratio: an ensemble is empty or has mean zero");
    return a / b;
}

std::vector<std::vector<double>> scaled(const std::vector<std::vector<double>>& sets, double gamma) {
    JAMVIB_VERIFY(std::isfinite(gamma) && gamma > 0, "scaled frequencies: gamma must be positive");
    std::vector<std::vector<double>> out = sets;
    for (auto& set : out)
        for (double& v : set) v /= gamma;
    return out;
}

namespace {

/// Gathers variable-length per-packing lists from all ranks: \p local holds the lists of the
/// packings this rank computed (indices \p mine); returns all lists by packing index.
std::vector<std::vector<double>> gather_lists(const std::vector<std::vector<double>>& local,
                                              const std::vector<std::size_t>& mine, std::size_t total) {
    std::vector<std::vector<double>> all(total);
    for (std::size_t k = 0; k < mine.size(); ++k) all[mine[k]] = local[k];
    if (world_size() <= 1) return all;
    // Lengths first (one per packing, 0 where another rank owns it), then the values.
    std::vector<double> lengths(total, 0.0);
    for (std::size_t k = 0; k < mine.size(); ++k) lengths[mine[k]] = double(local[k].size());
    allreduce_sum(lengths);
    std::size_t count = 0;
    std::vector<std::size_t> offset(total + 1, 0);
    for (std::size_t p = 0; p < total; ++p) offset[p + 1] = offset[p] + std::size_t(lengths[p]);
    count = offset[total];
    std::vector<double> flat(count, 0.0);
    for (std::size_t k = 0; k < mine.size(); ++k)
        std::copy(local[k].begin(), local[k].end(), flat.begin() + std::ptrdiff_t(offset[mine[k]]));
    allreduce_sum(flat);  // disjoint slots: the sum is a gather
    for (std::size_t p = 0; p < total; ++p)
        all[p].assign(flat.begin() + std::ptrdiff_t(offset[p]), flat.begin() + std::ptrdiff_t(offset[p + 1]));
    return all;
}

}  // namespace

EnsembleAnalysis analyze_ensemble(const std::vector<std::string>& files, const EnsembleOptions& options) {
    const auto t0 = std::chrono::steady_clock::now();
    JAMVIB_VERIFY(!files.empty(), "dos: no packing files given");
    JAMVIB_VERIFY(options.bins > 0, "--bins: need at least one bin, got 0");
    const std::size_t total = files.size();
    const int rank = world_rank(), size = world_size();
    const bool kpm = options.method != DosMethod::exact;  // kpm or slq
    // Exact spectra: packings dealt round-robin, each on one rank. KPM: every rank takes
    // part in every packing (its K is distributed over all ranks).
    std::vector<std::size_t> mine;
    for (std::size_t p = kpm ? 0 : std::size_t(rank); p < total; p += kpm ? 1 : std::size_t(size)) mine.push_back(p);
    std::vector<KpmMoments> moments(kpm ? total : 0);
    std::vector<std::vector<double>> freq_local, force_local;
    // Per packing: alpha, sides, zero modes, negative modes, N, Δφ (summed over ranks below).
    constexpr std::size_t fields = 6;
    std::vector<double> info(fields * total, 0.0);
    std::string failure;
    ErrorKind failure_kind = ErrorKind::input;
    for (std::size_t k = 0; k < mine.size(); ++k) {
        const std::size_t p = mine[k];
        std::vector<double> freq, force;
        try {
            const Packing packing = read_packing(files[p]);
            const PairLaw law{packing.parameters.alpha, packing.parameters.sides, 1.0};
            if (kpm) {
                KpmOptions ko = options.kpm;
                ko.hessian = options.hessian;
                ko.method = options.method == DosMethod::slq ? StochasticDosMethod::slq : StochasticDosMethod::kpm;
                moments[p] = stochastic_dos(packing, law, ko);
            } else {
                SpectrumRequest request;
                request.which = SpectrumRequest::Which::all;
                request.hessian = options.hessian;
                request.solver = options.solver;
                request.distributed = false;  // this packing belongs to this rank alone
                const Spectrum s = compute_spectrum(packing, law, request);
                freq = s.frequencies;
                info[fields * p + 2] = double(s.n_zero_unexpected);
                info[fields * p + 3] = double(s.n_negative);
            }
            force = contact_force_magnitudes(packing, law);
            info[fields * p] = law.alpha;
            info[fields * p + 1] = double(int(law.sides));
            info[fields * p + 4] = double(packing.size());
            info[fields * p + 5] = packing.parameters.delta_phi;
        } catch (const Error& e) {
            if (failure.empty()) failure = e.what();
            failure_kind = e.kind();
        } catch (const std::bad_alloc&) {
            // Any failure, not only jamvib::Error, must reach the agreement below: a rank
            // that left this loop early would leave the others blocked in allreduce_sum.
            if (failure.empty()) failure = files[p] + ": out of memory";
            failure_kind = ErrorKind::external;
        } catch (const std::exception& e) {
            if (failure.empty()) failure = files[p] + ": " + e.what();
            failure_kind = ErrorKind::external;
        } catch (...) {
            if (failure.empty()) failure = files[p] + ": unknown failure";
            failure_kind = ErrorKind::external;
        }
        freq_local.push_back(std::move(freq));
        force_local.push_back(std::move(force));
        if (rank == 0 && options.progress) options.progress(k + 1, mine.size());
    }
    // A bad file on any rank is an input error everywhere (no rank may hang in a collective).
    throw_if_any_rank_failed(failure.empty() ? nullptr : std::make_exception_ptr(Error(failure_kind, failure)));
    if (!kpm) allreduce_sum(info);  // KPM: every rank read every packing
    const auto freqs = kpm ? freq_local : gather_lists(freq_local, mine, total);
    const auto forces = kpm ? force_local : gather_lists(force_local, mine, total);

    EnsembleAnalysis out;
    out.packings = total;
    out.method = options.method;
    out.kpm = options.kpm;
    // Groups: one per (law, N, Δφ). A packing's Δφ is the measured φ − φ_J, within the
    // protocol's tolerance of the value asked for, so packings of one nominal Δφ differ in
    // the last digits: a Δφ joins a group when it is within delta_phi_match of the group's
    // smallest value (nominal values of one study are far further apart).
    struct Key {
        double alpha;
        int sides;
        std::size_t n;
    };
    std::vector<std::size_t> order(total);
    for (std::size_t p = 0; p < total; ++p) order[p] = p;
    auto key_of = [&](std::size_t p) {
        return Key{info[fields * p], int(info[fields * p + 1]), std::size_t(info[fields * p + 4])};
    };
    auto dphi_of = [&](std::size_t p) { return info[fields * p + 5]; };
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        const Key ka = key_of(a), kb = key_of(b);
        if (ka.alpha != kb.alpha) return ka.alpha < kb.alpha;
        if (ka.sides != kb.sides) return ka.sides < kb.sides;
        if (ka.n != kb.n) return ka.n < kb.n;
        return dphi_of(a) < dphi_of(b);
    });
    std::vector<std::size_t> group_of(total, 0);
    for (std::size_t k = 0; k < total; ++k) {
        const std::size_t p = order[k];
        const Key kp = key_of(p);
        bool join = false;
        if (k > 0) {
            const EnsembleGroup& last = out.groups.back();
            const double d = dphi_of(p);
            join = last.alpha == kp.alpha && int(last.sides) == kp.sides && last.n == kp.n
                   && (d == last.delta_phi_min || (std::isnan(d) && std::isnan(last.delta_phi_min))
                       || std::abs(d - last.delta_phi_min) <= delta_phi_match * std::abs(last.delta_phi_min));
        }
        if (!join) {
            EnsembleGroup group;
            group.alpha = kp.alpha;
            group.sides = Sides(kp.sides);
            group.n = kp.n;
            group.delta_phi_min = group.delta_phi_max = dphi_of(p);
            out.groups.push_back(std::move(group));
        }
        group_of[p] = out.groups.size() - 1;
        EnsembleGroup& g = out.groups.back();
        g.delta_phi_max = std::max(g.delta_phi_max, dphi_of(p));
    }
    for (std::size_t p = 0; p < total; ++p) {
        EnsembleGroup& g = out.groups[group_of[p]];
        g.files.push_back(files[p]);
        g.frequencies.push_back(freqs[p]);
        g.forces.push_back(forces[p]);
        g.modes += kpm ? moments[p].dimension : freqs[p].size();
        g.contacts += forces[p].size();
        g.n_zero_unexpected += std::size_t(info[fields * p + 2]);
        g.n_negative += std::size_t(info[fields * p + 3]);
        g.delta_phi += dphi_of(p);
    }
    for (EnsembleGroup& g : out.groups) g.delta_phi /= double(g.files.size());
    // γ compares laws on the same systems: each group's reference is the α = 1 group of the
    // same sidedness, N and Δφ if there is one, else the first group of that N and Δφ.
    auto same_system = [](const EnsembleGroup& a, const EnsembleGroup& b) {
        return a.n == b.n
               && (a.delta_phi_min == b.delta_phi_min
                   || std::abs(a.delta_phi_min - b.delta_phi_min) <= delta_phi_match * std::abs(b.delta_phi_min));
    };
    for (std::size_t gi = 0; gi < out.groups.size(); ++gi) {
        EnsembleGroup& g = out.groups[gi];
        g.reference = gi;
        bool found = false;
        for (std::size_t r = 0; r < out.groups.size() && !found; ++r)
            if (out.groups[r].alpha == 1.0 && out.groups[r].sides == g.sides && same_system(out.groups[r], g)) {
                g.reference = r;
                found = true;
            }
        for (std::size_t r = 0; r < out.groups.size() && !found; ++r)
            if (same_system(out.groups[r], g)) {
                g.reference = r;
                found = true;
            }
    }
    out.reference = 0;
    for (std::size_t g = 0; g < out.groups.size(); ++g)
        if (out.groups[g].alpha == 1.0) {
            out.reference = g;
            break;
        }
    // KPM: each group's packings' moments, in the group's file order.
    std::vector<std::vector<const KpmMoments*>> group_moments(out.groups.size());
    if (kpm)
        for (std::size_t p = 0; p < total; ++p) group_moments[group_of[p]].push_back(&moments[p]);
    for (std::size_t gi = 0; gi < out.groups.size(); ++gi) {
        EnsembleGroup& g = out.groups[gi];
        g.mean_frequency = kpm ? kpm_mean_frequency(group_moments[gi]) : ensemble_mean(g.frequencies);
        g.mean_force = ensemble_mean(g.forces);
    }
    double w_lo = 0.0, w_hi = 0.0, s_hi = 0.0, f_hi = 0.0;
    for (EnsembleGroup& g : out.groups) {
        const EnsembleGroup& ref = out.groups[g.reference];
        g.gamma_omega = g.mean_frequency / ref.mean_frequency;
        g.gamma_f = g.mean_force / ref.mean_force;
        for (const auto& set : g.frequencies)
            for (double w : set) {
                w_lo = std::min(w_lo, w);
                w_hi = std::max(w_hi, w);
                s_hi = std::max(s_hi, w / g.gamma_omega);
            }
        for (const auto& set : normalized_by_set_mean(g.forces))
            for (double f : set) f_hi = std::max(f_hi, f);
    }
    for (std::size_t gi = 0; kpm && gi < out.groups.size(); ++gi) {
        const double top = kpm_omega_limit(group_moments[gi]);  // the expansion covers [0, top]
        w_hi = std::max(w_hi, top);
        s_hi = std::max(s_hi, top / out.groups[gi].gamma_omega);
    }
    if (!(w_hi > w_lo)) w_hi = w_lo + 1.0;
    if (!(s_hi > w_lo)) s_hi = w_lo + 1.0;
    if (!(f_hi > 0)) f_hi = 1.0;
    for (std::size_t gi = 0; kpm && gi < out.groups.size(); ++gi) {
        EnsembleGroup& g = out.groups[gi];
        const double gw = std::isfinite(g.gamma_omega) && g.gamma_omega > 0 ? g.gamma_omega : 1.0;
        std::vector<double> edges(options.bins + 1), scaled_edges(options.bins + 1);
        for (std::size_t b = 0; b <= options.bins; ++b) {
            edges[b] = w_hi * double(b) / double(options.bins);
            scaled_edges[b] = gw * s_hi * double(b) / double(options.bins);  // ω of the ω̄ edges
        }
        const KpmDensity d = kpm_density(group_moments[gi], edges);
        g.dos = BinnedDensity{d.edges, d.density, g.files.size(), g.modes};
        g.dos_error = d.error;
        g.zero_weight = d.zero_weight;
        g.resolution = d.resolution;
        // D(ω̄) = γ D(γ ω̄): the same bin weights on edges divided by γ.
        const KpmDensity ds = kpm_density(group_moments[gi], scaled_edges);
        g.scaled_dos = BinnedDensity{ds.edges, ds.density, g.files.size(), g.modes};
        for (double& e : g.scaled_dos.edges) e /= gw;
        for (double& x : g.scaled_dos.density) x *= gw;
        g.force_distribution = ensemble_density(normalized_by_set_mean(g.forces), options.bins, 0.0, f_hi);
    }
    for (EnsembleGroup& g : out.groups) {
        if (kpm) break;
        g.dos = ensemble_density(g.frequencies, options.bins, w_lo, w_hi);
        g.scaled_dos = ensemble_density(
            scaled(g.frequencies, std::isfinite(g.gamma_omega) && g.gamma_omega > 0 ? g.gamma_omega : 1.0),
            options.bins, w_lo, s_hi);
        g.force_distribution = ensemble_density(normalized_by_set_mean(g.forces), options.bins, 0.0, f_hi);
    }
    out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return out;
}

void write_ensemble(const std::string& path, const EnsembleAnalysis& a) {
    AtomicOutput out(path);
    {
        h5::File f = h5md::create_file(out.temporary_path());
        f.make_group("/dos");
        f.write_attribute("/dos", "n_packings", std::int64_t(a.packings));
        f.write_attribute("/dos", "n_groups", std::int64_t(a.groups.size()));
        f.write_attribute("/dos", "reference_group", std::int64_t(a.reference));
        for (std::size_t gi = 0; gi < a.groups.size(); ++gi) {
            const EnsembleGroup& g = a.groups[gi];
            const std::string base = "/dos/group_" + std::to_string(gi);
            f.make_group(base);
            f.write_attribute(base, "alpha", g.alpha);
            f.write_attribute(base, "sides", to_string(g.sides));
            f.write_attribute(base, "n", std::int64_t(g.n));
            f.write_attribute(base, "delta_phi", g.delta_phi);
            f.write_attribute(base, "delta_phi_min", g.delta_phi_min);
            f.write_attribute(base, "delta_phi_max", g.delta_phi_max);
            f.write_attribute(base, "reference_group", std::int64_t(g.reference));
            f.write_attribute(base, "n_packings", std::int64_t(g.files.size()));
            f.write_attribute(base, "n_modes", std::int64_t(g.modes));
            f.write_attribute(base, "n_contacts", std::int64_t(g.contacts));
            f.write_attribute(base, "n_zero_unexpected", std::int64_t(g.n_zero_unexpected));
            f.write_attribute(base, "n_negative", std::int64_t(g.n_negative));
            f.write_attribute(base, "mean_frequency", g.mean_frequency);
            f.write_attribute(base, "mean_force", g.mean_force);
            f.write_attribute(base, "gamma_omega", g.gamma_omega);
            f.write_attribute(base, "gamma_f", g.gamma_f);
            f.write_attribute(base, "files", g.files);
            // D(ω) is in ω; the scaled DOS and the force distribution are in ω/⟨ω⟩ and f/⟨f⟩.
            auto put = [&](const std::string& name, const BinnedDensity& d, const char* x_unit, const char* d_unit) {
                f.write(base + "/" + name + "_edges", d.edges, {hsize_t(d.edges.size())}, x_unit);
                f.write(base + "/" + name, d.density, {hsize_t(d.density.size())}, d_unit);
            };
            put("density", g.dos, h5md::unit::frequency, h5md::unit::per_frequency);
            const bool slq = a.method == DosMethod::slq;
            f.write_attribute(base, "method", std::string(slq ? "slq" : a.method == DosMethod::kpm ? "kpm" : "exact"));
            if (a.method != DosMethod::exact) {
                f.write_attribute(base, "moments", std::int64_t(a.kpm.moments));
                f.write_attribute(base, "probes", std::int64_t(a.kpm.probes));
                f.write_attribute(base, "seed", std::int64_t(a.kpm.seed));
                f.write_attribute(base, "kernel", std::string(slq ? "gauss" : "jackson"));
                f.write_attribute(base, "resolution", g.resolution);
                f.write_attribute(base, "zero_weight", g.zero_weight);
                f.write(base + "/density_error", g.dos_error, {hsize_t(g.dos_error.size())}, h5md::unit::per_frequency);
            }
            put("scaled_density", g.scaled_dos, h5md::unit::dimensionless, h5md::unit::dimensionless);
            put("force_distribution", g.force_distribution, h5md::unit::dimensionless, h5md::unit::dimensionless);
        }
        f.close();
    }
    out.commit();
}

}  // namespace jamvib
