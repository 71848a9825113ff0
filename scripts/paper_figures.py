#!/usr/bin/env python3
"""Analysis and figures for docs/paper-reproduction.md.

Usage: paper_figures.py RUN_DIR FIG_DIR

RUN_DIR holds one folder of CSV files per run (`naxle export RUN.mcap --csv RUN_DIR/RUN`), as
written by scripts/reproduce_paper.sh. The script prints the numbers behind every claim of the
document (section by section) and writes the PNG figures to FIG_DIR.

Two readings of the model are compared side by side:
  v2 -- the traction acts at a contact point below each wheel (traction_point = "contact", the
        default; runs case1..case4, the presets paper-case1..4);
  v1 -- the paper's literal reading, the traction acts at the suspension mount
        (traction_point = "mount"; runs v1_case1..v1_case3 from examples/paper_v1/).
Case 4 is rigid: both readings give the same motion (MODEL.md §9), so it is run once.

Wheel numbers in the printout and the figures are the paper's (1-based): paper wheel k is naxle
wheel k-1; wheels 1, 3 are on the right, 2, 4 on the left; 1, 2 on the front axle.
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# the paper's robot (Table 1, MODEL.md §11)
R = 0.04  # wheel radius [m]
G = 9.81
M_B, M_W, M_L = 10.0, 0.5, 0.04
X_AX, B = 0.24, 0.145
L_AX = 2 * X_AX  # axle spacing [m]
K_U, K_L = 180.0, 185.0
L0 = 0.03  # installed length of every spring [m]
F_U = M_B * G / 4  # static upper spring force [N]
F_L = F_U + M_L * G  # static lower spring force [N]
FREE_U = L0 + F_U / K_U  # free lengths [m]
FREE_L = L0 + F_L / K_L
DEPTH = R + 2 * L0  # contact depth d = r + l_l + l_u below the mount (= below G, m_z = 0) [m]
M_S = M_B + 4 * M_L  # sprung mass of the load-transfer check (MODEL.md §13) [kg]
WHEEL_POS = {1: (X_AX, -B), 2: (X_AX, B), 3: (-X_AX, -B), 4: (-X_AX, B)}

CASES = ["case1", "case2", "case3", "case4"]
READINGS = ["v2", "v1"]
RUN_NAME = {("v2", c): c for c in CASES}
RUN_NAME.update({("v1", c): "v1_" + c for c in ("case1", "case2", "case3")})
RUN_NAME[("v1", "case4")] = "case4"  # rigid: one run serves both readings
LABEL = {
    "case1": "case 1: loose gravel, C = 55/60",
    "case2": "case 2: ice, C = 55/60",
    "case3": "case 3: loose gravel, C = 50/55",
    "case4": "case 4: loose gravel, rigid",
}
RLABEL = {"v2": "v2, traction at the contact", "v1": "v1, traction at the mount"}
COLOR = {"case1": "C0", "case2": "C1", "case3": "C2", "case4": "C3"}
LS = {"v2": "-", "v1": "--"}
# (reading, case) pairs printed per case; case 4 is printed once, under v2
PAIRS = [("v2", c) for c in CASES] + [("v1", c) for c in ("case1", "case2", "case3")]


def tag(rd, c):
    return "%s %s" % (c, rd) if c != "case4" else "case4 (rigid, v1 = v2)"


# --------------------------------------------------------------------------------------------
# loading


def load_csv(path):
    """A CSV as {column: float array}; non-numeric columns are dropped."""
    with open(path) as f:
        header = f.readline().strip().split(",")
        first = f.readline().strip().split(",")
    keep = []
    for i, v in enumerate(first):
        try:
            float(v)
            keep.append(i)
        except ValueError:
            pass
    data = np.loadtxt(path, delimiter=",", skiprows=1, usecols=keep, ndmin=2)
    return {header[i]: data[:, k] for k, i in enumerate(keep)}


class Run:
    def __init__(self, root, name):
        d = os.path.join(root, name)
        self.name = name
        self.body = load_csv(os.path.join(d, "naxle_body.csv"))
        self.wh = load_csv(os.path.join(d, "naxle_wheels.csv"))
        self.en = load_csv(os.path.join(d, "naxle_energy.csv"))
        self.t = self.body["t"]

    def w(self, k, field):
        """Field of paper wheel k (1-based)."""
        return self.wh["wheels_%d.%s" % (k - 1, field)]

    def at(self, arr, t):
        return arr[np.argmin(np.abs(self.t - t))]

    def win(self, t0, t1):
        return (self.t >= t0) & (self.t < t1)

    def path_length(self):
        return np.sum(np.hypot(np.diff(self.body["x"]), np.diff(self.body["y"])))

    def mount_height(self, k):
        """World height of the suspension mount of paper wheel k (m_z = 0)."""
        x, y = WHEEL_POS[k]
        b = self.body
        return b["z"] - x * np.sin(b["pitch"]) + y * np.cos(b["pitch"]) * np.sin(b["roll"])

    def loads(self):
        return np.array([self.w(k, "normal_load") for k in range(1, 5)])

    def spring_lengths(self):
        """Upper and lower spring lengths, (4, n) arrays each."""
        lu = np.array([FREE_U - self.w(k, "upper_compression") for k in range(1, 5)])
        ll = np.array([FREE_L - self.w(k, "lower_compression") for k in range(1, 5)])
        return lu, ll


def f(x, n=4):
    return ("%." + str(n) + "g") % x


def rms(a):
    return float(np.sqrt(np.mean(a**2)))


def deg(a):
    return np.degrees(a)


def heading(title):
    print()
    print("### " + title)


# --------------------------------------------------------------------------------------------
# the joint oscillation


def joint_osc(run, k, t0, t1):
    """Oscillation of delta = theta_w - theta_m of paper wheel k in [t0, t1).

    Returns (mean delta, amplitude, frequency [Hz]): the slow part is a moving average over one
    period of the dominant frequency (from an FFT of the window), the amplitude is half the
    peak-to-peak of what is left.
    """
    m = run.win(t0, t1)
    t = run.t[m]
    d = run.w(k, "theta_w")[m] - run.w(k, "theta_m")[m]
    dt = t[1] - t[0]
    x = d - np.polyval(np.polyfit(t, d, 2), t)
    spec = np.abs(np.fft.rfft(x * np.hanning(len(x))))
    freqs = np.fft.rfftfreq(len(x), dt)
    spec[freqs < 100] = 0  # the joint mode is above 250 Hz for every K_t here
    fr = freqs[np.argmax(spec)]
    n = max(1, int(round(1.0 / (fr * dt))))
    slow = np.convolve(d, np.ones(n) / n, mode="same")
    osc = (d - slow)[n:-n]
    return float(np.mean(d)), 0.5 * float(np.ptp(osc)), float(fr)


# --------------------------------------------------------------------------------------------


def main():
    root, figdir = sys.argv[1], sys.argv[2]
    os.makedirs(figdir, exist_ok=True)
    loaded = {}
    for key, name in RUN_NAME.items():
        if name not in loaded:
            loaded[name] = Run(root, name)
    runs = {key: loaded[name] for key, name in RUN_NAME.items()}
    c1, c2, c3, c4 = (runs[("v2", c)] for c in CASES)
    v1c1, v1c2, v1c3 = (runs[("v1", c)] for c in ("case1", "case2", "case3"))
    plt.rcParams.update({"figure.dpi": 80, "font.size": 9, "lines.linewidth": 1.0})

    def save(fig, name):
        p = os.path.join(figdir, name)
        fig.savefig(p, dpi=80)
        plt.close(fig)
        print("figure %s (%d KB)" % (p, os.path.getsize(p) // 1024))

    # ---------------------------------------------------------------- overview
    heading("Overview of the four cases (t = 4 s), v2 (contact) and v1 (mount)")
    print("%-22s %8s %8s %10s %8s %10s %12s %10s %10s"
          % ("case", "x[m]", "y[m]", "yaw[deg]", "path[m]", "max|yaw'|", "v_fwd(1s)", "max|pitch|",
             "max|roll|"))
    print("%-22s %8s %8s %10s %8s %10s %12s %10s %10s"
          % ("", "", "", "", "", "[rad/s]", "[m/s]", "[deg]", "[deg]"))
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        b = r.body
        print(
            "%-22s %8.4f %8.4f %10.2f %8.3f %10.3f %12.4f %10.3f %10.3f"
            % (tag(rd, c), b["x"][-1], b["y"][-1], deg(b["yaw"][-1]), r.path_length(),
               np.max(np.abs(b["yaw_dot"])), r.at(b["forward_speed"], 1.0),
               deg(np.max(np.abs(b["pitch"]))), deg(np.max(np.abs(b["roll"]))))
        )

    # ---------------------------------------------------------------- Newton
    heading("Newton check of the acceleration in t in [0, 1) (case 1)")
    m_tot = M_B + 4 * M_W + 4 * M_L
    m_eff = m_tot + 4 * (0.0004 + 1e-4) / R**2
    drive = 4 * 1.0 / R
    m = c1.win(0.2, 0.8)
    print("total mass %.2f kg; effective mass with wheel+rotor inertia (I_wy+J_r)/r^2: %.3f kg"
          % (m_tot, m_eff))
    a_fit = {}
    for rd in READINGS:
        r = runs[(rd, "case1")]
        n_sum = np.mean(r.loads().sum(axis=0)[m])
        roll = 0.06 * n_sum
        a_pred = (drive - roll) / m_eff
        a_sim = np.polyfit(r.t[m], r.body["forward_speed"][m], 1)[0]
        a_fit[rd] = a_sim
        fx = np.mean([np.mean(r.w(k, "force_x")[m]) for k in range(1, 5)])
        kap = np.mean([np.mean(r.w(k, "slip_ratio")[m]) for k in range(1, 5)])
        print("%s: drive 4 x 1 N·m / 0.04 m = %.1f N; rolling resistance 0.06 x sum N = 0.06 x %.2f"
              " = %.2f N; predicted a = (%.1f - %.2f) / %.3f = %.3f m/s^2; simulated (fit over"
              " 0.2-0.8 s) = %.3f m/s^2; speed at 1 s %.4f m/s; mean traction per wheel %.2f N"
              " (peak 56 N), mean slip ratio %.4f"
              % (rd, drive, n_sum, roll, drive, roll, m_eff, a_pred, a_sim,
                 r.at(r.body["forward_speed"], 1.0), fx, kap))
    for rd in READINGS:
        r = runs[(rd, "case2")]
        print("case 2 (ice) %s, 0.2-0.8 s: mean traction per wheel %.3f N (peak 4.25 N), mean slip"
              " ratio %.3f, wheel rate at 1 s %.1f rad/s vs rolling rate v/r %.1f rad/s, speed at"
              " 1 s %.4f m/s"
              % (rd, np.mean([np.mean(r.w(k, "force_x")[m]) for k in range(1, 5)]),
                 np.mean([np.mean(r.w(k, "slip_ratio")[m]) for k in range(1, 5)]),
                 r.at(r.w(1, "theta_w_dot"), 1.0), r.at(r.body["forward_speed"], 1.0) / R,
                 r.at(r.body["forward_speed"], 1.0)))

    # ---------------------------------------------------------------- yaw budget
    heading("Yaw-moment budget in t in [1, 2)")
    m_drive = 2 * (2.0 / R) * B
    m_lat = 4 * 4.0 * X_AX
    print("drive moment of the left wheels 2 x (2 N·m / 0.04 m) x 0.145 m = %.2f N·m" % m_drive)
    print("largest resisting moment of the lateral forces 4 x 4 N x 0.24 m = %.2f N·m" % m_lat)
    for rd, c in PAIRS:
        if c == "case3":
            continue
        r = runs[(rd, c)]
        b = r.body
        print("%s: yaw rate at t = 1.5 s %.3f, 2.0 s %.3f, 4.0 s %.3f rad/s; yaw at 2 s %.1f deg,"
              " at 4 s %.1f deg" % (tag(rd, c), r.at(b["yaw_dot"], 1.5), r.at(b["yaw_dot"], 2.0),
                                    b["yaw_dot"][-1], deg(r.at(b["yaw"], 2.0)), deg(b["yaw"][-1])))

    # ---------------------------------------------------------------- claim 1
    heading("Claim 1: wheels 1 and 2 rotate differently under equal torques (t < 1 s)")
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        mm = r.win(0, 1.0)
        d = np.max(np.abs(r.w(1, "theta_w") - r.w(2, "theta_w"))[mm])
        print("%s: max |theta_w1 - theta_w2| over [0,1) = %.3e rad; theta_w1(1 s) = %.3f rad;"
              " max |yaw| over [0,1) = %.3e rad; max |roll| over [0,1) = %.3e deg"
              % (tag(rd, c), d, r.at(r.w(1, "theta_w"), 1.0), np.max(np.abs(r.body["yaw"][mm])),
                 deg(np.max(np.abs(r.body["roll"][mm])))))
    for rd in READINGS:
        for c in ("case1", "case2"):
            r = runs[(rd, c)]
            d12 = r.w(1, "theta_w") - r.w(2, "theta_w")
            print("%s: theta_w1 - theta_w2 at t = 2 s: %.2f rad, at 4 s: %.2f rad"
                  % (tag(rd, c), r.at(d12, 2.0), d12[-1]))

    # ---------------------------------------------------------------- claim 3
    heading("Claim 3: wheel 2 turns about twice as fast as wheel 1 in t in [1, 2)")
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        mm = r.win(1.0, 2.0)
        w1, w2 = r.w(1, "theta_w_dot"), r.w(2, "theta_w_dot")
        d1 = r.at(r.w(1, "theta_w"), 1.999) - r.at(r.w(1, "theta_w"), 1.0)
        d2 = r.at(r.w(2, "theta_w"), 1.999) - r.at(r.w(2, "theta_w"), 1.0)
        print("%s: mean rate w1 %.2f, w2 %.2f rad/s (ratio %.3f); at 1.5 s %.2f / %.2f; at 1.999 s"
              " %.2f / %.2f; angle turned in [1,2): %.2f / %.2f rad (ratio %.3f)"
              % (tag(rd, c), np.mean(w1[mm]), np.mean(w2[mm]), np.mean(w2[mm]) / np.mean(w1[mm]),
                 r.at(w1, 1.5), r.at(w2, 1.5), r.at(w1, 1.999), r.at(w2, 1.999), d1, d2, d2 / d1))

    # ---------------------------------------------------------------- claim 2, 4 + K_t sweep
    heading("Claims 2 and 4: the joint oscillation theta_w - theta_m (case 1 v2, output every 0.1 ms)")
    kts = {250: "kt250", 1000: "kt1000", 4000: "kt4000"}
    kruns = {k: Run(root, v) for k, v in kts.items()}
    windows = [(0.0, 0.02), (0.2, 0.99), (1.0, 1.02), (1.02, 1.5), (1.5, 1.99), (2.0, 2.02),
               (2.02, 2.5), (3.5, 4.0)]
    osc = {}
    for kt, r in kruns.items():
        f_pred = np.sqrt(kt * (1 / 1e-4 + 1 / 0.0004)) / (2 * np.pi)
        print("K_t = %d N·m/rad: free joint-mode frequency sqrt(K_t (1/J_r + 1/I_wy))/2pi = %.1f Hz"
              % (kt, f_pred))
        for k in (1, 2):
            for (a, b) in windows:
                mean, amp, fr = joint_osc(r, k, a, b)
                osc[(kt, k, a)] = (mean, amp, fr)
                print("  wheel %d, t in [%.2f, %.2f): mean delta %+.3e rad, amplitude %.3e rad,"
                      " frequency %.1f Hz" % (k, a, b, mean, amp, fr))
    print("step response of a free wheel to a 1 N·m step: mean and amplitude tau I_wy / (K_t (J_r +"
          " I_wy)): K_t=250: %.1e, 1000: %.1e, 4000: %.1e rad"
          % tuple(0.0004 / (k * 5e-4) for k in (250, 1000, 4000)))
    for k in (1, 2):
        for a in (0.0, 0.2, 1.0):
            print("wheel %d amplitude ratio in the window from %.2f s: K_t 250/1000 = %.2f, 1000/4000 = %.2f"
                  % (k, a, osc[(250, k, a)][1] / osc[(1000, k, a)][1],
                     osc[(1000, k, a)][1] / osc[(4000, k, a)][1]))
    r8k = Run(root, "kt1000_rtol1e-8")
    rv1k = Run(root, "v1_kt1000")
    rv1k8 = Run(root, "v1_kt1000_rtol1e-8")
    print("K_t = 1000, amplitude per window at rtol 1e-6 and (solver check) 1e-8: v2 (contact),"
          " then v1 (mount):")
    for k in (1, 2):
        for (a, b) in windows:
            print("  wheel %d [%.2f, %.2f): v2 %.3e  vs  %.3e  |  v1 %.3e  vs  %.3e rad"
                  % (k, a, b, osc[(1000, k, a)][1], joint_osc(r8k, k, a, b)[1],
                     joint_osc(rv1k, k, a, b)[1], joint_osc(rv1k8, k, a, b)[1]))
    print("v1 K_t = 1000: mean delta over [0.20, 0.99) %.3e rad, frequency %.1f Hz"
          % (joint_osc(rv1k, 1, 0.2, 0.99)[0], joint_osc(rv1k, 1, 0.2, 0.99)[2]))
    for kt, r in kruns.items():
        b = r.body
        print("K_t = %d: final x %.4f, y %.4f m, yaw %.2f deg, path %.3f m"
              % (kt, b["x"][-1], b["y"][-1], deg(b["yaw"][-1]), r.path_length()))
    kt1 = kruns[1000]
    print("K_t = 1000 at dt_out 0.1 ms vs case 1 at 1 ms (same settings otherwise): final x diff"
          " %.2e m, yaw diff %.2e deg" % (kt1.body["x"][-1] - c1.body["x"][-1],
                                         deg(kt1.body["yaw"][-1] - c1.body["yaw"][-1])))

    fig, axs = plt.subplots(2, 2, figsize=(9, 5.6))
    for kt, r in kruns.items():
        dd = r.w(2, "theta_w") - r.w(2, "theta_m")
        for ax, (a, b) in zip(axs[0], [(0.0, 0.03), (0.99, 1.02)]):
            mm = (r.t >= a) & (r.t <= b)
            ax.plot(r.t[mm], 1e3 * dd[mm], label="K_t = %d" % kt)
    axs[0][0].set_title("wheel 2: start, t in [0, 0.03] s")
    axs[0][1].set_title("wheel 2: torque switch, t in [0.99, 1.02] s")
    for ax in axs[0]:
        ax.set_xlabel("t [s]")
        ax.set_ylabel("theta_w - theta_m [mrad]")
        ax.grid(alpha=0.3)
    axs[0][0].legend(fontsize=8)
    ax = axs[1][0]
    for kt, r in kruns.items():
        # [0.2, 0.99) is left out: there the amplitude is below the solver's error at rtol 1e-6
        ws = [w for w in windows if w[0] != 0.2]
        amps = [osc[(kt, 2, a)][1] for a, _ in ws]
        ax.semilogy([0.5 * (a + b) for a, b in ws], amps, "o-", label="K_t = %d" % kt)
    ax.set_xlabel("window centre [s]")
    ax.set_ylabel("amplitude [rad] (wheel 2)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax = axs[1][1]
    ktv = np.array(sorted(kruns))
    ax.loglog(ktv, [osc[(k, 2, 0.2)][2] for k in ktv], "o", label="simulated (wheel 2, 0.2-1 s)")
    kk = np.geomspace(200, 5000, 20)
    ax.loglog(kk, np.sqrt(kk * (1e4 + 2500)) / (2 * np.pi), "k--", lw=0.8,
              label="sqrt(K_t(1/J_r+1/I_wy))/2pi")
    ax.minorticks_off()
    ax.set_xticks([250, 1000, 4000], ["250", "1000", "4000"])
    ax.set_yticks([250, 500, 1000], ["250", "500", "1000"])
    ax.set_xlabel("K_t [N·m/rad]")
    ax.set_ylabel("frequency [Hz]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle("Motor stiffness (v2): the joint oscillation theta_w - theta_m (loose gravel)")
    fig.tight_layout()
    save(fig, "sens_motor_stiffness.png")

    # ---------------------------------------------------------------- claim 5
    heading("Claim 5: the surface does not change the wheel and motor angles (case 1 vs case 2)")
    for rd in READINGS:
        a1, a2 = runs[(rd, "case1")], runs[(rd, "case2")]
        for k in (1, 2):
            for fld in ("theta_w", "theta_m"):
                a, b = a1.w(k, fld), a2.w(k, fld)
                print("%s wheel %d %s: gravel / ice at t = 1 s %.2f / %.2f rad, at 2 s %.2f / %.2f,"
                      " at 4 s %.2f / %.2f" % (rd, k, fld, a1.at(a, 1), a2.at(b, 1), a1.at(a, 2),
                                               a2.at(b, 2), a[-1], b[-1]))
        for k in (1, 2):
            print("%s wheel %d rate: gravel / ice at 1 s %.1f / %.1f rad/s, at 2 s %.1f / %.1f"
                  % (rd, k, a1.at(a1.w(k, "theta_w_dot"), 1), a2.at(a2.w(k, "theta_w_dot"), 1),
                     a1.at(a1.w(k, "theta_w_dot"), 2), a2.at(a2.w(k, "theta_w_dot"), 2)))

    # ---------------------------------------------------------------- claim 6
    heading("Claim 6: deviation and travel, ice vs loose gravel")
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        b = r.body
        print("%s: final y %.3f m, max |y| %.3f m, final |yaw| %.1f deg, final x %.3f m,"
              " displacement %.3f m, path %.3f m, x(2 s) %.3f m, y(2 s) %.4f m"
              % (tag(rd, c), b["y"][-1], np.max(np.abs(b["y"])), abs(deg(b["yaw"][-1])), b["x"][-1],
                 np.hypot(b["x"][-1], b["y"][-1]), r.path_length(), r.at(b["x"], 2), r.at(b["y"], 2)))
    for rd in READINGS:
        g, i = runs[(rd, "case1")], runs[(rd, "case2")]
        print("%s ratio ice/gravel: max|y| %.4f, |yaw(4)| %.4f, path %.3f"
              % (rd, np.max(np.abs(i.body["y"])) / np.max(np.abs(g.body["y"])),
                 abs(i.body["yaw"][-1] / g.body["yaw"][-1]), i.path_length() / g.path_length()))

    # ---------------------------------------------------------------- claim 7
    heading("Claim 7: wheels 1 and 3, and 2 and 4, move alike")
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        d13 = np.max(np.abs(r.w(1, "theta_w") - r.w(3, "theta_w")))
        d24 = np.max(np.abs(r.w(2, "theta_w") - r.w(4, "theta_w")))
        r13 = np.max(np.abs(r.w(1, "theta_w_dot") - r.w(3, "theta_w_dot")))
        r24 = np.max(np.abs(r.w(2, "theta_w_dot") - r.w(4, "theta_w_dot")))
        mm = r.win(0, 1.0)
        d13a = np.max(np.abs(r.w(1, "theta_w") - r.w(3, "theta_w"))[mm])
        print("%s: max|theta_w1-theta_w3| %.3f rad, max|theta_w2-theta_w4| %.3f rad (|theta_w1(4)|"
              " %.1f, |theta_w2(4)| %.1f rad); max rate diff 1-3 %.2f, 2-4 %.2f rad/s;"
              " theta_w1-theta_w3 at 1 s %.4f, 2 s %.3f, 4 s %.3f rad (max over [0,1) %.4f)"
              % (tag(rd, c), d13, d24, abs(r.w(1, "theta_w")[-1]), abs(r.w(2, "theta_w")[-1]),
                 r13, r24, r.at(r.w(1, "theta_w") - r.w(3, "theta_w"), 1.0),
                 r.at(r.w(1, "theta_w") - r.w(3, "theta_w"), 2.0),
                 (r.w(1, "theta_w") - r.w(3, "theta_w"))[-1], d13a))
        n = r.loads()
        mm = r.win(0.8, 1.0)
        print("   normal loads over [0.8, 1.0): wheel 1 %.2f, wheel 3 %.2f N; in [1, 2): wheel 1"
              " [%.2f, %.2f], wheel 3 [%.2f, %.2f] N"
              % (np.mean(n[0][mm]), np.mean(n[2][mm]), n[0][r.win(1, 2)].min(),
                 n[0][r.win(1, 2)].max(), n[2][r.win(1, 2)].min(), n[2][r.win(1, 2)].max()))

    # ---------------------------------------------------------------- claim 8
    heading("Claim 8: signs of the lateral slips (eta) of wheels 1 and 2")
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        e1, e2 = r.w(1, "eta"), r.w(2, "eta")
        mm = (np.abs(e1) > 1e-6) | (np.abs(e2) > 1e-6)
        same = np.mean(np.sign(e1[mm]) == np.sign(e2[mm])) if mm.any() else 1.0
        v1, v2 = r.w(1, "eta_dot"), r.w(2, "eta_dot")
        mv = (np.abs(v1) > 1e-6) | (np.abs(v2) > 1e-6)
        samev = np.mean(np.sign(v1[mv]) == np.sign(v2[mv])) if mv.any() else 1.0
        print("%s: eta1 / eta2 at 2 s %.4f / %.4f m, at 4 s %.4f / %.4f m; max|eta1-eta2| %.2e m"
              " (max|eta1| %.3f m); same sign %.1f%% of samples; lateral slip rates eta1', eta2'"
              " of the same sign %.1f%% of samples, max|eta1'-eta2'| %.3f m/s; eta3(4 s) %.4f m"
              % (tag(rd, c), r.at(e1, 2), r.at(e2, 2), e1[-1], e2[-1], np.max(np.abs(e1 - e2)),
                 np.max(np.abs(e1)), 100 * same, 100 * samev, np.max(np.abs(v1 - v2)),
                 r.w(3, "eta")[-1]))

    # ---------------------------------------------------------------- claim 9
    heading("Claim 9: suspension coefficients vs surface: slip velocity and vertical motion")
    for rd in READINGS:
        a1, a2, a3 = (runs[(rd, c)] for c in ("case1", "case2", "case3"))
        for k in (1, 2):
            s1, s2, s3 = (r.w(k, "slip_velocity") for r in (a1, a2, a3))
            mm = a1.win(0, 1)
            print("%s wheel %d slip velocity: RMS case1 %.3f, case2 %.3f, case3 %.3f m/s; RMS"
                  " difference case3-case1 (suspension) %.4f, case2-case1 (surface) %.3f m/s;"
                  " over [0,1) only: suspension %.2e, surface %.3f m/s"
                  % (rd, k, rms(s1), rms(s2), rms(s3), rms(s3 - s1), rms(s2 - s1),
                     rms((s3 - s1)[mm]), rms((s2 - s1)[mm])))
        z1, z2, z3 = (r.body["z"] for r in (a1, a2, a3))
        print("%s z: range case1 [%.5f, %.5f], case2 [%.5f, %.5f], case3 [%.5f, %.5f] m, max|z'|"
              " %.1e m/s; RMS difference case3-case1 (suspension) %.2e m, case2-case1 (surface)"
              " %.2e m, case4-case1 (rigid) %.2e m"
              % (rd, z1.min(), z1.max(), z2.min(), z2.max(), z3.min(), z3.max(),
                 max(np.max(np.abs(r.body["z_dot"])) for r in (a1, a2, a3)), rms(z3 - z1),
                 rms(z2 - z1), rms(c4.body["z"] - z1)))
        for (a, b) in ((0.0, 1.0), (0.0, 2.0), (0.0, 4.0)):
            mm = a1.win(a, b)
            p1, p2, p3 = (deg(r.body["pitch"])[mm] for r in (a1, a2, a3))
            q1, q2, q3 = (deg(r.body["roll"])[mm] for r in (a1, a2, a3))
            h1, h2, h3 = (r.mount_height(3)[mm] for r in (a1, a2, a3))
            print("%s t in [%.0f, %.0f): RMS difference of pitch: suspension %.3f, surface %.3f deg;"
                  " of roll: suspension %.3f, surface %.3f deg; of the wheel-3 mount height:"
                  " suspension %.2e, surface %.2e m"
                  % (rd, a, b, rms(p3 - p1), rms(p2 - p1), rms(q3 - q1), rms(q2 - q1),
                     rms(h3 - h1), rms(h2 - h1)))
        print("%s final pose case1 (%.3f, %.3f) m, yaw %.1f deg; case3 (%.3f, %.3f) m, yaw %.1f deg;"
              " distance %.3f m"
              % (rd, a1.body["x"][-1], a1.body["y"][-1], deg(a1.body["yaw"][-1]), a3.body["x"][-1],
                 a3.body["y"][-1], deg(a3.body["yaw"][-1]),
                 np.hypot(a1.body["x"][-1] - a3.body["x"][-1], a1.body["y"][-1] - a3.body["y"][-1])))

    # ---------------------------------------------------------------- claim 10
    heading("Claim 10: slip grows with time")
    for rd, c in PAIRS:
        if c == "case4":
            continue
        r = runs[(rd, c)]
        for k in (1, 2):
            ls = r.w(k, "longitudinal_slip")
            e = r.w(k, "eta")
            print("%s wheel %d: r theta_w - rho at t = 1, 2, 3, 4 s: %s m; |eta|: %s m;"
                  " |slip ratio| %s" % (tag(rd, c), k, " ".join(f(r.at(ls, t)) for t in (1, 2, 3, 4)),
                                        " ".join(f(abs(r.at(e, t))) for t in (1, 2, 3, 4)),
                                        " ".join(f(abs(r.at(r.w(k, "slip_ratio"), t)), 3)
                                                 for t in (1, 2, 3, 4))))

    # ---------------------------------------------------------------- energy
    heading("Energy balance (t = 4 s, and at t = 1, 2 s)")
    print("%-22s %9s %10s %12s %8s %9s %9s %12s"
          % ("case", "W_in[J]", "W_diss[J]", "E(4)-E(0)[J]", "T(1s)[J]", "T(2s)[J]", "T(4s)[J]",
             "max|resid|[J]"))
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        e = r.en
        print("%-22s %9.3f %10.3f %12.4f %8.3f %9.3f %9.3f %12.2e"
              % (tag(rd, c), e["input_work"][-1], e["dissipated"][-1], e["total"][-1] - e["total"][0],
                 r.at(e["kinetic"], 1), r.at(e["kinetic"], 2), e["kinetic"][-1],
                 np.max(np.abs(e["balance_residual"]))))
    r8 = Run(root, "case1_rtol1e-8")
    print("case 1 v2 at rtol 1e-8: max|residual| %.2e J" % np.max(np.abs(r8.en["balance_residual"])))

    # ---------------------------------------------------------------- normal loads
    heading("Normal loads")
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        n = r.loads()
        mm = r.win(0.8, 1.0)
        zero = ["%.3f s" % (np.sum(x <= 0.0) * (r.t[1] - r.t[0]))
                + (" in [%.3f, %.3f]" % (r.t[x <= 0.0][0], r.t[x <= 0.0][-1]) if (x <= 0.0).any()
                   else "") for x in n]
        print("%s: N(0) %.3f N; mean over [0.8,1.0) wheels 1-4 %s N; min %s, max %s N; time at"
              " N = 0: %s"
              % (tag(rd, c), n[0][0], " ".join("%.2f" % np.mean(x[mm]) for x in n),
                 " ".join("%.2f" % x.min() for x in n), " ".join("%.2f" % x.max() for x in n),
                 ", ".join(zero)))
    for rd in READINGS:
        r = runs[(rd, "case1")]
        n = r.loads()
        mm = r.win(0.8, 1.0)
        front, rear = np.mean((n[0] + n[1])[mm]), np.mean((n[2] + n[3])[mm])
        a = a_fit[rd]
        print("%s case 1, t in [0.8, 1.0): axle loads front %.2f, rear %.2f N, difference %.2f N;"
              " quasi-static 2 m_s a d / L with m_s = %.2f kg, a = %.3f m/s^2, d = %.2f m, L = %.2f"
              " m: %.2f N (d = 0: v1); pitch %.3f deg, pitch rate %.3f deg/s"
              % (rd, front, rear, rear - front, M_S, a, DEPTH if rd == "v2" else 0.0, L_AX,
                 2 * M_S * a * (DEPTH if rd == "v2" else 0.0) / L_AX,
                 deg(np.mean(r.body["pitch"][mm])), deg(np.mean(r.body["pitch_dot"][mm]))))

    # ---------------------------------------------------------------- soft springs
    heading("The paper's soft springs under v2 (traction at the contact, d = 0.10 m below G)")
    k_s = 1 / (1 / K_U + 1 / K_L)
    k_pitch = 4 * k_s * X_AX**2
    k_roll = 4 * k_s * B**2
    print("static spring forces: upper %.3f N, lower %.3f N; static sag F/K: upper %.4f m, lower"
          " %.4f m (installed at %.2f m, so free lengths %.4f and %.4f m)"
          % (F_U, F_L, F_U / K_U, F_L / K_L, L0, FREE_U, FREE_L))
    print("series stiffness per wheel %.2f N/m; pitch stiffness 4 K_s x^2 = %.2f N·m/rad; roll"
          " stiffness 4 K_s b^2 = %.2f N·m/rad" % (k_s, k_pitch, k_roll))
    for rd, c in PAIRS:
        if c == "case4":
            continue
        r = runs[(rd, c)]
        b = r.body
        a = np.polyfit(r.t[r.win(0.2, 0.8)], b["forward_speed"][r.win(0.2, 0.8)], 1)[0]
        th_qs = M_S * a * (DEPTH if rd == "v2" else 0.0) / k_pitch
        lu, ll = r.spring_lengths()
        neg = (lu < 0).any(axis=0) | (ll < 0).any(axis=0)
        mh = np.array([r.mount_height(k) for k in range(1, 5)])
        mm = r.win(0.8, 1.0)
        print("%s: at the mean pitch over [0.8,1.0) the rear mounts are 0.24 sin|pitch| = %.4f m"
              " lower than at rest (both stages together are %.2f m long at rest)"
              % (tag(rd, c), X_AX * np.sin(abs(np.mean(b["pitch"][mm]))), 2 * L0))
        print("%s: a = %.3f m/s^2, quasi-static pitch m_s a d / k_pitch = %.2f deg, simulated mean"
              " pitch over [0.8,1.0) %.2f deg; max|pitch| %.2f deg at %.3f s, max|roll| %.2f deg at"
              " %.3f s; shortest spring: upper %.4f m, lower %.4f m; some spring shorter than zero"
              " %.1f%% of the time (first at %s s); lowest mount %.4f m above the ground (wheel centre"
              " at %.2f m); mounts below the wheel centre %.1f%% of the time"
              % (tag(rd, c), a, deg(th_qs), deg(np.mean(b["pitch"][mm])),
                 deg(np.max(np.abs(b["pitch"]))), r.t[np.argmax(np.abs(b["pitch"]))],
                 deg(np.max(np.abs(b["roll"]))), r.t[np.argmax(np.abs(b["roll"]))], lu.min(),
                 ll.min(), 100 * np.mean(neg), "%.3f" % r.t[neg][0] if neg.any() else "-",
                 mh.min(), R, 100 * np.mean((mh < R).any(axis=0))))

    # ---------------------------------------------------------------- rigid
    heading("Rigid variant: case 4 vs case 1 (v2 and v1)")
    for rd in READINGS:
        a1 = runs[(rd, "case1")]
        for k in (1, 2):
            print("%s wheel %d: theta_w at 1, 2, 4 s: case1 %.2f %.2f %.2f, case4 %.2f %.2f %.2f rad"
                  % (rd, k, a1.at(a1.w(k, "theta_w"), 1), a1.at(a1.w(k, "theta_w"), 2),
                     a1.w(k, "theta_w")[-1], c4.at(c4.w(k, "theta_w"), 1),
                     c4.at(c4.w(k, "theta_w"), 2), c4.w(k, "theta_w")[-1]))
        print("%s forward speed at 1 s: case1 %.4f, case4 %.4f m/s; yaw at 2 s: case1 %.2f, case4"
              " %.2f deg; yaw at 4 s: case1 %.1f, case4 %.1f deg"
              % (rd, a1.at(a1.body["forward_speed"], 1), c4.at(c4.body["forward_speed"], 1),
                 deg(a1.at(a1.body["yaw"], 2)), deg(c4.at(c4.body["yaw"], 2)),
                 deg(a1.body["yaw"][-1]), deg(c4.body["yaw"][-1])))
        print("%s final position: case1 (%.3f, %.3f), case4 (%.3f, %.3f) m; distance between them"
              " %.3f m" % (rd, a1.body["x"][-1], a1.body["y"][-1], c4.body["x"][-1],
                          c4.body["y"][-1], np.hypot(a1.body["x"][-1] - c4.body["x"][-1],
                                                     a1.body["y"][-1] - c4.body["y"][-1])))
        for t in (1.0, 1.5, 2.0):
            print("%s t = %.1f s: distance case1-case4 %.4f m, yaw diff %.3f deg"
                  % (rd, t, np.hypot(a1.at(a1.body["x"], t) - c4.at(c4.body["x"], t),
                                     a1.at(a1.body["y"], t) - c4.at(c4.body["y"], t)),
                     deg(a1.at(a1.body["yaw"], t) - c4.at(c4.body["yaw"], t))))

    # ---------------------------------------------------------------- mounts below G (v1)
    heading("v1 with the suspension mounts 0.05 m below G (mount_z = -0.05), cases 1-3")
    mz = {c: Run(root, "mz_" + c) for c in ("case1", "case2", "case3")}
    m1, m2, m3 = mz["case1"], mz["case2"], mz["case3"]
    for c, r in mz.items():
        b = r.body
        n = [r.w(k, "normal_load") for k in range(1, 5)]
        print("%s: z in [%.5f, %.5f] m (rest %.5f), max|pitch| %.3f deg, max|roll| %.3f deg;"
              " N range over wheels [%.2f, %.2f] N; final (x, y) (%.3f, %.3f) m, yaw %.1f deg"
              % (c, b["z"].min(), b["z"].max(), b["z"][0], deg(np.max(np.abs(b["pitch"]))),
                 deg(np.max(np.abs(b["roll"]))), min(x.min() for x in n),
                 max(x.max() for x in n), b["x"][-1], b["y"][-1], deg(b["yaw"][-1])))
        mm = r.win(0.2, 0.9)
        print("   mean N over [0.2, 0.9): front wheels %.2f, rear wheels %.2f N; pitch %.3f deg"
              % (np.mean(n[0][mm]), np.mean(n[2][mm]), deg(np.mean(b["pitch"][mm]))))
    print("quasi-static load transfer per wheel with the traction 0.05 m below G: m a 0.05 / (2 x 0.48)"
          " = %.2f N (a = %.3f m/s^2 of case 1 v1)" % (m_tot * a_fit["v1"] * 0.05 / (2 * 0.48),
                                                      a_fit["v1"]))
    for (a, b) in ((0.0, 1.0), (0.0, 2.0), (0.0, 4.0)):
        mm = m1.win(a, b)
        zs = rms((m3.body["z"] - m1.body["z"])[mm])
        zf = rms((m2.body["z"] - m1.body["z"])[mm])
        ss = rms((m3.w(1, "slip_velocity") - m1.w(1, "slip_velocity"))[mm])
        sf = rms((m2.w(1, "slip_velocity") - m1.w(1, "slip_velocity"))[mm])
        print("t in [%.0f, %.0f): RMS difference of z: suspension (case3-case1) %.2e m, surface"
              " (case2-case1) %.2e m; of wheel-1 slip velocity: suspension %.3e m/s, surface %.3e"
              " m/s" % (a, b, zs, zf, ss, sf))
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
    for c, r in mz.items():
        axs[0].plot(r.t, 1e3 * (r.body["z"] - r.body["z"][0]), color=COLOR[c], label=LABEL[c])
        axs[1].plot(r.t, deg(r.body["pitch"]), color=COLOR[c], label=LABEL[c])
    axs[0].set_ylabel("z − z(0) [mm]")
    axs[1].set_ylabel("pitch [deg]")
    for ax in axs:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    fig.suptitle("v1 (traction at the mount) with the mounts 0.05 m below G (mount_z = −0.05)")
    fig.tight_layout()
    save(fig, "mount_below_g.png")

    # ---------------------------------------------------------------- solver check
    heading("Solver check: case 1 v2 at rtol 1e-6 vs 1e-8")
    for t in (1.0, 2.0, 4.0):
        print("t = %.0f s: x %.6f vs %.6f, y %.6f vs %.6f m, yaw %.4f vs %.4f deg, pitch %.4f vs"
              " %.4f deg" % (t, c1.at(c1.body["x"], t), r8.at(r8.body["x"], t),
                             c1.at(c1.body["y"], t), r8.at(r8.body["y"], t),
                             deg(c1.at(c1.body["yaw"], t)), deg(r8.at(r8.body["yaw"], t)),
                             deg(c1.at(c1.body["pitch"], t)), deg(r8.at(r8.body["pitch"], t))))

    # ---------------------------------------------------------------- lateral traction sweep
    heading("Lateral traction (v2): F_lat = 4 (case 1), 16, 56 N on loose gravel")
    lruns = {4: c1, 16: Run(root, "lat16"), 56: Run(root, "lat56")}
    for lp, r in lruns.items():
        b = r.body
        print("F_lat = %2d N: yaw at 2 s %.1f deg, at 4 s %.1f deg; max|yaw'| %.3f rad/s; yaw rate"
              " at 1.5 s %.3f rad/s; final (x, y) (%.3f, %.3f) m; max|y| %.3f m; path %.3f m;"
              " max|roll| %.2f deg; resisting moment 4 x F_lat x 0.24 = %.2f N·m"
              % (lp, deg(r.at(b["yaw"], 2)), deg(b["yaw"][-1]),
                 np.max(np.abs(b["yaw_dot"])), r.at(b["yaw_dot"], 1.5), b["x"][-1], b["y"][-1],
                 np.max(np.abs(b["y"])), r.path_length(), deg(np.max(np.abs(b["roll"]))),
                 4 * lp * 0.24))
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.8))
    for lp, r in lruns.items():
        axs[0].plot(r.body["x"], r.body["y"], label="F_lat = %d N" % lp)
        axs[1].plot(r.t, deg(r.body["yaw"]), label="F_lat = %d N" % lp)
    axs[0].set_xlabel("x [m]")
    axs[0].set_ylabel("y [m]")
    axs[0].set_aspect("equal", "datalim")
    axs[1].set_xlabel("t [s]")
    axs[1].set_ylabel("yaw [deg]")
    axs[1].set_yscale("symlog", linthresh=10)
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("Lateral traction peak F_lat on loose gravel (F_lon = 56 N), v2")
    fig.tight_layout()
    save(fig, "sens_lateral_traction.png")

    # ---------------------------------------------------------------- figures 5-12
    def wheel_pair_fig(fields, ylab, name, title, cases=("case1", "case2")):
        fig, axs = plt.subplots(2, len(cases), figsize=(4.5 * len(cases), 6.4), sharex=True)
        for row, rd in enumerate(READINGS):
            for ax, c in zip(axs[row], cases):
                r = runs[(rd, c)]
                for k, col in ((1, "C0"), (2, "C3")):
                    for fld, ls in fields:
                        ax.plot(r.t, r.w(k, fld), ls, color=col,
                                label="wheel %d %s" % (k, fld.replace("theta_", "θ").replace("_dot", "'")))
                ax.set_title("%s — %s" % (LABEL[c], rd), fontsize=8)
                ax.grid(alpha=0.3)
            axs[row][0].set_ylabel("%s\n%s" % (RLABEL[rd], ylab), fontsize=8)
        for ax in axs[-1]:
            ax.set_xlabel("t [s]")
        axs[0][0].legend(fontsize=7)
        fig.suptitle(title)
        fig.tight_layout()
        save(fig, name)

    wheel_pair_fig([("theta_w", "-"), ("theta_m", ":")], "angle [rad]", "fig05_angles.png",
                   "Fig. 5 analogue: wheel (solid) and motor (dotted) angles, wheels 1 and 2")
    wheel_pair_fig([("theta_w_dot", "-"), ("theta_m_dot", ":")], "rate [rad/s]",
                   "fig06_rates.png",
                   "Fig. 6 analogue: wheel (solid) and motor (dotted) rates, wheels 1 and 2")

    # Fig. 6 zoom: the oscillation of the rate about the motor rate (case 1, 0.1 ms output)
    fig, axs = plt.subplots(2, 2, figsize=(9, 5.8))
    for row, (rd, r) in enumerate((("v2", kruns[1000]), ("v1", rv1k))):
        for ax, (a, b) in zip(axs[row], [(0.98, 1.03), (2.0, 2.05)]):
            mm = (r.t >= a) & (r.t <= b)
            for k, col in ((1, "C0"), (2, "C3")):
                ax.plot(r.t[mm], r.w(k, "theta_w_dot")[mm], "-", color=col, label="wheel %d θw'" % k)
                ax.plot(r.t[mm], r.w(k, "theta_m_dot")[mm], ":", color="k", lw=0.8)
            ax.set_xlabel("t [s]")
            ax.set_ylabel("%s\nrate [rad/s]" % RLABEL[rd], fontsize=8)
            ax.grid(alpha=0.3)
        axs[row][0].set_title("torque switch at t = 1 s (%s)" % rd, fontsize=8)
        axs[row][1].set_title("after the torques stop at t = 2 s (%s)" % rd, fontsize=8)
    axs[0][0].legend(fontsize=7)
    fig.suptitle("Case 1, output every 0.1 ms: wheel rates (solid) about motor rates (dotted)")
    fig.tight_layout()
    save(fig, "fig06_zoom.png")

    # Fig. 7: x-y path and x(t), y(t)
    fig, axs = plt.subplots(1, 3, figsize=(13, 4))
    for i, rd in enumerate(READINGS):
        for c in CASES:
            r = runs[(rd, c)]
            axs[i].plot(r.body["x"], r.body["y"], LS[rd], color=COLOR[c], label=LABEL[c])
            axs[i].plot(r.body["x"][r.t <= 2.0][-1], r.body["y"][r.t <= 2.0][-1], "o",
                        color=COLOR[c], ms=3)
            axs[2].plot(r.t, r.body["x"], LS[rd], color=COLOR[c],
                        label="%s %s" % (c, rd) if c != "case4" or rd == "v2" else None)
        axs[i].set_xlabel("x [m]")
        axs[i].set_ylabel("y [m]")
        axs[i].set_aspect("equal", "datalim")
        axs[i].set_title("path of G, %s (dot: t = 2 s)" % RLABEL[rd], fontsize=8)
        axs[i].grid(alpha=0.3)
    axs[0].legend(fontsize=7)
    axs[2].set_xlabel("t [s]")
    axs[2].set_ylabel("x [m]")
    axs[2].set_title("x(t): v2 solid, v1 dashed", fontsize=8)
    axs[2].legend(fontsize=7)
    axs[2].grid(alpha=0.3)
    fig.suptitle("Fig. 7 analogue: motion in the plane (v1: cases 1, 3 and 4 coincide)")
    fig.tight_layout()
    save(fig, "fig07_path.png")

    # Fig. 8: wheels 1-4, with and without suspension
    fig, axs = plt.subplots(1, 3, figsize=(12, 3.6), sharey=True)
    for ax, (rd, c) in zip(axs, (("v2", "case1"), ("v1", "case1"), ("v2", "case4"))):
        r = runs[(rd, c)]
        for k, ls in ((1, "-"), (2, "-"), (3, "--"), (4, "--")):
            ax.plot(r.t, r.w(k, "theta_w"), ls, color="C0" if k % 2 else "C3", label="wheel %d" % k)
        ax.set_title(LABEL[c] + ("" if c == "case4" else " — " + rd), fontsize=8)
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axs[0].set_ylabel("θw [rad]")
    axs[0].legend(fontsize=7)
    fig.suptitle("Fig. 8 analogue: wheel angles of wheels 1-4 (1, 3 right; 2, 4 left)")
    fig.tight_layout()
    save(fig, "fig08_wheels.png")

    def slip_fig(field, ylab, name, title):
        fig, axs = plt.subplots(2, 2, figsize=(9, 6.2), sharex=True)
        for row, rd in enumerate(READINGS):
            for ax, k in zip(axs[row], (1, 2)):
                for c in ("case1", "case2", "case3"):
                    ax.plot(runs[(rd, c)].t, runs[(rd, c)].w(k, field), color=COLOR[c],
                            label=LABEL[c])
                ax.set_title("wheel %d — %s" % (k, RLABEL[rd]), fontsize=8)
                ax.set_ylabel(ylab)
                ax.grid(alpha=0.3)
        for ax in axs[-1]:
            ax.set_xlabel("t [s]")
        axs[0][0].legend(fontsize=7)
        fig.suptitle(title)
        fig.tight_layout()
        save(fig, name)

    slip_fig("eta", "η [m]", "fig09_lateral_slip.png",
             "Fig. 9 analogue: lateral slip (lateral travel η) of wheels 1 and 2")
    slip_fig("longitudinal_slip", "r θw − ρ [m]", "fig10_longitudinal_slip.png",
             "Fig. 10 analogue: longitudinal slip (r θw − ρ) of wheels 1 and 2")
    slip_fig("slip_velocity", "r θw' − ρ' [m/s]", "fig11_slip_velocity.png",
             "Fig. 11 analogue: longitudinal slip velocity of wheels 1 and 2")

    # Fig. 12: z, pitch, roll and a mount height, cases 1, 3, 4 under both readings (+ case 2)
    fig, axs = plt.subplots(2, 2, figsize=(10, 6.4), sharex=True)
    keys = [("v2", "case1"), ("v2", "case3"), ("v2", "case2"), ("v1", "case1"), ("v1", "case3"),
            ("v1", "case2"), ("v2", "case4")]
    for rd, c in keys:
        r = runs[(rd, c)]
        lab = LABEL[c] + ("" if c == "case4" else " — " + rd)
        lw = 0.8 if c == "case2" else 1.0
        axs[0][0].plot(r.t, 1e3 * (r.body["z"] - r.body["z"][0]), LS[rd], color=COLOR[c], lw=lw,
                       label=lab)
        axs[0][1].plot(r.t, deg(r.body["pitch"]), LS[rd], color=COLOR[c], lw=lw, label=lab)
        axs[1][0].plot(r.t, deg(r.body["roll"]), LS[rd], color=COLOR[c], lw=lw, label=lab)
        axs[1][1].plot(r.t, 1e3 * r.mount_height(3), LS[rd], color=COLOR[c], lw=lw, label=lab)
    axs[1][1].axhline(1e3 * R, color="k", lw=0.6, ls=":")
    axs[1][1].axhline(0.0, color="k", lw=0.6)
    axs[1][1].text(0.05, 1e3 * R + 4, "wheel centre", fontsize=7)
    axs[0][0].set_ylabel("z − z(0) [mm]")
    axs[0][0].set_ylim(-1, 1)
    axs[0][1].set_ylabel("pitch [deg] (negative: nose up)")
    axs[1][0].set_ylabel("roll [deg]")
    axs[1][1].set_ylabel("height of the wheel-3 (rear right) mount [mm]")
    axs[0][0].set_title("height of G: flat in every case, both readings", fontsize=8)
    axs[0][1].set_title("pitch", fontsize=8)
    axs[1][0].set_title("roll", fontsize=8)
    axs[1][1].set_title("rear-right suspension mount above the ground", fontsize=8)
    for ax in axs.flat:
        ax.grid(alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("t [s]")
    axs[0][1].legend(fontsize=7)
    fig.suptitle("Fig. 12 analogue: vertical motion, v2 (solid, contact) vs v1 (dashed, mount)")
    fig.tight_layout()
    save(fig, "fig12_z.png")

    # normal loads
    fig, axs = plt.subplots(2, 2, figsize=(9, 6.2), sharey=True, sharex=True)
    for row, rd in enumerate(READINGS):
        for ax, c in zip(axs[row], ("case1", "case2")):
            r = runs[(rd, c)]
            for k in range(1, 5):
                ax.plot(r.t, r.w(k, "normal_load"), label="wheel %d" % k)
            ax.plot(c4.t, c4.w(1, "normal_load"), "k:", label="rigid (case 4)")
            ax.set_title("%s — %s" % (LABEL[c], RLABEL[rd]), fontsize=8)
            ax.grid(alpha=0.3)
        axs[row][0].set_ylabel("normal load N [N]")
    for ax in axs[-1]:
        ax.set_xlabel("t [s]")
    axs[0][0].legend(fontsize=7)
    fig.suptitle("Normal loads: v2 (contact, top) and v1 (mount, bottom)")
    fig.tight_layout()
    save(fig, "normal_loads.png")

    # energy
    fig, axs = plt.subplots(1, 2, figsize=(9, 3.6))
    for rd, c in PAIRS:
        r = runs[(rd, c)]
        e = r.en
        t = r.t
        lab = LABEL[c] + ("" if c == "case4" else " — " + rd)
        axs[0].plot(t, e["input_work"], LS[rd], color=COLOR[c], label=lab + ": W_in")
        axs[0].plot(t, e["dissipated"], LS[rd], color=COLOR[c], lw=0.6)
        axs[1].plot(t, e["balance_residual"], LS[rd], color=COLOR[c], label=lab)
    axs[0].set_ylabel("J  (thick W_in, thin W_diss)")
    axs[1].set_ylabel("residual E−E0−(W_in−W_diss) [J]")
    for ax in axs:
        ax.set_xlabel("t [s]")
        ax.grid(alpha=0.3)
    axs[1].legend(fontsize=6)
    fig.suptitle("Energy balance (v2 solid, v1 dashed)")
    fig.tight_layout()
    save(fig, "energy.png")


if __name__ == "__main__":
    main()
