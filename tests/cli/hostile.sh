# Hostile input to the CLI (issue 25): every defect found is one row of the case table
# below. A row runs one command under a timeout (a hang fails as status 124), checks its exit
# status and that stderr holds the expected fragment, then runs its post-checks:
#   same:FILE     FILE's checksum is what it was before the command (input not destroyed)
#   absent:PATH   PATH does not exist (no output, no folder, no temporary)
#   noempty:DIR   no empty folder is left under DIR
#   once:TEXT     TEXT occurs exactly once in stderr (one message, not one per MPI rank)
#   kept:PATH     PATH still exists
#   none:DIR      DIR holds no *.tmp.* temporary
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
jamvib=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")  # rows run in $work
src=${2:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}
py=/usr/bin/python3
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_rmaps_base_oversubscribe=1
mpi="mpirun -n 2 --oversubscribe"

in=$dir/in out=$dir/out work=$dir/work
mkdir -p "$in" "$out" "$work"
cp "$src/data/packings/n32-dphi1e-4-seed16.h5" "$in/p.h5"
cp "$in/p.h5" "$in/q.h5"
ln "$in/p.h5" "$in/hard.h5"
ln -s p.h5 "$in/sym.h5"
echo "not an HDF5 file" >"$in/garbage.h5"
# Packings without non-trivial modes: every disk fixed, or every disk a rattler.
$py - "$in" <<'EOF' || fail "cannot write the mode-less packings"
import shutil, sys, h5py, numpy as np
d = sys.argv[1]
for name, field in (("allfixed.h5", "fixed"), ("allrattlers.h5", "rattler")):
    shutil.copy(d + "/p.h5", d + "/" + name)
    with h5py.File(d + "/" + name, "r+") as f:
        g = f["particles/all"]
        n = g["position"].shape[0]
        if field in g: del g[field]
        g.create_dataset(field, data=np.ones(n, dtype=np.int8))
EOF
"$jamvib" model three-disk --output "$in/three.h5" >/dev/null || fail "three-disk model"
mkdir "$in/scene-dir.toml"
echo "a file" >"$in/plain-file"
host=$(hostname | tr './' '__')

# Scenes: a tiny three-disk scene (figures on: the injection row runs the plot script), and
# broken ones.
scene() { local name=$1; shift; printf '%s\n' "$@" >"$in/$name.toml"; }
scene tiny '[scene]' 'name = "tiny"' '[system]' 'kind = "three-disk"' '[modes]' '[output]' 'formats = ["png"]'
scene dotdot '[scene]' 'name = ".."' '[system]' 'kind = "three-disk"' '[modes]'
scene hidden '[scene]' 'name = ".x"' '[system]' 'kind = "three-disk"' '[modes]'
scene fulltypo '[scene]' 'name = "t"' '[system]' 'kind = "three-disk"' '[modes]' '[full.modez]'
scene fullvalue '[scene]' 'name = "t"' '[system]' 'kind = "three-disk"' '[modes]' '[full]' 'points = 3'
scene twoalpha '[scene]' 'name = "t"' '[system]' 'kind = "three-disk"' '[law]' 'alpha = [1.5, 1.5]' '[modes]'
scene badmode '[scene]' 'name = "badmode"' '[system]' 'kind = "three-disk"' '[vibrate]' 'mode = 999' \
  'energies = [1e-12]' 'periods = 4' 'segment_periods = 2' '[output]' 'figures = false'
scene files '[scene]' 'name = "files"' '[system]' 'kind = "files"' 'files = ["cache-p.h5"]' '[modes]' '[output]' \
  'figures = false'
cp "$in/p.h5" "$in/cache-p.h5"

