#!/usr/bin/python3
"""What a user would otherwise run on the same matrices as jamvib-bench-spectrum:
numpy.linalg.eigh (all modes + vectors) and scipy.sparse.linalg.eigsh shift-invert (lowest K).
Prints one JSON object: seconds and eigenvalue ranges."""
import json
import sys
import time

import h5py
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as sla


def load(path):
    with h5py.File(path, "r") as f:
        m = int(f.attrs["m"])
        k = sp.coo_matrix((f["value"][()], (f["row"][()].astype(int), f["col"][()].astype(int))), shape=(m, m))
    return k.tocsc()


def main():
    mode, path = sys.argv[1], sys.argv[2]
    k = load(path)
    if mode == "eigh":
        dense = k.toarray()
        t0 = time.perf_counter()
        w, v = np.linalg.eigh(dense)
        sec = time.perf_counter() - t0
        print(json.dumps({"tool": "numpy.linalg.eigh", "rows": k.shape[0], "seconds": sec, "k_max": float(w[-1])}))
    else:
        count = int(sys.argv[3])
        bound = float(abs(k).sum(axis=1).max())
        t0 = time.perf_counter()
        # Same target as jamvib: just below 0, two extra modes for the translations.
        w, v = sla.eigsh(k, k=count + 2, sigma=-1e-9 * bound, which="LM")
        sec = time.perf_counter() - t0
        w = np.sort(w)
        print(json.dumps({"tool": "scipy.sparse.linalg.eigsh(sigma)", "rows": k.shape[0], "seconds": sec,
                          "lowest_nontrivial": float(w[2]), "highest": float(w[-1])}))


if __name__ == "__main__":
    main()
