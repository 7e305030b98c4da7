#!/usr/bin/env bash
# Hostile packing files (issue 25, the reading half): every case must exit with the given
# status, print exactly one line on stderr containing the given fragment, print nothing on
# stdout, and leave no output (nor temporary) file behind. The broken files are the corpus
# of the packing-reader fuzz driver (tests/fuzz/corpus, made by tests/fuzz/make_corpus.py);
# a FIFO, a directory, a device and an unreadable file are made here.
set -u
jamvib=$1
src=$2
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"  # $dir, fail
corpus=$src/tests/fuzz/corpus

# Files the reader must refuse for what they are, not for what HDF5 makes of them.
mkdir -m 777 "$dir/pub"
chmod 711 "$dir"
mkfifo "$dir/pub/fifo.h5"
mkdir "$dir/pub/directory.h5"
cp "$corpus/valid-n8.h5" "$dir/pub/locked.h5"
chmod 000 "$dir/pub/locked.h5"
# Root reads any file: the permission case runs as nobody.
as_reader=()
[[ $(id -u) == 0 ]] && as_reader=(setpriv --reuid=65534 --regid=65534 --clear-groups env HOME=/tmp)

# description | status | stderr fragment | command (@J@ jamvib, @C@ corpus, @D@ scratch, @O@ output)
cases=$(cat <<'TABLE'
FIFO as a packing                | 2 | fifo.h5: is a FIFO, not a regular file | @J@ info @D@/pub/fifo.h5
FIFO as a packing, modes         | 2 | is a FIFO, not a regular file | @J@ modes @D@/pub/fifo.h5 --output @O@
directory as a packing           | 2 | directory.h5: is a directory | @J@ info @D@/pub/directory.h5
device as a packing              | 2 | /dev/zero: is a device, not a regular file | @J@ info /dev/zero
permission denied                | 2 | locked.h5: cannot open: Permission denied | @R@ @J@ info @D@/pub/locked.h5
not HDF5                         | 2 | text.h5: not an HDF5 file | @J@ info @C@/text.h5
truncated                        | 2 | truncated.h5: cannot open as HDF5 | @J@ info @C@/truncated.h5
2e8 disks declared, not stored   | 2 | /particles/all/position declares shape [200000000, 2] | @J@ info @C@/claims-2e8-disks.h5
2e8 disks, modes                 | 2 | but the file stores 0 bytes of it | @J@ modes @C@/claims-2e8-disks.h5 --output @O@
box edge of 1e-3                 | 2 | the disks cover phi = 1.85982e+07 | @J@ info @C@/box-tiny.h5
box edge of 1e-3, sweep          | 2 | the disks cover phi = 1.85982e+07 | @J@ sweep @C@/box-tiny.h5 --output @O@
box edge below the disks         | 2 | /particles/all/box/edges[0] is 0.3, below half the largest diameter 1.4 | @J@ info @C@/box-thin.h5
disks piled up                   | 2 | piles disks on top of each other | @J@ info @C@/disks-piled.h5
phi = 178                        | 2 | the disks cover phi = 178 | @J@ info @C@/phi-178.h5
sheared box                      | 2 | /particles/all/box/edges has off-diagonal entries 0.5, 0 | @J@ info @C@/box-sheared.h5
diameter 1e-300                  | 2 | /particles/all/diameter of particle 2 is 1e-300 | @J@ info @C@/diameter-1e-300.h5
position 1e300                   | 2 | /particles/all/position of particle 2 has coordinate 1 = 1e+300 | @J@ info @C@/position-1e300.h5
position NaN                     | 2 | /particles/all/position of particle 2 is NaN or infinite | @J@ info @C@/position-nan.h5
position inf, vibrate            | 2 | /particles/all/position of particle 2 is NaN or infinite | @J@ vibrate @C@/position-inf.h5 --energy 1e-12 --output @O@
diameter count                   | 2 | /particles/all/diameter has shape [17], expected [16] | @J@ info @C@/diameter-count.h5
duplicated contact               | 2 | more times than it has images in contact | @J@ info @C@/contacts-duplicated.h5
duplicated contact, double modes | 2 | more times than it has images in contact | @J@ modes @C@/contacts-duplicated.h5 --sides double --output @O@
non-touching contact             | 2 | which do not touch | @J@ info @C@/contacts-nontouching.h5
half the contacts missing        | 2 | /connectivity/contacts misses the contact | @J@ info @C@/contacts-half-missing.h5
half missing, double modes       | 2 | /connectivity/contacts misses the contact | @J@ modes @C@/contacts-half-missing.h5 --sides double --lowest 2 --output @O@
contact index out of range       | 2 | /connectivity/contacts has an invalid pair (0, 99) | @J@ info @C@/contacts-out-of-range.h5
rattler flag 7                   | 2 | /particles/all/rattler of particle 3 is 7, not 0 or 1 | @J@ info @C@/rattler-7.h5
rattler flag -1                  | 2 | /particles/all/rattler of particle 3 is -1, not 0 or 1 | @J@ info @C@/rattler-minus1.h5
rattler flag 256 (int64)         | 2 | /particles/all/rattler of particle 3 is 256 | @J@ info @C@/rattler-256.h5
all rattlers, dos                | 2 | but the contact network makes it no rattler | @J@ dos @C@/rattler-all-ones.h5 --output @O@
fixed flag 2                     | 2 | /particles/all/fixed of particle 0 is 2, not 0 or 1 | @J@ info @C@/fixed-2.h5
external link                    | 2 | /particles/all/diameter is a link to another file | @J@ info @C@/external-link.h5
external storage                 | 2 | /particles/all/diameter is stored in external files | @J@ info @C@/external-storage.h5
parameters phi                   | 2 | /parameters@phi is 0.5 but the disks cover phi = 0.8 | @J@ info @C@/param-phi.h5
parameters delta_phi, validate   | 2 | /parameters@delta_phi is 0.05 but phi - phi_j | @J@ validate @C@/param-delta-phi.h5
parameters diameter_ratio, pack  | 2 | /parameters@diameter_ratio is 2 but the diameters are 1 and 1.4 | @J@ pack --from @C@/param-diameter-ratio.h5 --alpha 1.5 --output @O@
parameters seed -1.5             | 2 | /parameters@seed is -1.5, not a non-negative integer | @J@ info @C@/param-seed-negative.h5
parameters sides                 | 2 | /parameters@sides: expected 'single' or 'double', got 'triple' | @J@ info @C@/param-sides.h5
valid packing                    | 0 | | @J@ info @C@/valid-n16.h5
valid three-disk model           | 0 | | @J@ info @C@/valid-three-disk.h5
valid foreign file               | 0 | | @J@ info @C@/valid-foreign.h5
TABLE
)

