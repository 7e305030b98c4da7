// The Δφ route from large_n: φ_J extrapolated from the tangent of the state's own branch at
// the target instead of following the branch to onset (docs/design.md, "The jamming
// protocol's large-N route").
#include <cmath>
#include <limits>
#include <vector>

#include "core/logging.hpp"
#include "jamming/protocol.hpp"
#include "jamvib/error.hpp"

namespace jamvib::detail {

namespace {

// Two networks that a contact tells apart, each with its own tangent, on either side of the
// target: the moves alternate between them and never settle. True after three alternations
// of the sign of the error.
bool alternates(const std::vector<double>& signed_errors) {
    const std::size_t m = signed_errors.size();
    return m >= 4 && signed_errors[m - 1] * signed_errors[m - 2] < 0 && signed_errors[m - 2] * signed_errors[m - 3] < 0
           && signed_errors[m - 3] * signed_errors[m - 4] < 0;
}

}  // namespace

// A branch of 10⁴ disks rearranges every few contact openings, so following it to onset costs
// a full FIRE minimization near onset per rearrangement. Instead φ_J is extrapolated from the
// tangent of the state's own branch at the target: minimize at φ_J + Δφ by the current
// estimate, take the tangent there, repeat until the tangent's distance is Δφ within the
// tolerance (at most 12 moves, or until the moves alternate; the best state is kept). The
// extrapolation spans only Δφ, so its error is the branch's curvature over Δφ.
void Protocol::tangent_route(Packing& a, double& phi_j_out, double& measured_out) {
    Packing best = a;
    double best_error = std::numeric_limits<double>::infinity(), best_phi_j = 0, best_distance = 0;
    std::vector<double> signed_errors;
    for (int move = 0; move < 12; ++move) {
        const double distance = tangent_distance(a);
        const double phi_a = a.packing_fraction();
        const double error = distance > 0.0 ? std::abs(distance / o.delta_phi - 1.0) : best_error;
        JAMVIB_LOG_DEBUG("jamming", "tangent %d phi %.15f distance %.6e phi_j %.15f", move, phi_a, distance,
                         phi_a - distance);
        say("extrapolating phi_J, phi - phi_J = " + format_number(distance), 0.3 + 0.05 * move);
        if (distance > 0.0 && error < best_error) {
            best = a;
            best_error = error;
            best_phi_j = phi_a - distance;
            best_distance = distance;
        }
        if (best_error < o.delta_phi_tolerance) break;
        signed_errors.push_back(distance / o.delta_phi - 1.0);
        if (alternates(signed_errors)) break;  // keep the best of them
        JAMVIB_VERIFY(distance > 0.0 || move > 0, "pack: no tangent of the pressure at phi = " + format_number(phi_a)
                                                      + " (seed " + std::to_string(o.seed) + ")");
        if (!(distance > 0.0)) break;
        if (!tangent_move(a, phi_a - distance + o.delta_phi, distance)) break;  // keep the best state so far
    }
    // A state at another Δφ is not what was asked for, however well balanced.
    if (!(best_error <= o.delta_phi_acceptance))
        numerical_error("pack: the large-N route reached delta_phi = " + format_number(best_distance)
                        + ", not delta_phi = " + format_number(o.delta_phi) + " within "
                        + format_number(o.delta_phi_acceptance) + " (relative; seed " + std::to_string(o.seed)
                        + "): the contact network rearranges on this scale; try another seed or a larger delta_phi");
    a = std::move(best);
    phi_j_out = best_phi_j;
    measured_out = best_distance;
}

// One move of the tangent route to phi_target, \p distance being a's own tangent distance.
// A short move (within 10 % of the distance, the corrections after the first moves) is a
// continuation step: Newton alone along a's branch, so the network and its onset stay and the
// next tangent is off only by the branch's curvature. Longer moves, and short ones that Newton
// cannot follow, are full minimizations (FIRE + Newton): in large packings Newton-only steps
// along the branch fail even for small moves (a contact somewhere opens or closes at every
// iteration). After a short move that Newton cannot follow the full minimization starts from
// the network's predictor where Newton balanced it, not from the affinely scaled state: the
// network's own non-affine relaxation is most of the way. Long moves start from the affine
// state, from which FIRE converges sooner over such distances. Returns false where the full
// minimization is not jammed (a keeps its state).
bool Protocol::tangent_move(Packing& a, double phi_target, double distance) {
    const double phi_a = a.packing_fraction();
    Packing c = a;
    bool predicted = false;
    if (std::abs(phi_target - phi_a) <= 0.1 * distance) {
        predicted = predict(c, phi_target);
        Packing d = c;
        if (correct(d, a, phi_target, false, 0) > 0.0) {
            a = std::move(d);
            return true;
        }
    }
    if (!predicted) {
        c = a;
        set_phi(c, phi_target);
    }
    MinimizeResult r = run(c, o.minimize);
    if (!is_jammed(c, r)) r = run(c, o.minimize);  // (Newton gave up: FIRE settles it first)
    if (!is_jammed(c, r)) return false;
    a = std::move(c);
    return true;
}

}  // namespace jamvib::detail
