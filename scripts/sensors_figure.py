#!/usr/bin/env python3
"""Odometry drift on gravel vs ice, for docs/sensors.md.

Usage: sensors_figure.py [FIGURE]   (default: docs/sensors_odometry_drift.png)

Runs the paper's turn (scenario presets paper-case1, loose gravel, and paper-case2, ice) and the
twist-driven square (square-gravel, square-ice) with 4096-tick encoders at 100 Hz and the wheel
odometry on them (track width and wheel radius of the robot, ICR factor 1), prints the final
position and heading errors quoted in docs/sensors.md, and draws the true and odometry paths
and the position error against time.
"""

import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import naxle  # noqa: E402

SENSORS = [
    {"kind": "encoders", "name": "enc", "rate": 100.0, "ticks_per_rev": 4096},
    {"kind": "odometry", "name": "odo", "encoders": "enc"},
]


def drift(preset):
    odo = naxle.scenario(preset).run(sensors=SENSORS).sensors["odo"]
    pose, truth = odo["pose"], odo["truth"]["pose"]
    error = np.hypot(pose[:, 0] - truth[:, 0], pose[:, 1] - truth[:, 1])
    travelled = np.sum(np.hypot(np.diff(truth[:, 0]), np.diff(truth[:, 1])))
    return odo["t"], pose, truth, error, travelled


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "docs/sensors_odometry_drift.png"
    pairs = [("paper-case1", "paper-case2"), ("square-gravel", "square-ice")]
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    print("| scenario | path length [m] | final position error [m] | relative | final heading error [rad] |")
    print("|---|---|---|---|---|")
    for row, pair in zip(axes, pairs):
        for preset, color in zip(pair, ["tab:brown", "tab:blue"]):
            t, pose, truth, error, travelled = drift(preset)
            yaw_error = abs(pose[-1, 2] - truth[-1, 2])
            print(f"| {preset} | {travelled:.2f} | {error[-1]:.3f} | {error[-1] / travelled:.1%} "
                  f"| {yaw_error:.2f} |")
            row[0].plot(truth[:, 0], truth[:, 1], color=color, label=f"{preset} true")
            row[0].plot(pose[:, 0], pose[:, 1], "--", color=color, label=f"{preset} odometry")
            row[1].plot(t, error, color=color, label=preset)
        row[0].set_xlabel("x [m]")
        row[0].set_ylabel("y [m]")
        row[0].set_aspect("equal", adjustable="datalim")
        row[0].legend(fontsize=8)
        row[1].set_xlabel("t [s]")
        row[1].set_ylabel("odometry position error [m]")
        row[1].legend(fontsize=8)
    fig.suptitle("Skid-steer wheel odometry (4096-tick encoders, 100 Hz, χ = 1) vs ground truth")
    fig.tight_layout()
    fig.savefig(out, dpi=90)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