count=0
while IFS='|' read -r what want fragment command; do
  what=${what%"${what##*[![:space:]]}"}
  want=${want//[[:space:]]/}
  fragment=${fragment#"${fragment%%[![:space:]]*}"}
  fragment=${fragment%"${fragment##*[![:space:]]}"}
  read -r -a words <<<"$command"
  argv=()
  for w in "${words[@]}"; do
    case $w in
      @R@) argv+=("${as_reader[@]}") ;;
      *) w=${w//@J@/$jamvib}; w=${w//@C@/$corpus}; w=${w//@D@/$dir}; w=${w//@O@/$dir/out.h5}; argv+=("$w") ;;
    esac
  done
  timeout 60 "${argv[@]}" >"$dir/stdout" 2>"$dir/stderr"
  got=$?
  [[ $got == "$want" ]] || fail "$what: exited $got, expected $want: $(cat "$dir/stderr")"
  if [[ $want != 0 ]]; then
    [[ $(wc -l <"$dir/stderr") == 1 ]] || fail "$what: expected one line on stderr, got: $(cat "$dir/stderr")"
    grep -qF -- "$fragment" "$dir/stderr" || fail "$what: stderr lacks '$fragment': $(cat "$dir/stderr")"
    [[ ! -s $dir/stdout ]] || fail "$what: printed on stdout: $(cat "$dir/stdout")"
    leftovers=$(find "$dir" -maxdepth 1 -name '*out.h5*')
    [[ -z $leftovers ]] || fail "$what: left $leftovers"
  fi
  count=$((count + 1))
done <<<"$cases"
echo "hostile_files: $count cases passed"
