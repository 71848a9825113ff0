#!/usr/bin/env python3
"""Numbers and figures for docs/terrain.md.

Usage: terrain_figures.py RUN_DIR FIG_DIR NAME [NAME ...]

RUN_DIR holds one folder of CSV files per run (`naxle export NAME.mcap --csv RUN_DIR/NAME`), as
written by scripts/terrain_figures.sh. For every run the script prints the numbers quoted in
docs/terrain.md (height of G, pitch, roll, normal loads, spring lengths, terrain under the wheels)
and writes FIG_DIR/NAME.png: z, pitch (and roll) and the normal loads against time.

All runs use the paper's geometry (axles at +-0.24 m, half-width 0.145 m, wheel radius 0.04 m,
mounts at the height of G). Wheel numbers are the paper's (1-based): 1, 3 right, 2, 4 left; 1, 2
front. Spring lengths are computed from the geometry: upper = mount height - particle height h,
lower = h - r - terrain height under the wheel.
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from paper_figures import Run, WHEEL_POS, R  # noqa: E402

TITLE = {
    "ridge": "ridge: a 3 cm speed bump at x = 1 m, ~1 m/s, paper_stiff",
    "grade": "grade: a 10 % grade climbed from rest, paper_stiff",
    "washboard": "washboard: 5 mm waves, 0.25 m wavelength, ~1 m/s, paper_stiff",
    "uneven-turn": "uneven-turn: crossed waves and two bumps, paper's torques, gravel, paper_stiff",
    "ridge_paper": "ridge with the paper's own robot (180/185 N/m springs)",
}


# the steepest slope of each preset's terrain (ScenarioConfig::preset), for the 15 degree limit
SLOPE = {
    "ridge": ("ridge H = 0.03 m, w = 0.4 m: atan(pi H / w)", np.arctan(np.pi * 0.03 / 0.4)),
    "ridge_paper": ("ridge H = 0.03 m, w = 0.4 m: atan(pi H / w)", np.arctan(np.pi * 0.03 / 0.4)),
    "grade": ("plane slope 0.1: atan(0.1)", np.arctan(0.1)),
    "washboard": ("waves A = 5 mm, lambda = 0.25 m: atan(2 pi A / lambda)",
                  np.arctan(2 * np.pi * 0.005 / 0.25)),
}


def spring_lengths(r):
    lu, ll = [], []
    for k in range(1, 5):
        h = r.w(k, "h")
        lu.append(r.mount_height(k) - h)
        ll.append(h - R - r.w(k, "terrain_height"))
    return np.array(lu), np.array(ll)


def analyse(root, name):
    r = Run(root, name)
    b = r.body
    t = r.t
    dt = t[1] - t[0]
    n = r.loads()
    lu, ll = spring_lengths(r)
    th = np.array([r.w(k, "terrain_height") for k in range(1, 5)])
    pitch, roll = np.degrees(b["pitch"]), np.degrees(b["roll"])
    print()
    print("### %s" % name)
    print("final x %.3f m, y %.3f m, yaw %.1f deg; forward speed at 0.5 s %.3f m/s, at the end %.3f"
          " m/s; path %.3f m" % (b["x"][-1], b["y"][-1], np.degrees(b["yaw"][-1]),
                                 r.at(b["forward_speed"], 0.5), b["forward_speed"][-1],
                                 r.path_length()))
    print("terrain under the wheels: [%.4f, %.4f] m" % (th.min(), th.max()))
    if name in SLOPE:
        print("steepest slope of the terrain, %s = %.2f deg" % (SLOPE[name][0],
                                                                np.degrees(SLOPE[name][1])))
    print("z of G: [%.4f, %.4f] m (start %.4f, range %.1f mm); z minus the mean terrain height under"
          " the wheels: [%.4f, %.4f] m"
          % (b["z"].min(), b["z"].max(), b["z"][0], 1e3 * np.ptp(b["z"]),
             (b["z"] - th.mean(axis=0)).min(), (b["z"] - th.mean(axis=0)).max()))
    print("pitch: [%.3f, %.3f] deg (start %.3f), max|pitch| %.3f deg at %.3f s; max|roll| %.3f deg"
          % (pitch.min(), pitch.max(), pitch[0], np.max(np.abs(pitch)),
             t[np.argmax(np.abs(pitch))], np.max(np.abs(roll))))
    print("normal loads: N(0) %s N; range over all wheels [%.2f, %.2f] N; per wheel min %s, max %s N;"
          " time at N = 0 per wheel %s s"
          % (" ".join("%.2f" % x[0] for x in n), n.min(), n.max(),
             " ".join("%.2f" % x.min() for x in n), " ".join("%.2f" % x.max() for x in n),
             " ".join("%.3f" % (np.sum(x <= 0.0) * dt) for x in n)))
    last = t >= t[-1] - 1.0
    print("over the last second: mean pitch %.3f deg, mean loads wheels 1-4 %s N"
          % (pitch[last].mean(), " ".join("%.2f" % x[last].mean() for x in n)))
    print("spring lengths: upper [%.4f, %.4f] m (start %.4f), lower [%.4f, %.4f] m (start %.4f);"
          " some spring shorter than zero %.3f s of the run"
          % (lu.min(), lu.max(), lu[0][0], ll.min(), ll.max(), ll[0][0],
             np.sum((lu < 0).any(axis=0) | (ll < 0).any(axis=0)) * dt))
    if name.startswith("ridge"):
        shortest = np.minimum(lu.min(axis=0), ll.min(axis=0))
        on = th.max(axis=0) > 0.0
        print("shortest spring while a wheel is on the ridge (t in [%.3f, %.3f] s) %.4f m, elsewhere"
              " %.4f m (at t = %.3f s)"
              % (t[on][0], t[on][-1], shortest[on].min(), shortest[~on].min(),
                 t[~on][np.argmin(shortest[~on])]))
    print("max|z'| %.4f m/s, max|pitch'| %.3f deg/s; energy balance max|residual| %.2e J"
          % (np.max(np.abs(b["z_dot"])), np.degrees(np.max(np.abs(b["pitch_dot"]))),
             np.max(np.abs(r.en["balance_residual"]))))
    return r, n, th


def figure(r, n, th, name, path):
    b = r.body
    t = r.t
    fig, axs = plt.subplots(3, 1, figsize=(7.5, 7.2), sharex=True)
    ax = axs[0]
    ax.plot(t, 1e3 * (b["z"] - b["z"][0]), "k", label="G: z − z(0)")
    for k, col in ((1, "C0"), (3, "C2")):
        ax.plot(t, 1e3 * th[k - 1], ":", color=col, label="terrain under wheel %d" % k)
    ax.set_ylabel("height [mm]")
    ax.legend(fontsize=7)
    ax = axs[1]
    ax.plot(t, np.degrees(b["pitch"]), "k", label="pitch (negative: nose up)")
    if np.max(np.abs(b["roll"])) > 1e-6:
        ax.plot(t, np.degrees(b["roll"]), "C3", label="roll")
    ax.set_ylabel("angle [deg]")
    ax.legend(fontsize=7)
    ax = axs[2]
    for k in range(1, 5):
        ax.plot(t, n[k - 1], label="wheel %d" % k)
    ax.set_ylabel("normal load [N]")
    ax.set_xlabel("t [s]")
    ax.legend(fontsize=7, ncol=4)
    for ax in axs:
        ax.grid(alpha=0.3)
    fig.suptitle(TITLE.get(name, name), fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    print("figure %s (%d KB)" % (path, os.path.getsize(path) // 1024))


def main():
    root, figdir, names = sys.argv[1], sys.argv[2], sys.argv[3:]
    os.makedirs(figdir, exist_ok=True)
    plt.rcParams.update({"figure.dpi": 80, "font.size": 9, "lines.linewidth": 1.0})
    for name in names:
        r, n, th = analyse(root, name)
        figure(r, n, th, name, os.path.join(figdir, name + ".png"))
    if "ridge" in names and "ridge_paper" in names:
        # the paper's springs: static sag and what a 3 cm ridge leaves of them
        m_b, m_l, g = 10.0, 0.04, 9.81
        for label, ku, kl, lu0, ll0 in (("paper", 180.0, 185.0, 0.03, 0.03),
                                        ("paper_stiff", 4000.0, 20000.0, 0.05, 0.03)):
            fu, fl = m_b * g / 4, m_b * g / 4 + m_l * g
            ks = 1 / (1 / ku + 1 / kl)
            print("%s springs: static force upper %.2f N, lower %.2f N; static sag upper %.4f m,"
                  " lower %.4f m (free lengths %.4f, %.4f m, installed %.3f, %.3f m); series"
                  " stiffness %.1f N/m per wheel; heave frequency sqrt(4 K_s / m_b)/2pi = %.2f Hz;"
                  " a 3 cm rise of one wheel, taken up by its springs alone, is %.0f%% of the"
                  " %.3f m the two stages are long at rest and changes its load by K_s x 0.03 ="
                  " %.2f N (static load %.2f N)"
                  % (label, fu, fl, fu / ku, fl / kl, lu0 + fu / ku, ll0 + fl / kl, lu0, ll0, ks,
                     np.sqrt(4 * ks / m_b) / (2 * np.pi), 100 * 0.03 / (lu0 + ll0), lu0 + ll0,
                     ks * 0.03, fl + 0.5 * g))


if __name__ == "__main__":
    main()
