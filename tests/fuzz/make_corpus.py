#!/usr/bin/env python3
"""Regenerates tests/fuzz/corpus: seed files for the packing-reader fuzz driver and the
hostile-file CLI cases (tests/cli/hostile_files.sh).

    /usr/bin/python3 tests/fuzz/make_corpus.py build/release/bin/jamvib

valid-*.h5 must load; every other file is broken in one named way and must be refused with
exit status 2 and one message. Each broken file is a valid one with one edit, so a refusal
names exactly that edit.
"""
import os
import shutil
import subprocess
import sys

import h5py
import numpy as np

jamvib = sys.argv[1]
out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")
os.makedirs(out, exist_ok=True)
for name in os.listdir(out):
    if name.endswith(".h5") or name.endswith(".bin"):
        os.remove(os.path.join(out, name))


def path(name):
    return os.path.join(out, name)


def run(*args):
    subprocess.run([jamvib, *args], check=True, stdout=subprocess.DEVNULL)


# Valid seeds: two small jammed packings, the three-disk model (open box, fixed disks,
# double-sided) and a minimal file as another program would write it.
run("pack", "-n", "8", "--delta-phi", "1e-3", "--seed", "3", "--output", path("valid-n8.h5"))
run("pack", "-n", "16", "--delta-phi", "1e-2", "--seed", "5", "--output", path("valid-n16.h5"))
run("model", "three-disk", "--sides", "double", "--output", path("valid-three-disk.h5"))
with h5py.File(path("valid-n16.h5"), "r") as src, h5py.File(path("valid-foreign.h5"), "w") as f:
    f["/particles/all/position"] = src["/particles/all/position"][()]
    f["/particles/all/diameter"] = src["/particles/all/diameter"][()]
    f["/particles/all/box/edges"] = src["/particles/all/box/edges"][()]
    f["/particles/all/box"].attrs["boundary"] = np.array([b"periodic", b"periodic"])


def broken(name, edit, base="valid-n16.h5"):
    shutil.copyfile(path(base), path(name))
    with h5py.File(path(name), "r+") as f:
        edit(f)


def replace(f, dataset, value, **kw):
    del f[dataset]
    f.create_dataset(dataset, data=value, **kw)


def contacts(f):
    return f["/connectivity/contacts"][()]


def far_pair(f):
    x = f["/particles/all/position"][()]
    c = set(map(tuple, contacts(f)))
    for j in range(1, len(x)):
        if (0, j) not in c and np.hypot(*(x[0] - x[j])) > 2:
            return [0, j]


P, D, E = "/particles/all/position", "/particles/all/diameter", "/particles/all/box/edges"
R, C, A = "/particles/all/rattler", "/connectivity/contacts", "/parameters"

# Contact lists that contradict the geometry.
broken("contacts-duplicated.h5", lambda f: replace(f, C, np.vstack([contacts(f), contacts(f)[:1]])))
broken("contacts-nontouching.h5", lambda f: replace(f, C, np.vstack([contacts(f), [far_pair(f)]])))
broken("contacts-half-missing.h5", lambda f: replace(f, C, contacts(f)[::2]))
broken("contacts-out-of-range.h5", lambda f: replace(f, C, np.vstack([contacts(f), [[0, 99]]])))
# Flags.
broken("rattler-7.h5", lambda f: replace(f, R, np.where(np.arange(16) == 3, 7, f[R][()]).astype(np.int8)))
broken("rattler-minus1.h5", lambda f: replace(f, R, np.where(np.arange(16) == 3, -1, f[R][()]).astype(np.int8)))
broken("rattler-all-ones.h5", lambda f: replace(f, R, np.ones(16, dtype=np.int8)))
broken("rattler-256.h5", lambda f: replace(f, R, np.where(np.arange(16) == 3, 256, 0).astype(np.int64)))
broken("fixed-2.h5", lambda f: f.create_dataset("/particles/all/fixed", data=np.full(16, 2, dtype=np.int8)))
# Geometry.
def phi(f):
    return np.pi / 4 * np.sum(f[D][()] ** 2) / np.prod(f[E][()])


broken("phi-178.h5", lambda f: replace(f, E, f[E][()] * np.sqrt(phi(f) / 178)))
broken("box-tiny.h5", lambda f: replace(f, E, np.array([1e-3, 1e-3])))
broken("box-thin.h5", lambda f: replace(f, E, np.array([0.3, 200.0])))
broken("box-sheared.h5", lambda f: replace(f, E, np.array([[f[E][0], 0.5], [0.0, f[E][1]]])))
broken("diameter-1e-300.h5", lambda f: replace(f, D, np.where(np.arange(16) == 2, 1e-300, f[D][()])))
broken("position-1e300.h5", lambda f: replace(f, P, np.where(np.arange(32).reshape(16, 2) == 5, 1e300, f[P][()])))
broken("position-nan.h5", lambda f: replace(f, P, np.where(np.arange(32).reshape(16, 2) == 5, np.nan, f[P][()])))
broken("position-inf.h5", lambda f: replace(f, P, np.where(np.arange(32).reshape(16, 2) == 5, np.inf, f[P][()])))


def pile(f):
    # 3000 distinct disks inside a 0.01-wide square of a box that holds them at phi = 0.1.
    n = 3000
    rng = np.random.default_rng(1)
    for name in (P, D, R, C, "/particles/all/mass", "/particles/all/species"):
        del f[name]
    f[P] = 1.0 + 0.01 * rng.random((n, 2))
    f[D] = np.ones(n)
    replace(f, E, np.full(2, np.sqrt(n * np.pi / 4 / 0.1)))
    for k in list(f[A].attrs):
        del f[A].attrs[k]


broken("disks-piled.h5", pile)
# Sizes that the file does not store: 2e8 disks declared in chunked datasets with no chunk
# written (a few KB on disk, 4.8 GB if read).
def claims(f):
    for name in (P, D, R, C, "/particles/all/mass", "/particles/all/species"):
        del f[name]
    f.create_dataset(P, shape=(200_000_000, 2), dtype="f8", chunks=(65536, 2))
    f.create_dataset(D, shape=(200_000_000,), dtype="f8", chunks=(65536,))


broken("claims-2e8-disks.h5", claims)
broken("diameter-count.h5", lambda f: replace(f, D, np.ones(17)))
broken("external-link.h5", lambda f: (f.__delitem__(D), f.__setitem__(D, h5py.ExternalLink("valid-n16.h5", D))))
broken("external-storage.h5", lambda f: replace(f, D, None, shape=(16,), dtype="f8", external=[("missing.bin", 0, 128)]))
# /parameters that contradict the geometry they describe.
broken("param-phi.h5", lambda f: f[A].attrs.__setitem__("phi", 0.5))
broken("param-delta-phi.h5", lambda f: f[A].attrs.__setitem__("delta_phi", 0.05))
broken("param-diameter-ratio.h5", lambda f: f[A].attrs.__setitem__("diameter_ratio", 2.0))
broken("param-seed-negative.h5", lambda f: f[A].attrs.__setitem__("seed", -1.5))
broken("param-sides.h5", lambda f: f[A].attrs.__setitem__("sides", b"triple"))
# Not HDF5 at all, and a truncated file.
with open(path("text.h5"), "w") as f:
    f.write("not an HDF5 file\n")
with open(path("valid-n16.h5"), "rb") as src, open(path("truncated.h5"), "wb") as f:
    f.write(src.read()[:3000])
