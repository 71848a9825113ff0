#!/usr/bin/env python3
"""Prints the criterion medians under target/criterion as `id median` lines (seconds)."""
import json, pathlib, sys
root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "target/criterion")
for est in sorted(root.rglob("new/estimates.json")):
    bench = est.parent.parent
    meta = json.loads((est.parent / "benchmark.json").read_text())
    med = json.loads(est.read_text())["median"]["point_estimate"] * 1e-9
    print(f"{meta['full_id']}\t{med:.6e}")