sum_of() { md5sum "$1" | cut -d' ' -f1; }
declare -A before
for f in "$in"/*.h5; do before[$f]=$(sum_of "$f"); done

cases=0
row() {  # row ID STATUS FRAGMENT CHECKS command...
  local id=$1 want=$2 fragment=$3 checks=$4; shift 4
  cases=$((cases + 1))
  (cd "$work" && timeout 60 "$@" >"$dir/out.txt" 2>"$dir/err.txt")
  local got=$?
  [[ $got == "$want" ]] || fail "[$id] '$*' exited $got, expected $want: $(head -c 600 "$dir/err.txt")"
  [[ -z $fragment ]] || grep -qF -- "$fragment" "$dir/err.txt" \
    || fail "[$id] stderr lacks '$fragment': $(head -c 600 "$dir/err.txt")"
  local IFS=','
  for c in $checks; do
    local kind=${c%%:*} arg=${c#*:}
    case $kind in
      same) [[ $(sum_of "$arg") == "${before[$arg]}" ]] || fail "[$id] $arg was changed" ;;
      absent) [[ ! -e $arg && ! -L $arg ]] || fail "[$id] $arg was left behind" ;;
      kept) [[ -e $arg ]] || fail "[$id] $arg was removed" ;;
      noempty) [[ -z $(find "$arg" -type d -empty) ]] || fail "[$id] empty folders left: $(find "$arg" -type d -empty)" ;;
      once) [[ $(grep -cF -- "$arg" "$dir/err.txt") == 1 ]] || fail "[$id] '$arg' not printed once: $(cat "$dir/err.txt")" ;;
      none) [[ -z $(find "$arg" -name '*.tmp.*') ]] || fail "[$id] temporaries left: $(find "$arg" -name '*.tmp.*')" ;;
      -) ;;
      *) fail "[$id] unknown check $kind" ;;
    esac
  done
}

P=$in/p.h5
md="--steps 4000 --segment-periods 2"

# --- 1. data loss: an output that is an input (same path, hard link, symlink, ./) ---
row loss-modes       2 "same file" "same:$P"            "$jamvib" modes "$P" --output "$P"
row loss-hardlink    2 "same file" "same:$P"            "$jamvib" modes "$P" --output "$in/hard.h5"
row loss-symlink     2 "same file" "same:$P,kept:$in/sym.h5" "$jamvib" modes "$P" --output "$in/sym.h5"
row loss-dotpath     2 "same file" "same:$P"            "$jamvib" modes "$P" --output "$in/./p.h5"
row loss-vibrate     2 "same file" "same:$P"            "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 --output "$in/hard.h5"
row loss-sweep       2 "same file" "same:$P,absent:$P.points" "$jamvib" sweep "$P" --mode 1 --output "$P"
row loss-dos         2 "same file" "same:$in/q.h5"      "$jamvib" dos "$P" "$in/q.h5" --output "$in/q.h5"
row loss-pack-from   2 "same file" "same:$P"            "$jamvib" pack --from "$P" --output "$in/sym.h5"
row loss-model-map   2 "same file" "absent:$out/m.h5"   "$jamvib" model three-disk --output "$out/m.h5" --force-map "$out/m.h5"

# --- 2. crashes ---
row crash-allfixed   2 "allfixed.h5" "absent:$out/s.h5,absent:$out/s.h5.points" \
                       "$jamvib" sweep "$in/allfixed.h5" --mode 1 --output "$out/s.h5"
row crash-rattlers   2 "allrattlers.h5" "absent:$out/s.h5,absent:$out/s.h5.points" \
                       "$jamvib" sweep "$in/allrattlers.h5" --mode 1 --output "$out/s.h5"
row crash-bins       2 "--bins"      "absent:$out/d.h5"  "$jamvib" dos "$P" --bins -1 --output "$out/d.h5"
row crash-bins-huge  2 "--bins"      "absent:$out/d.h5"  "$jamvib" dos "$P" --bins 18446744073709551615 --output "$out/d.h5"
# A checkpoint of another run (a shorter D(omega)) is refused, now and at every later resume.
row resume-stage     0 ""            "-"  "$jamvib" sweep "$P" --mode 1 --energies 1e-12:1e-11:2 $md --stop-after 1 \
                       --output "$out/r.h5"
$py - "$out/r.h5.points/point_0.h5" <<'EOF' || fail "cannot shorten the checkpoint"
import sys, h5py
with h5py.File(sys.argv[1], "r+") as f:
    for name in ("omega", "density"):
        v = f[name][:7]
        del f[name]
        f.create_dataset(name, data=v)
EOF
row resume-shape     2 "different lengths" "absent:$out/r.h5" \
                       "$jamvib" sweep "$P" --mode 1 --energies 1e-12:1e-11:2 $md --resume --output "$out/r.h5"
row resume-again     2 "different lengths" "absent:$out/r.h5" \
                       "$jamvib" sweep "$P" --mode 1 --energies 1e-12:1e-11:2 $md --resume --output "$out/r.h5"
rm -rf "$out/r.h5.points"

# --- 3. MPI: a failure on one rank ends every rank, the message is printed once ---
row mpi-dos-bad      2 "garbage.h5" "once:error:,absent:$out/d.h5" $mpi "$jamvib" dos "$P" "$in/garbage.h5" --output "$out/d.h5"
row mpi-dos-bad0     2 "garbage.h5" "once:error:,absent:$out/d.h5" $mpi "$jamvib" dos "$in/garbage.h5" "$P" --output "$out/d.h5"
row mpi-missing      2 "missing.h5" "once:error:" $mpi "$jamvib" modes "$in/missing.h5" --output "$out/m.h5"
row mpi-vibrate      0 ""           "-"           $mpi "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 $md --output "$out/v.h5"
[[ $(grep -c "^wrote" "$dir/out.txt") == 1 && -f $out/v.h5 ]] || fail "[mpi-vibrate] not run exactly once: $(cat "$dir/out.txt")"
row mpi-vibrate-bad  2 "--alpha"    "once:error:" $mpi "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 --alpha -1 --output "$out/v2.h5"
row mpi-pack         0 ""           "-"           $mpi "$jamvib" pack -n 16 --delta-phi 1e-2 --output "$out/pk.h5"
[[ $(grep -c "^wrote" "$dir/out.txt") == 1 ]] || fail "[mpi-pack] not run exactly once: $(cat "$dir/out.txt")"

# --- 4. hangs ---
row hang-bisection   2 "--bisection-tolerance" "absent:$out/s.h5" "$jamvib" sweep "$P" --mode 1 --bisection-tolerance 1e-17 --output "$out/s.h5"
row hang-bisect-nan  2 "--bisection-tolerance" "absent:$out/s.h5" "$jamvib" sweep "$P" --mode 1 --bisection-tolerance nan --output "$out/s.h5"

# --- 5. shell injection: a quote in a path is a name, never code ---
inj="$out/o'; touch INJECTED; echo '"
row inject-run       0 ""           "absent:$work/INJECTED,absent:$out/INJECTED" "$jamvib" run "$in/tiny.toml" --output-dir "$inj"
[[ -s "$inj/tiny.h5" && -s "$inj/tiny.png" ]] || fail "[inject-run] the result or figure under a quoted path is missing"
row space-run        0 ""           "absent:$work/INJECTED" "$jamvib" run "$in/tiny.toml" --output-dir "$out/with space/it's"
[[ -s "$out/with space/it's/tiny.png" ]] || fail "[space-run] no figure under a path with a space and an apostrophe"

# --- 6. invalid values are refused, never replaced by a default or wrapped ---
for v in -1 0 nan; do
  row alpha-vibrate$v  2 "--alpha" "absent:$out/v3.h5" "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 --alpha "$v" --output "$out/v3.h5"
  row alpha-sweep$v    2 "--alpha" "absent:$out/s.h5"  "$jamvib" sweep "$P" --mode 1 --alpha "$v" --output "$out/s.h5"
  row alpha-validate$v 2 "--alpha" "-"                 "$jamvib" validate "$P" --alpha "$v"
done
row halfwidth-neg    2 "--half-width" "absent:$out/m.h5,absent:$out/f.h5" "$jamvib" model three-disk --half-width -1 --force-map "$out/f.h5" --output "$out/m.h5"
row halfwidth-nan    2 "--half-width" "absent:$out/m.h5,absent:$out/f.h5" "$jamvib" model three-disk --half-width nan --force-map "$out/f.h5" --output "$out/m.h5"
row lowest-neg       2 "--lowest"     "absent:$out/m.h5" "$jamvib" modes "$P" --lowest -3 --output "$out/m.h5"
row seed-neg         2 "--seed"       "absent:$out/v3.h5" "$jamvib" vibrate "$P" --random --seed -1 --energy 1e-12 --output "$out/v3.h5"
row stopafter-neg    2 "--stop-after" "absent:$out/s.h5,absent:$out/s.h5.points" "$jamvib" sweep "$P" --mode 1 --stop-after -1 --output "$out/s.h5"
row dos-nan          2 "allrattlers.h5" "absent:$out/d.h5" "$jamvib" dos "$in/allrattlers.h5" --output "$out/d.h5"
row scene-fulltypo   2 "modez"        "-" "$jamvib" plan "$in/fulltypo.toml" --output-dir "$out/plan"
row scene-fullvalue  2 "points"       "-" "$jamvib" plan "$in/fullvalue.toml" --output-dir "$out/plan"
row scene-dotdot     2 "name"         "-" "$jamvib" run "$in/dotdot.toml" --output-dir "$out/dd"
row scene-hidden     2 "name"         "absent:$out/dd" "$jamvib" run "$in/hidden.toml" --output-dir "$out/dd"

# --- 7. bad input exits 2 with a message naming it ---
row huge-n           2 "-n"          "absent:$out/pk2.h5" "$jamvib" pack -n 99999999999999999999 --delta-phi 1e-3 --output "$out/pk2.h5"
row absurd-n         2 "5e7"         "absent:$out/pk2.h5" "$jamvib" pack -n 60000000 --delta-phi 1e-3 --output "$out/pk2.h5"
row unwritable       2 "/proc"       "-"  "$jamvib" modes "$P" --output /proc/jamvib-out.h5
row checkpoints-file 2 "--checkpoints" "absent:$out/s.h5" "$jamvib" sweep "$P" --mode 1 --checkpoints "$in/plain-file" --output "$out/s.h5"
row outdir-file      2 "--output-dir" "-" "$jamvib" run "$in/tiny.toml" --output-dir "$in/plain-file"
row scene-twoalpha   2 "listed twice" "-" "$jamvib" plan "$in/twoalpha.toml" --output-dir "$out/plan"
row petsc-value      2 "abc"         "absent:$out/m.h5" "$jamvib" modes "$P" --solver slepc --lowest 2 -eps_tol abc --output "$out/m.h5"
row absurd-energies  2 "--energies"  "absent:$out/s.h5" "$jamvib" sweep "$P" --mode 1 --energies 1e-12:1e-10:1000000000 --output "$out/s.h5"
row absurd-grid      2 "--grid"      "absent:$out/m.h5" "$jamvib" model three-disk --grid 100000 --force-map "$out/f.h5" --output "$out/m.h5"
row scene-is-dir     2 "is a directory" "-" "$jamvib" plan "$in/scene-dir.toml"
row petsc-unknown    2 "-foo_bar"    "absent:$out/m.h5" "$jamvib" modes "$P" -foo_bar 3 --output "$out/m.h5"
row petsc-unused     2 "-eps_nevv"   "absent:$out/m.h5"  "$jamvib" modes "$P" -eps_nevv 3 --output "$out/m.h5"
# A PETSc flag before the positional file does not swallow it: a viewer option takes only a
# viewer, and no option but -options_file takes an existing file.
row petsc-before-file 0 ""           "kept:$out/pv.h5" "$jamvib" modes -log_view "$P" --lowest 2 --output "$out/pv.h5"
row petsc-viewer-file 0 ""           "kept:$out/pw.h5,kept:$out/log view.txt" "$jamvib" modes -log_view "ascii:$out/log view.txt" "$P" --lowest 2 --solver slepc --output "$out/pw.h5"
row unknown-command  2 "unknown command 'packk'" "once:unknown command" "$jamvib" packk -n 32 --output "$out/x.h5"
row bad-python     2 "JAMVIB_PYTHON" "absent:$out/bp" env "JAMVIB_PYTHON=/nonexistent/py'thon" "$jamvib" run "$in/tiny.toml" --output-dir "$out/bp"
row threads-zero     2 "--threads"   "absent:$out/t0.h5" "$jamvib" pack -n 32 --delta-phi 1e-3 --threads 0 --output "$out/t0.h5"
row threads-word     2 "--threads"   "absent:$out/tw.h5" "$jamvib" pack -n 32 --delta-phi 1e-3 --threads many --output "$out/tw.h5"
row threads-env      2 "JAMVIB_THREADS" "absent:$out/te.h5" env "JAMVIB_THREADS=2x" "$jamvib" pack -n 32 --delta-phi 1e-3 --output "$out/te.h5"
row threads-env-zero 2 "JAMVIB_THREADS" "absent:$out/tz.h5" env "JAMVIB_THREADS=0" "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 --output "$out/tz.h5"
row threads-three   0 ""            "kept:$out/t3.h5" "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 $md --threads 3 --output "$out/t3.h5"
row sweep-nodir      2 "does not exist" "absent:$work/nodir,absent:$out/nodir" "$jamvib" sweep "$P" --mode 1 --output nodir/x.h5

# --- 8. nothing left behind ---
row leftover-points  2 "samples"     "absent:$out/s.h5,absent:$out/s.h5.points" "$jamvib" sweep "$P" --mode 1 --steps 10 --output "$out/s.h5"
row leftover-run     2 "999"         "noempty:$out/bm" "$jamvib" run "$in/badmode.toml" --output-dir "$out/bm"
# A writer killed during its final write leaves .NAME.tmp.HOST.PID.RANDOM; the next writer of
# NAME removes it (PID 2147483646 cannot run: above any pid_max). A live writer's is kept.
touch "$out/.k.h5.tmp.$host.2147483646.1" "$out/.k.h5.tmp.$host.$$.2"
row leftover-tmp     0 ""            "absent:$out/.k.h5.tmp.$host.2147483646.1,kept:$out/.k.h5.tmp.$host.$$.2" \
                       "$jamvib" modes "$P" --output "$out/k.h5"
rm -f "$out/.k.h5.tmp.$host.$$.2"
row leftover-none    0 ""            "none:$out" "$jamvib" modes "$P" --output "$out/k.h5"

# --- 9. the scene cache is keyed on the packing's content, not its file's bytes ---
row cache-first      0 ""            "-" "$jamvib" run "$in/files.toml" --output-dir "$out/files" --json
# Rewrite the packing with identical data but other bytes (another creation order and time).
$py - "$in/cache-p.h5" <<'EOF' || fail "cannot rewrite the packing"
import sys, time, h5py
path = sys.argv[1]
items = {}
with h5py.File(path, "r") as f:
    # Object references (connectivity@particles_group) are kept as the name they point to.
    attrs_of = lambda o: {k: ("ref", f[v].name) if isinstance(v, h5py.Reference) else v for k, v in o.attrs.items()}
    f.visititems(lambda n, o: items.__setitem__(n, (o[()] if isinstance(o, h5py.Dataset) else None, attrs_of(o))))
    root = dict(f.attrs)
time.sleep(1.1)
with h5py.File(path, "w", track_order=False) as f:
    for k, v in root.items(): f.attrs[k] = v
    for name in sorted(items, reverse=True):
        data, _ = items[name]
        f.require_group(name) if data is None else f.create_dataset(name, data=data)
    for name, (_, attrs) in items.items():
        for k, v in attrs.items():
            f[name].attrs[k] = f[v[1]].ref if isinstance(v, tuple) and v[0] == "ref" else v
EOF
cmp -s "$in/cache-p.h5" "$in/p.h5" && fail "[cache] the rewritten packing is byte-identical (test is void)"
row cache-again      0 ""            "-" "$jamvib" plan "$in/files.toml" --output-dir "$out/files" --json
grep -q '"to_run":0' "$dir/out.txt" || fail "[cache] identical packing data not recognized: $(cat "$dir/out.txt")"

# --- 10. a run ended by a signal leaves no temporary (kill -9 cannot be caught: the next
# writer of the name removes that one, row leftover-* above) ---
for sig in INT TERM HUP; do
  cases=$((cases + 1))
  mkdir -p "$out/sig $sig"
  "$jamvib" vibrate "$P" --mode 1 --energy 1e-12 --steps 1000000000 --observe none \
    --output "$out/sig $sig/v.h5" >/dev/null 2>&1 &
  pid=$!
  for _ in $(seq 100); do
    [[ -n $(find "$out/sig $sig" -name '*.tmp.*') ]] && break
    sleep 0.1
  done
  [[ -n $(find "$out/sig $sig" -name '*.tmp.*') ]] || fail "[signal-$sig] no temporary appeared"
  kill -"$sig" "$pid"
  wait "$pid"
  got=$?
  want=$((128 + $(kill -l "$sig")))
  [[ $got == "$want" ]] || fail "[signal-$sig] exited $got, expected $want (ended by the signal)"
  [[ -z $(ls -A "$out/sig $sig") ]] || fail "[signal-$sig] left: $(ls -A "$out/sig $sig")"
done

for f in "$in"/p.h5 "$in"/q.h5; do [[ $(sum_of "$f") == "${before[$f]}" ]] || fail "$f was changed"; done
echo "hostile: $cases cases passed"
