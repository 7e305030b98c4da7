#!/usr/bin/env bash
# The pack/info CLI: a packing round trip, --json fields, and bad input (exit status 2,
# one message, no output file, input never destroyed).
set -u
jamvib=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status

expect_status 0 "$jamvib" pack -n 16 --delta-phi 1e-3 --seed 2 --output "$dir/p.h5" --json
/usr/bin/python3 - "$dir/out" <<'PY' || fail "pack --json lacks fields"
import json, sys
j = json.load(open(sys.argv[1]))
for k in ["n", "phi", "phi_j", "delta_phi", "alpha", "n_contacts", "n_rattlers", "max_force_residual",
          "mean_contact_force", "energy", "pressure", "seconds"]:
    assert k in j, k
assert j["n"] == 16 and abs(j["delta_phi"] / 1e-3 - 1) < 1e-3
PY
expect_status 0 "$jamvib" info "$dir/p.h5" --json
expect_status 0 "$jamvib" pack --from "$dir/p.h5" --alpha 1.5 --output "$dir/h.h5" --json
grep -q '"network_identical"' "$dir/out" || fail "pack --from does not report network_identical"
for sub in pack info; do expect_status 0 "$jamvib" $sub --help; done

# At a pressure instead of a Δφ: the summary's virial pressure is the target (to 1e-8, the
# library's continuation stops at 1e-9) and Δφ, φ_J are measured.
expect_status 0 "$jamvib" pack -n 32 --pressure 1e-4 --seed 2 --output "$dir/pp.h5" --json
/usr/bin/python3 - "$dir/out" <<'PY' || fail "pack --pressure: pressure or delta_phi wrong"
import json, sys
j = json.load(open(sys.argv[1]))
assert abs(j["pressure"] / 1e-4 - 1) < 1e-8, j["pressure"]
assert j["delta_phi"] > 0 and abs(j["phi"] - j["phi_j"] - j["delta_phi"]) < 1e-12, j
PY
expect_status 2 "$jamvib" pack -n 32 --pressure 1e-4 --delta-phi 1e-3 --output "$dir/x.h5"
grep -q "not both" "$dir/err" || fail "no message for --pressure with --delta-phi"
expect_status 2 "$jamvib" pack -n 32 --pressure 0 --output "$dir/x.h5"
grep -q "pressure must be in" "$dir/err" || fail "no message for --pressure 0"

# Extended precision at Δφ = 1e-8: double-double positions survive the file, and the
# double-double residual is ≤ 1e-12 (issue bound; double alone stalls near 1e-7 here).
expect_status 0 "$jamvib" pack -n 16 --delta-phi 1e-8 --seed 3 --extended-precision --output "$dir/e.h5" --json
expect_status 0 "$jamvib" info "$dir/e.h5" --json
/usr/bin/python3 - "$dir/out" <<'PY' || fail "extended-precision residual above 1e-12"
import json, sys
j = json.load(open(sys.argv[1]))
assert j["max_force_residual_extended"] <= 1e-12, j["max_force_residual_extended"]
PY

# Bad input: one message naming the problem, status 2, nothing left behind.
expect_status 2 "$jamvib" pack -n 2 --delta-phi 1e-3 --output "$dir/x.h5"
grep -q "N must be at least 4" "$dir/err" || fail "no message for N = 2"
expect_status 2 "$jamvib" pack -n 16 --delta-phi 5 --output "$dir/x.h5"
expect_status 2 "$jamvib" pack -n 16 --delta-phi nan --output "$dir/x.h5"
expect_status 2 "$jamvib" pack -n 16 --delta-phi 1e-3 --output "$dir/no/such/dir/x.h5"
expect_status 2 "$jamvib" pack -n 16 --delta-phi 1e-3 --bogus
expect_status 2 "$jamvib" info "$dir/missing.h5"
echo "not hdf5" > "$dir/text.h5"
expect_status 2 "$jamvib" info "$dir/text.h5"
grep -q "not an HDF5 file" "$dir/err" || fail "no message for a text file"
head -c 2000 "$dir/p.h5" > "$dir/cut.h5"
expect_status 2 "$jamvib" info "$dir/cut.h5"
[[ $(wc -l < "$dir/err") -eq 1 ]] || fail "more than one line of error: $(cat "$dir/err")"
[[ ! -e "$dir/x.h5" ]] || fail "a failed run left an output file"
ls -a "$dir" | grep -q '\.tmp\.' && fail "a temporary file was left behind"

# Input and output the same path: refused (issue 25: an output never replaces its input),
# whether the run would fail or succeed; the input is unchanged and still readable.
cp "$dir/p.h5" "$dir/same.h5"
before=$(md5sum < "$dir/same.h5")
expect_status 2 "$jamvib" pack --from "$dir/same.h5" --alpha -1 --output "$dir/same.h5"
[[ $(md5sum < "$dir/same.h5") == "$before" ]] || fail "a failed run changed its input"
expect_status 2 "$jamvib" pack --from "$dir/same.h5" --alpha 1.5 --output "$dir/same.h5"
grep -q "same file" "$dir/err" || fail "no message for --output equal to --from: $(cat "$dir/err")"
[[ $(md5sum < "$dir/same.h5") == "$before" ]] || fail "a refused run changed its input"
expect_status 0 "$jamvib" info "$dir/same.h5"
# Every --help lists each valued option's default (or says it is required / has none) and
# the kind of value, not the C++ type; --quiet is accepted everywhere.
for c in dos info modes pack plan run sweep validate vibrate "model three-disk"; do
  # shellcheck disable=SC2086
  expect_status 0 "$jamvib" $c --help
  ! grep -qE "UINT|FLOAT|=[0-9]" "$dir/out" || fail "$c --help shows C++ types: $(grep -E 'UINT|FLOAT' "$dir/out")"
  grep -q -- "--quiet" "$dir/out" || fail "$c --help has no --quiet"
done
expect_status 0 "$jamvib" vibrate --help
tr -s '\n ' ' ' < "$dir/out" | grep -q "periods NUMBER > 0 (not with --steps) observation [^(]*(default: 64)" || fail "vibrate --help does not show the --periods default"
grep -q -- "--energy NUMBER > 0 REQUIRED" "$dir/out" || fail "vibrate --help does not mark --energy required"
expect_status 0 "$jamvib" pack --help
grep -q "ratio.*(default: 1.4)" "$dir/out" || fail "pack --help does not show the --ratio default"
! grep -q "delta-phi.*(default: 0)" "$dir/out" || fail "pack --help shows a meaningless default for --delta-phi"
expect_status 0 "$jamvib" info --quiet "$dir/p.h5"
echo "pack_cli: all checks passed"
