#!/usr/bin/python3
"""Reads a value table exported by `hhadp train` (DIR/value_table.h5) and prints its
metadata, its axes with units and bin edges, and a few learned values.

Uses Debian's python3-h5py and python3-numpy (run it with /usr/bin/python3):

    /usr/bin/python3 examples/read_table.py runs/case1/value_table.h5 [--cells 5]

Layout (docs/LEARNING.md "Table files"): root attributes (format, scenario_hash,
algorithm, cells, ...), datasets cell (u64), value (f64, N^2), visits (u32) for the
visited cells, and one dataset per axis under axes/ holding its bin edges with the
attributes unit, feature and bins. Cells are mixed-radix, last axis fastest.
"""
import argparse
import sys

import h5py
import numpy as np


def attr_text(value):
    return value.decode() if isinstance(value, bytes) else value


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("table", help="value_table.h5 written by hhadp train / export")
    parser.add_argument("--cells", type=int, default=5, help="most visited cells to print")
    args = parser.parse_args()

    with h5py.File(args.table, "r") as f:
        meta = {k: attr_text(v) for k, v in f.attrs.items()}
        if meta.get("format") != "hhadp-value-table":
            sys.exit(f"{args.table}: not an hhadp value table (format={meta.get('format')})")
        print(f"scenario   {meta['scenario_name']} (hash {str(meta['scenario_hash'])[:12]})")
        print(f"algorithm  {meta['algorithm']}, iterations {meta['iterations']}, "
              f"cells {meta['cells']}, value unit {meta.get('value_unit', 'N^2')}")

        names = sorted(f["axes"].keys())  # NN_name: in table order
        axes = []
        for key in names:
            ds = f["axes"][key]
            edges = np.asarray(ds[...], dtype=float)
            unit = attr_text(ds.attrs["unit"])
            bins = int(ds.attrs["bins"])
            feature = attr_text(ds.attrs["feature"])
            axes.append((key.split("_", 1)[1], unit, bins, edges))
            shown = ", ".join(f"{e:g}" for e in edges[:4])
            more = ", ..." if len(edges) > 4 else ""
            print(f"axis       {key.split('_', 1)[1]:<10} feature {feature:<8} unit {unit:<6} "
                  f"bins {bins:<5} edges [{shown}{more}]")

        cell = np.asarray(f["cell"][...], dtype=np.uint64)
        value = np.asarray(f["value"][...], dtype=float)
        visits = np.asarray(f["visits"][...], dtype=np.uint32)
        print(f"visited    {len(cell)} cells, value range [{value.min() * 1e-6:.6g}, "
              f"{value.max() * 1e-6:.6g}] kN^2, visits total {int(visits.sum())}")

        action_count = int(meta.get("action_count", 1))
        radix = [b for (_, _, b, _) in axes]
        order = np.argsort(-visits.astype(np.int64), kind="stable")[: args.cells]
        for i in order:
            c = int(cell[i])
            action = None
            if meta["algorithm"] == "qlearning":
                c, action = divmod(c, action_count)
            bins = []
            for b in reversed(radix):
                c, r = divmod(c, b)
                bins.append(r)
            bins.reverse()
            where = ", ".join(f"{n}={edges[k]:g} {u}" for (n, u, _, edges), k in zip(axes, bins))
            extra = f", action {action}" if action is not None else ""
            print(f"value      {value[i] * 1e-6:12.6g} kN^2  visits {int(visits[i]):6d}  "
                  f"[{where}{extra}]")


if __name__ == "__main__":
    main()
