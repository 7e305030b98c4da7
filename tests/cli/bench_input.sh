#!/usr/bin/env bash
# The benchmark executables (apps/bench) take bad flags and values as every jamvib executable
# does: one message naming the problem, exit status 2, nothing left behind; --help exits 0.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
bin="$(dirname "$1")"
for name in pack md spectrum accuracy; do
  bench="$bin/jamvib-bench-$name"
  [ -x "$bench" ] || fail "$bench not built"
  expect_status 0 "$bench" --help
  grep -q -- "--help" "$dir/out" || fail "$name --help printed no usage"
  expect_status 2 "$bench" --no-such-flag
  [[ $(wc -l <"$dir/err") == 1 ]] || fail "$name: expected one line on stderr, got: $(cat "$dir/err")"
  grep -q "no-such-flag" "$dir/err" || fail "$name: the message does not name the flag: $(cat "$dir/err")"
done
# A bad value: a packing file that does not exist, with the report's output path untouched.
expect_status 2 "$bin/jamvib-bench-spectrum" --packing "$dir/missing.h5" --output "$dir/report.json"
grep -q "missing.h5" "$dir/err" || fail "spectrum: the message does not name the file: $(cat "$dir/err")"
[ ! -e "$dir/report.json" ] || fail "spectrum: a failed run left a report behind"
# A case that is not a number: one message naming it (not an uncaught std::invalid_argument).
expect_status 2 "$bin/jamvib-bench-pack" --pressure-case abc:1e-4:1:1
grep -q "abc:1e-4:1:1" "$dir/err" || fail "pack: the message does not name the case: $(cat "$dir/err")"
expect_status 2 "$bin/jamvib-bench-pack" --case 16:x:1:1
# A missing output folder is refused before any measurement (not found an hour later).
expect_status 2 "$bin/jamvib-bench-accuracy" --quick --knob kpm --output-dir "$dir/no such folder"
grep -q "no such folder" "$dir/err" || fail "accuracy: the message does not name the folder: $(cat "$dir/err")"
# The user-size flags: NaN, a negative seed and a size below the range are refused by name.
for bad in "--jamming-delta-phi nan" "--jamming-seed -3" "--kpm-n 5" "--jamming-delta-phi -1"; do
  expect_status 2 "$bin/jamvib-bench-accuracy" --size user --knob kpm $bad --output-dir "$dir"
  grep -q -- "${bad%% *}" "$dir/err" || fail "accuracy $bad: the message does not name the flag: $(cat "$dir/err")"
done
# A packing that is not there (a path with a space and a quote), or not a packing: named, status 2.
expect_status 2 "$bin/jamvib-bench-accuracy" --size user --knob eigensolver_tolerance --large-packing "$dir/no such 'file'.h5" --output-dir "$dir"
grep -q "no such 'file'.h5" "$dir/err" || fail "accuracy: the message does not name the packing: $(cat "$dir/err")"
echo "not hdf5" >"$dir/bad.h5"
expect_status 2 "$bin/jamvib-bench-accuracy" --size user --knob eigensolver_tolerance --large-packing "$dir/bad.h5" --output-dir "$dir"
grep -q "bad.h5" "$dir/err" || fail "accuracy: the message does not name the packing: $(cat "$dir/err")"
# The same for the KPM rows' packings, refused before any row is measured (--kpm-n 1000 runs first otherwise).
expect_status 2 "$bin/jamvib-bench-accuracy" --size user --knob kpm --kpm-packing "$dir/no such 'file'.h5" --output-dir "$dir"
grep -q -- "--kpm-packing .*no such 'file'.h5" "$dir/err" || fail "accuracy: the message does not name --kpm-packing: $(cat "$dir/err")"
expect_status 2 "$bin/jamvib-bench-accuracy" --size user --knob kpm --kpm-n 1000 --kpm-packing "$dir/bad.h5" --output-dir "$dir"
grep -q "bad.h5" "$dir/err" || fail "accuracy: the message does not name the KPM packing: $(cat "$dir/err")"
[ ! -e "$dir/accuracy.json" ] || fail "accuracy: a failed run left a report behind"
echo PASS
