# A PETSc option that no solver reads (misspelled, or not for the route taken) is bad input:
# exit 2 with one message naming it, and no output and no temporary, on one rank and under
# mpirun -n 2, for every kind of writer (one file, a streamed file, checkpoints, a scene's
# result). The same command with an option its route does read writes its output (the
# refusal is no blanket one).
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
jamvib=$1
src=${2:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
P=$dir/p.h5
cp "$src/data/packings/n32-dphi1e-4-seed16.h5" "$P"
before=$(md5sum <"$P")
out="$dir/with space/it's"
mkdir -p "$out"
printf '%s\n' '[scene]' 'name = "tiny"' '[system]' 'kind = "three-disk"' '[modes]' '[output]' 'figures = false' \
  >"$dir/tiny.toml"

# refused LAUNCH OPTION OUTPUT command...: exit 2, the option named once on stderr, nothing at
# OUTPUT and no temporary anywhere under $out.
refused() {
  local launch=$1 option=$2 output=$3; shift 3
  local -a run=("$@")
  [[ $launch == mpi ]] && run=(mpirun -n 2 --oversubscribe "$@")
  timeout 120 "${run[@]}" >"$dir/out" 2>"$dir/err"
  local got=$?
  [[ $got == 2 ]] || fail "[$launch] '$*' exited $got, expected 2: $(head -c 600 "$dir/err")"
  local n
  n=$(grep -F -- "$option" "$dir/err" | grep -cF "given but not used by this command")
  [[ $n == 1 ]] || fail "[$launch] '$*': the message naming $option appears $n times: $(head -c 600 "$dir/err")"
  [[ ! -e $output ]] || fail "[$launch] '$*' left its output $output"
  grep -q '^wrote' "$dir/out" && fail "[$launch] '$*' reported an output it refused: $(cat "$dir/out")"
  local left
  left=$(find "$out" -name '*.tmp.*')
  [[ -z $left ]] || fail "[$launch] '$*' left temporaries: $left"
  [[ $(md5sum <"$P") == "$before" ]] || fail "[$launch] '$*' changed its input"
}

for launch in one mpi; do
  # The route taken for N = 32 is the dense one: MUMPS controls do not apply.
  refused $launch -mat_mumps_icntl_18 "$out/m.h5" "$jamvib" modes "$P" --lowest 5 -o "$out/m.h5" -mat_mumps_icntl_18 0
  refused $launch -eps_nevv "$out/m.h5" "$jamvib" modes "$P" --lowest 3 --vectors -o "$out/m.h5" -eps_nevv 3
  refused $launch -eps_nevv "$out/d.h5" "$jamvib" dos "$P" -o "$out/d.h5" -eps_nevv 3
  refused $launch -eps_tol "$out/k.h5" "$jamvib" pack -n 32 --delta-phi 1e-3 -o "$out/k.h5" -eps_tol 1e-9
  # A streamed output (the trajectory is written during the MD) and a checkpoint folder.
  refused $launch -eps_nevv "$out/v.h5" "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 --trajectory 10 \
    -o "$out/v.h5" -eps_nevv 2
  refused $launch -eps_nevv "$out/s.h5.points" "$jamvib" sweep "$P" --mode 1 -o "$out/s.h5" -eps_nevv 2
  [[ ! -e $out/s.h5 ]] || fail "[$launch] a refused sweep left its output"
  refused $launch -eps_nevv "$out/tiny/tiny.h5" "$jamvib" run "$dir/tiny.toml" --output-dir "$out/tiny" -eps_nevv 2
  # Several unused options: all named in the one message.
  refused $launch -eps_nevv "$out/m.h5" "$jamvib" modes "$P" --lowest 3 -o "$out/m.h5" -eps_nevv 3 -st_shiftt 1
  grep -qF -- "options -eps_nevv, -st_shiftt were given" "$dir/err" || fail "[$launch] not every unused option named: $(cat "$dir/err")"
  # A command that writes nothing still refuses it (after the command).
  if [[ $launch == one ]]; then
    expect_status 2 "$jamvib" info "$P" -eps_nevv 3
  else
    expect_status 2 mpirun -n 2 --oversubscribe "$jamvib" info "$P" -eps_nevv 3
  fi
  [[ $(grep -cF -- "option -eps_nevv was given but not used" "$dir/err") == 1 ]] || fail "[$launch] info: $(cat "$dir/err")"
done

# Options the route reads are accepted, on one rank and on two (a read on any rank counts).
expect_status 0 "$jamvib" modes "$P" --lowest 3 --solver slepc -o "$out/ok1.h5" -eps_tol 1e-10
[[ -s $out/ok1.h5 ]] || fail "an option the solver read: no output"
expect_status 0 mpirun -n 2 --oversubscribe "$jamvib" modes "$P" --lowest 3 --solver slepc -o "$out/ok2.h5" \
  -eps_tol 1e-10
[[ -s $out/ok2.h5 ]] || fail "an option the solver read (2 ranks): no output"
# Options PETSc reads at its finalization are no "unused" ones.
expect_status 0 "$jamvib" modes "$P" --lowest 3 -o "$out/ok3.h5" -log_view "ascii:$dir/log.txt"
[[ -s $out/ok3.h5 ]] || fail "-log_view: no output"
echo "ok"
