# Helpers shared by the CLI tests (sourced, not a test: tests/CMakeLists.txt skips it).
# A test sources it with
#   source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
# and gets: $dir, a temporary directory removed on exit; fail MESSAGE (prints FAIL and
# exits 1); expect_status CODE command... (runs the command with stdout in $dir/out and
# stderr in $dir/err, and fails unless it exits with CODE).
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
expect_status() {  # expect_status CODE command...
  local want=$1; shift
  "$@" >"$dir/out" 2>"$dir/err"; local got=$?
  [[ $got == "$want" ]] || fail "'$*' exited $got, expected $want: $(cat "$dir/err")"
}
