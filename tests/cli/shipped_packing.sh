#!/usr/bin/env bash
# The shipped N = 32 packing (Figs. 2-4) is what its documented command makes today
# (data/README.md), and it is the paper's kind: no rattler, 2N - 1 = 63 contacts.
set -u
jamvib=$1
root=$2
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status
shipped="$root/data/packings/n32-dphi1e-4-seed16.h5"

expect_status 0 "$jamvib" pack -n 32 --delta-phi 1e-4 --seed 16 --output "$dir/made.h5"
expect_status 0 "$jamvib" info "$shipped" --json
cp "$dir/out" "$dir/info.json"
expect_status 0 "$jamvib" modes "$shipped" --lowest 1 --output "$dir/m.h5" --json
cp "$dir/out" "$dir/modes.json"
/usr/bin/python3 - "$shipped" "$dir/made.h5" "$dir/info.json" "$dir/modes.json" <<'PY' || fail "the documented command does not reproduce the shipped packing"
import json, sys
import h5py, numpy as np
a, b = h5py.File(sys.argv[1], "r"), h5py.File(sys.argv[2], "r")
info, modes = json.load(open(sys.argv[3])), json.load(open(sys.argv[4]))
n = info["n"]
assert n == 32 and info["n_rattlers"] == 0 and info["n_contacts"] == 2 * n - 1, info
assert np.array_equal(a["connectivity/contacts"][()], b["connectivity/contacts"][()]), "contacts differ"
assert np.array_equal(a["particles/all/rattler"][()], b["particles/all/rattler"][()]), "rattlers differ"
assert np.array_equal(a["particles/all/diameter"][()], b["particles/all/diameter"][()]), "diameters differ"
L = a["particles/all/box/edges"][()]
assert np.allclose(L, b["particles/all/box/edges"][()], rtol=1e-14, atol=0), "box differs"
d = a["particles/all/position"][()] - b["particles/all/position"][()]
d -= L * np.round(d / L)       # periodic images
d -= d.mean(axis=0)            # a rigid translation is a zero mode, not a difference
# Two minima that each balance forces to the minimizer's residual r <F> differ by at most
# |dF| / lambda_min per coordinate, lambda_min = omega_1^2 the stiffest-softest direction:
# bound = 2 r <F> sqrt(2N) / omega_1^2 (both files' residuals, summed over 2N components).
r, F, w1 = info["max_force_residual"], info["mean_contact_force"], modes["omega_min"]
bound = 2 * r * F * np.sqrt(2 * n) / w1**2
assert np.abs(d).max() <= bound, (np.abs(d).max(), bound)
PY
