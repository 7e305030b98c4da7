#!/usr/bin/env bash
# The CLI's handler of the library's logging hook: --log TOPIC[,TOPIC], --verbose and the
# JAMVIB_DEBUG_<TOPIC> variables print "[topic] message" lines on stderr for those topics
# only; the outputs do not depend on it; an unknown topic is bad input (exit 2, named).
set -u
jamvib=$1
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail, expect_status

topics_in() { sed -n 's/^\[\([a-z]*\)\] .*/\1/p' "$1" | sort -u | tr '\n' ' '; }

expect_status 0 "$jamvib" pack -n 32 --delta-phi 1e-3 --seed 3 -o "$dir/quiet.h5"
[[ -s $dir/err ]] && fail "a packing without --log printed on stderr: $(head -3 "$dir/err")"

expect_status 0 "$jamvib" pack -n 32 --delta-phi 1e-3 --seed 3 -o "$dir/jamming.h5" --log jamming
[[ $(topics_in "$dir/err") == "jamming " ]] || fail "--log jamming printed topics '$(topics_in "$dir/err")'"
grep -q '^\[jamming\] compress phi' "$dir/err" || fail "--log jamming lacks the compression trace"
cmp -s "$dir/quiet.h5" "$dir/jamming.h5" || fail "--log jamming changed the packing file"

# Before the subcommand, two topics.
expect_status 0 "$jamvib" --log fire,newton pack -n 32 --delta-phi 1e-3 --seed 3 -o "$dir/two.h5"
[[ $(topics_in "$dir/err") == "fire newton " ]] || fail "--log fire,newton printed topics '$(topics_in "$dir/err")'"
grep -q 'E/N_mobile' "$dir/err" || fail "the fire trace does not say its energy is per mobile disk"

# The variables users had keep working, read by the CLI.
JAMVIB_DEBUG_NEWTON=1 expect_status 0 "$jamvib" pack -n 32 --delta-phi 1e-3 --seed 3 -o "$dir/env.h5"
[[ $(topics_in "$dir/err") == "newton " ]] || fail "JAMVIB_DEBUG_NEWTON printed topics '$(topics_in "$dir/err")'"
# (N = 256: smaller packings take the dense route, which has no trace)
"$jamvib" pack -n 256 --delta-phi 1e-3 --seed 3 -o "$dir/p256.h5" >/dev/null || fail "pack -n 256"
JAMVIB_DEBUG_BLOCK=1 expect_status 0 "$jamvib" modes "$dir/p256.h5" --lowest 10 --solver slepc -o "$dir/m.h5"
[[ $(topics_in "$dir/err") == "block " ]] || fail "JAMVIB_DEBUG_BLOCK printed topics '$(topics_in "$dir/err")'"
grep -q '^\[block\] block KS: restart' "$dir/err" || fail "JAMVIB_DEBUG_BLOCK lacks the block Krylov-Schur trace"

expect_status 0 "$jamvib" pack -n 32 --delta-phi 1e-3 --seed 3 -o "$dir/all.h5" --verbose
[[ $(topics_in "$dir/err") == "fire jamming newton " ]] || fail "--verbose printed topics '$(topics_in "$dir/err")'"
cmp -s "$dir/quiet.h5" "$dir/all.h5" || fail "--verbose changed the packing file"

# Bad input: exit 2, the flag and the word named, before any work (no output file).
for value in bogus "jamming,"; do
  expect_status 2 "$jamvib" pack -n 32 --delta-phi 1e-3 -o "$dir/bad.h5" --log "$value"
  grep -q -- "--log: unknown topic" "$dir/err" || fail "--log '$value': $(cat "$dir/err")"
  [[ $(wc -l < "$dir/err") == 1 ]] || fail "--log '$value': more than one line on stderr"
  [[ -e $dir/bad.h5 ]] && fail "--log '$value' wrote an output"
done
grep -q "topics: jamming, fire, newton, block" "$dir/err" || fail "the message does not list the topics"
echo "log_cli: ok"
