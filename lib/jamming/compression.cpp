// Stage 1 of the Δφ protocol: random positions compressed until the state is jammed.
#include <algorithm>
#include <limits>

#include "core/logging.hpp"
#include "jamming/protocol.hpp"
#include "jamvib/error.hpp"

namespace jamvib::detail {

// Random positions at φ = initial_phi, minimized (FIRE to the basin, Newton to the floor);
// while the state relaxes to zero energy (unjammed) or has no rigid core, compress by 0.01
// from the current state and minimize again. Returns the first jammed state; phi_lo
// receives the last unjammed φ (or NaN if the first state was jammed).
Packing Protocol::first_jammed(double& phi_lo) {
    double phi = o.initial_phi;
    Packing p = random_packing(o, phi);
    phi_lo = std::numeric_limits<double>::quiet_NaN();
    double handover = o.minimize.newton_handover;
    for (int attempt = 0, retries = 0;; ++attempt) {
        if (phi >= 0.99)
            numerical_error("pack: no jammed state found below phi = 0.99 (N = " + std::to_string(o.n) + ")");
        set_phi(p, phi);
        MinimizeOptions mo = o.minimize;
        mo.unjammed_energy_per_particle = quench_unjammed_energy_per_particle;
        mo.newton_handover = handover;
        const MinimizeResult r = run(p, mo);
        const bool jammed = is_jammed(p, r);
        JAMVIB_LOG_DEBUG("jamming",
                         "compress phi %.6f jammed %d fire %zu newton %zu energy (total) %.3e residual %.3e rigid %d",
                         phi, int(jammed), r.fire_steps, r.newton_steps, r.energy, r.relative_residual, int(r.rigid));
        say("compressing, phi = " + format_number(phi), 0.1);
        if (jammed) return p;
        // Well above zero energy (1e-10 per disk is ~1e-5 above onset) but not balanced:
        // Newton stopped while a large state was still rearranging, and compressing would
        // mean a second full quench. Minimize again where it stands, FIRE first to 1/100 of
        // the residual it reached (the large-N route only: small packings keep Gao et al.'s
        // compression).
        if (o.n >= o.large_n && !r.unjammed && r.energy > 1e-10 * double(o.n) && retries < 2) {
            ++retries;
            handover = std::max(o.minimize.relative_force_tolerance, std::min(1e-2 * r.relative_residual, handover));
            continue;
        }
        retries = 0;
        handover = o.minimize.newton_handover;
        phi_lo = phi;
        phi += 0.01;
    }
}

}  // namespace jamvib::detail
