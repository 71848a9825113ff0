#!/usr/bin/env python3
"""Plots forward_dynamics cost against the number of axles from criterion's results.

Usage: python benches/scripts/plot_scaling.py [CRITERION_DIR] [OUT_PNG]
(defaults: target/criterion, docs/forward_dynamics_scaling.png). Needs matplotlib.
"""
import json
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

root = pathlib.Path(sys.argv[1] if len(sys.argv) > 1 else "target/criterion")
out = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else "docs/forward_dynamics_scaling.png")
series = {}
for est in root.rglob("new/estimates.json"):
    meta = json.loads((est.parent / "benchmark.json").read_text())
    parts = meta["full_id"].split("/")
    if len(parts) != 4 or parts[0] != "forward_dynamics":
        continue
    _, suspension, method, n = parts
    median_us = json.loads(est.read_text())["median"]["point_estimate"] * 1e-3
    series.setdefault(f"{method}, {suspension}", []).append((int(n), median_us))

fig, ax = plt.subplots(figsize=(6.4, 4.2))
for label in sorted(series):
    pts = sorted(series[label])
    style = "-o" if label.startswith("structured") else "--s"
    ax.plot([p[0] for p in pts], [p[1] for p in pts], style, label=label)
ns = [1, 64]
ref = dict(sorted(series.get("structured, two_stage", [])))
if 2 in ref:
    ax.plot([2, 64], [ref[2], ref[2] * 32], ":", color="grey", label="linear from n = 2")
ax.set_xscale("log", base=2)
ax.set_yscale("log")
ax.set_xlabel("axles n")
ax.set_ylabel("forward_dynamics, median [µs]")
ax.set_title("One right-hand side: structured O(n) vs dense (faer)")
ax.grid(True, which="both", alpha=0.3)
ax.legend(fontsize=8)
fig.tight_layout()
out.parent.mkdir(parents=True, exist_ok=True)
fig.savefig(out, dpi=120)
print(f"wrote {out}")
