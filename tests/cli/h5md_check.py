"""An H5MD 1.1 structure check written from the specification, independent of jamvib's writer
(used by tests/cli/h5md.sh): python3 h5md_check.py [--author NAME] [--commit C] FILE...

Checks /h5md (version [1, 1]; author@name; creator@name and @version, carrying the commit),
the units module, a `unit` attribute (scalar fixed-length ASCII string of the units module's
grammar, from jamvib's vocabulary) on every floating-point dataset, /particles/* (box with
dimension, boundary and edges; time-dependent elements with value/step/time of one length,
integer steps, float times with a unit) and /connectivity/*@particles_group (an object
reference to a particles group). Exit status 1 with every problem listed."""
import re
import sys

import h5py
import numpy as np

# The symbols of data/README.md ("Units"); "s" for wall-clock seconds.
SYMBOLS = {"sigma_s", "epsilon", "m_s", "tau", "s"}
FACTOR = re.compile(r"^([A-Za-z_]+)([+-][1-9][0-9]*)?$")
NUMBER = re.compile(r"^[0-9]+(\.[0-9]+)?([eE][+-]?[0-9]+)?$")


def unit_ok(text):
    parts = text.split(" ")
    seen = set()
    for k, p in enumerate(parts):
        if NUMBER.match(p):
            if k != 0:
                return False  # at most one number, first
            continue
        m = FACTOR.match(p)
        if not m or m.group(1) not in SYMBOLS or m.group(1) in seen:
            return False
        seen.add(m.group(1))
    return bool(parts)


def string_attr(obj, name, problems, where):
    if name not in obj.attrs:
        problems.append(f"{where}: missing attribute {name}")
        return None
    v = obj.attrs[name]
    if isinstance(v, bytes):
        v = v.decode("ascii")
    if not isinstance(v, str):
        problems.append(f"{where}@{name}: not a string ({type(v).__name__})")
        return None
    return v


def check_unit(ds, problems):
    raw = ds.attrs.get("unit")
    if raw is None:
        problems.append(f"{ds.name}: floating-point dataset without a unit attribute")
        return
    aid = ds.attrs.get_id("unit")
    t = aid.get_type()
    if not isinstance(t, h5py.h5t.TypeStringID) or t.is_variable_str() or aid.get_space().get_simple_extent_type() != h5py.h5s.SCALAR:
        problems.append(f"{ds.name}@unit: not a scalar fixed-length string")
    text = raw.decode("ascii") if isinstance(raw, bytes) else str(raw)
    if not unit_ok(text):
        problems.append(f"{ds.name}@unit: '{text}' is no unit string of the vocabulary")


def check_particles(f, problems):
    for name, group in f["/particles"].items():
        where = f"/particles/{name}"
        box = group.get("box")
        if not isinstance(box, h5py.Group):
            problems.append(f"{where}: no box group")
        else:
            dim = box.attrs.get("dimension")
            if dim is None or int(dim) != 2:
                problems.append(f"{where}/box@dimension: {dim!r}, expected 2")
            b = [x.decode() if isinstance(x, bytes) else x for x in np.atleast_1d(box.attrs.get("boundary", []))]
            if len(b) != 2 or any(x not in ("periodic", "none") for x in b):
                problems.append(f"{where}/box@boundary: {b!r}")
            edges = box.get("edges")
            if "periodic" in b and edges is None:
                problems.append(f"{where}/box: periodic without edges")
            if isinstance(edges, h5py.Dataset) and edges.shape not in ((2,), (2, 2)):
                problems.append(f"{where}/box/edges: shape {edges.shape}")
        n = None
        for key, el in group.items():
            if key == "box":
                continue
            if isinstance(el, h5py.Group):  # a time-dependent element
                for part in ("value", "step"):
                    if part not in el:
                        problems.append(f"{where}/{key}: no {part}")
                if "value" not in el or "step" not in el:
                    continue
                frames = el["value"].shape[0]
                if el["step"].shape != (frames,) or el["step"].dtype.kind not in "iu":
                    problems.append(f"{where}/{key}/step: shape {el['step'].shape} or type {el['step'].dtype}")
                if "time" in el:
                    if el["time"].shape != (frames,) or el["time"].dtype.kind != "f":
                        problems.append(f"{where}/{key}/time: shape {el['time'].shape} or type {el['time'].dtype}")
                    if frames and np.any(np.diff(el["step"][()]) <= 0):
                        problems.append(f"{where}/{key}/step: not increasing")
                count = el["value"].shape[1] if el["value"].ndim > 1 else None
            else:
                count = el.shape[0] if el.ndim else None
            if count is not None and key in ("position", "velocity", "mass", "species", "diameter"):
                if n is not None and count != n:
                    problems.append(f"{where}/{key}: {count} particles, others {n}")
                n = count


def check_connectivity(f, problems):
    for name, ds in f["/connectivity"].items():
        ref = ds.attrs.get("particles_group")
        if not isinstance(ref, h5py.Reference) or ds.attrs.get_id("particles_group").get_type().get_class() != h5py.h5t.REFERENCE:
            problems.append(f"{ds.name}@particles_group: not an object reference ({type(ref).__name__})")
            continue
        target = f[ref]
        if not isinstance(target, h5py.Group) or not target.name.startswith("/particles/"):
            problems.append(f"{ds.name}@particles_group: refers to {target.name}, not a particles group")


def check(path, author, commit):
    problems = []
    with h5py.File(path, "r") as f:
        h = f.get("/h5md")
        if not isinstance(h, h5py.Group):
            return [f"{path}: no /h5md group"]
        v = h.attrs.get("version")
        if v is None or list(np.asarray(v)) != [1, 1] or np.asarray(v).dtype.kind not in "iu":
            problems.append(f"/h5md@version: {v!r}, expected integer [1, 1]")
        name = string_attr(h["author"], "name", problems, "/h5md/author") if "author" in h else None
        if name is None:
            problems.append("/h5md/author@name missing")
        elif author is not None and name != author:
            problems.append(f"/h5md/author@name: '{name}', expected '{author}'")
        if "creator" not in h:
            problems.append("/h5md/creator missing")
        else:
            if string_attr(h["creator"], "name", problems, "/h5md/creator") != "jamvib":
                problems.append("/h5md/creator@name is not jamvib")
            ver = string_attr(h["creator"], "version", problems, "/h5md/creator") or ""
            if commit is not None and commit not in ver:
                problems.append(f"/h5md/creator@version '{ver}' does not carry the commit {commit}")
        units = h.get("modules/units")
        if not isinstance(units, h5py.Group) or "system" not in units.attrs or "version" not in units.attrs:
            problems.append("/h5md/modules/units: missing, or without version and system")

        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind == "f":
                check_unit(obj, problems)

        f.visititems(visit)
        if "particles" in f:
            check_particles(f, problems)
        if "connectivity" in f:
            check_connectivity(f, problems)
    return [f"{path}: {p}" for p in problems]


def main(argv):
    author = commit = None
    files = []
    it = iter(argv)
    for a in it:
        if a == "--author":
            author = next(it)
        elif a == "--commit":
            commit = next(it)
        else:
            files.append(a)
    problems = [p for path in files for p in check(path, author, commit)]
    for p in problems:
        print(p)
    return 1 if problems or not files else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
