#!/usr/bin/env python3
"""Read a qsfv run file (qsfv-run/2) in Python: every dataset with its column names and units.

    python3 examples/read_run.py qsfv-out/sls-figure8.h5

Needs h5py (Debian: python3-h5py); with pandas installed, each table becomes a DataFrame whose
columns are "name [unit]" and whose index is t [s].
"""
import sys

import h5py
import numpy as np


def text(value):
    """An HDF5 string attribute as str (h5py returns bytes for fixed-length strings)."""
    return value.decode() if isinstance(value, bytes) else str(value)


def table(f, name):
    """(columns, data): the N x k dataset `name` with "name [unit]" per column (row-major, time first)."""
    d = f[name]
    names = text(d.attrs["names"]).split(",")
    units = text(d.attrs["units"]).split(",")
    data = np.asarray(d)
    if data.ndim == 1:
        data = data[:, None]
    return [f"{n} [{u}]" for n, u in zip(names, units)], data


def main(path):
    with h5py.File(path, "r") as f:
        print(f"{path}: {text(f.attrs['format'])}, model {text(f.attrs['model'])}, scenario {text(f.attrs['scenario'])}")
        t = np.asarray(f["/t"])
        for name in ("/x", "/u", "/y", "/yd"):
            columns, data = table(f, name)
            print(f"{name}: {data.shape[0]} x {data.shape[1]}: {', '.join(columns)}")
            print(f"{name} at t = {t[-1]:.17g}: " + " ".join(f"{v:.17g}" for v in data[-1]))
        try:
            import pandas as pd  # optional
        except ImportError:
            return
        columns, data = table(f, "/y")
        frame = pd.DataFrame(data, columns=columns, index=pd.Index(t, name="t [s]"))
        print(frame.tail(3))


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
