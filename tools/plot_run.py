#!/usr/bin/env python3
"""plot_run.py RUN_DIR [--out DIR]: PNG figures of a `phui run --out RUN_DIR` directory.

The layout follows the paper's figure for the scenario named in RUN_DIR/scenario.json:
  paper-hil-sec7                 Fig. 5  (F_ext and button states, F_int/F_dis per axis,
                                          admittance reference, torques)
  paper-estimator-sec8-force     Fig. 7  (applied vs estimated force per axis)
  paper-estimator-sec8-torque-*  Fig. 8/9 (applied vs estimated torque per axis)
  paper-phui-sec9-1              Fig. 10 (buttons, XY path, F_int, F_dis, reference, torques)
  paper-tracking-sec9-2-*        Fig. 11 (XY: actual vs desired, F_int, F_dis)
anything else                    an overview (position, forces, buttons) per vehicle.
Writes RUN_DIR/<figure>.png (or into --out) and prints the files written.
Needs matplotlib (Debian: python3-matplotlib); uses the Agg backend (no display).
"""
import argparse
import csv
import json
import math
import os
import sys

try:
    import matplotlib
except ImportError:  # e.g. a pyenv python3 first on PATH: use the system one (python3-matplotlib)
    if os.path.exists("/usr/bin/python3") and os.path.realpath(sys.executable) != os.path.realpath("/usr/bin/python3"):
        os.execv("/usr/bin/python3", ["/usr/bin/python3"] + sys.argv)
    sys.exit("plot_run.py: needs matplotlib (Debian: apt-get install python3-matplotlib)")

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

AXES = ("x", "y", "z")
SENSOR_STYLE = {  # Fig. 5 caption: s1..s8 colours and line styles
    1: ("red", "--"), 2: ("green", "--"), 3: ("red", "-"), 4: ("green", "-"),
    5: ("blue", "-"), 6: ("blue", "--"), 7: ("magenta", "-"), 8: ("gold", "-"),
}


def read_csv(path):
    with open(path, newline="") as f:
        reader = csv.reader(f)
        header = next(reader)
        cols = {h: [] for h in header}
        for row in reader:
            for h, v in zip(header, row):
                try:
                    cols[h].append(float(v))
                except ValueError:
                    cols[h].append(math.nan)
    return cols


def load_run(run_dir):
    with open(os.path.join(run_dir, "scenario.json")) as f:
        scenario = json.load(f)
    summary = None
    if os.path.exists(os.path.join(run_dir, "summary.json")):
        with open(os.path.join(run_dir, "summary.json")) as f:
            summary = json.load(f)
    vehicles = {}
    for v in scenario["vehicles"]:
        name = v["name"]
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
        path = os.path.join(run_dir, f"telemetry_{safe}.csv")
        if os.path.exists(path):
            vehicles[name] = read_csv(path)
    return scenario, summary, vehicles


def n_sensors(t):
    return sum(1 for k in t if k.startswith("button.s"))


def buttons(ax, t, scale=1.0, offset=0.0, label=True):
    """Sensor activation as steps (Fig. 5(a)-(c) style), scaled to the force axis."""
    for i in range(1, n_sensors(t) + 1):
        col = t[f"button.s{i}"]
        if not any(v > 0 for v in col):
            continue
        colour, style = SENSOR_STYLE.get(i, ("grey", ":"))
        ax.step(t["t_s"], [offset + scale * (v > 0) for v in col], where="post", color=colour,
                linestyle=style, linewidth=0.9, label=f"s{i}" if label else None)


def finish(fig, path, written):
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)


def fig5_hil(t, out, written):
    fig, ax = plt.subplots(4, 3, figsize=(15, 13), sharex=True)
    for k, a in enumerate(AXES):
        # (a)-(c): applied external force (truth) and sensor activation
        p = ax[0][k]
        p.plot(t["t_s"], t[f"F_ext_true_H.{a}"], color="black", label=f"F_ext_{a} (applied)")
        buttons(p, t, scale=1.0)
        p.set_ylabel("N / active")
        p.set_title(f"({'abc'[k]}) external force {a} and sensor states")
        # (d)-(f): estimated interaction (red) and disturbance (green)
        p = ax[1][k]
        p.plot(t["t_s"], t[f"F_int_H.{a}"], color="red", label=f"F̂_int_{a}")
        p.plot(t["t_s"], t[f"F_dis_H.{a}"], color="green", label=f"F̂_dis_{a}")
        p.set_ylabel("N")
        p.set_title(f"({'def'[k]}) interaction / disturbance force {a}")
        # (g)-(i): admittance reference
        p = ax[2][k]
        p.plot(t["t_s"], t[f"a_a_W.{a}"], color="red", label=f"p̈_a {a} [m/s²]")
        p.plot(t["t_s"], t[f"v_a_W.{a}"], color="green", label=f"ṗ_a {a} [m/s]")
        p.plot(t["t_s"], t[f"p_a_W.{a}"], color="blue", label=f"p_a {a} [m]")
        p.set_title(f"({'ghi'[k]}) admittance reference {a}")
        # (j)-(l): torques: interaction (green) and disturbance (red) as in the caption
        p = ax[3][k]
        p.plot(t["t_s"], t[f"tau_dis_B.{a}"], color="red", label=f"τ̂_dis_{a}")
        p.plot(t["t_s"], t[f"tau_int_B.{a}"], color="green", label=f"τ̂_int_{a}")
        p.set_ylabel("N m")
        p.set_xlabel("t [s]")
        p.set_title(f"({'jkl'[k]}) interaction / disturbance torque {a}")
    for row in ax:
        for p in row:
            p.grid(alpha=0.3)
            p.legend(fontsize=7, loc="best")
    fig.suptitle("Fig. 5 — hardware-in-the-loop: F_ext = (2, −2, 0) N from 8.5 s, buttons pressed")
    finish(fig, os.path.join(out, "fig5_hil.png"), written)


def fig_estimator(t, out, written, torque, title, name):
    q, unit = ("tau_ext", "N m") if torque else ("F_ext", "N")
    frame = "B" if torque else "H"
    colours = ("red", "green", "blue")
    fig, ax = plt.subplots(3, 1, figsize=(11, 9), sharex=True)
    for k, a in enumerate(AXES):
        p = ax[k]
        p.plot(t["t_s"], t[f"{q}_true_{frame}.{a}"], "k--", label=f"applied {q}_{a}")
        p.plot(t["t_s"], t[f"{q}_{frame}.{a}"], color=colours[k], linewidth=0.8, label=f"estimated {q}_{a}")
        p.set_ylabel(unit)
        p.grid(alpha=0.3)
        p.legend(fontsize=8, loc="best")
    ax[-1].set_xlabel("t [s]")
    fig.suptitle(title)
    finish(fig, os.path.join(out, name), written)


def fig10(t, out, written, contacts):
    fig = plt.figure(figsize=(15, 13))
    g = fig.add_gridspec(5, 2)
    p = fig.add_subplot(g[0, 0])
    buttons(p, t)
    p.set_title("(a) sensor activation")
    p.legend(fontsize=7, ncol=4)
    q = fig.add_subplot(g[0, 1])
    q.plot(t["p_W.x"], t["p_W.y"], color="red", linewidth=0.8, label="UAV")
    q.plot(t["p_d_W.x"], t["p_d_W.y"], "b+", markersize=10, label="hover point")
    for c in contacts or []:
        i = min(range(len(t["t_s"])), key=lambda j: abs(t["t_s"][j] - c["t_start_s"]))
        q.plot(t["p_W.x"][i], t["p_W.y"][i], "k.", markersize=4)
    q.set_aspect("equal", adjustable="datalim")
    q.set_title("(b) XY position (dots: contacts)")
    q.legend(fontsize=7)
    rows = [("F_int_H", "(c)/(d) estimated interaction force", "red"),
            ("F_dis_H", "(e)/(f) estimated disturbance force", "green")]
    for r, (sig, title, colour) in enumerate(rows, start=1):
        for k, a in enumerate(AXES[:2]):
            p = fig.add_subplot(g[r, k])
            p.plot(t["t_s"], t[f"{sig}.{a}"], color=colour, linewidth=0.8)
            p.plot(t["t_s"], t[f"{sig.replace('_H', '_true_H')}.{a}"], color="black", linewidth=0.5, alpha=0.5,
                   label="truth")
            # impacts make the true force spike to tens of newtons for a few ms: scale to the estimate
            peak = max([abs(v) for v in t[f"{sig}.{a}"] if not math.isnan(v)] + [0.5])
            p.set_ylim(-1.3 * peak, 1.3 * peak)
            p.set_title(f"{title} {a} [N] (truth clipped)")
            p.legend(fontsize=7)
    for k, a in enumerate(AXES[:2]):
        p = fig.add_subplot(g[3, k])
        p.plot(t["t_s"], t[f"a_a_W.{a}"], color="red", label="p̈_a")
        p.plot(t["t_s"], t[f"v_a_W.{a}"], color="green", label="ṗ_a")
        p.plot(t["t_s"], t[f"p_a_W.{a}"], color="blue", label="p_a")
        p.set_title(f"({'gh'[k]}) admittance reference {a}")
        p.legend(fontsize=7)
        p = fig.add_subplot(g[4, k])
        p.plot(t["t_s"], t[f"tau_dis_B.{a}"], color="green", linewidth=0.8)
        p.set_title(f"({'ij'[k]}) estimated disturbance torque {a} [N m]")
        p.set_xlabel("t [s]")
    for a in fig.axes:
        a.grid(alpha=0.3)
    fig.suptitle("Fig. 10 — hovering with σ = 0: impacts, continuous pushes, two contacts at once")
    finish(fig, os.path.join(out, "fig10_phui.png"), written)


def fig11(t, out, written, sigma):
    fig = plt.figure(figsize=(13, 11))
    g = fig.add_gridspec(3, 2)
    q = fig.add_subplot(g[0:2, 0])
    q.plot(t["p_d_W.x"], t["p_d_W.y"], color="blue", linewidth=1.0, label="desired p_d")
    q.plot(t["p_a_W.x"], t["p_a_W.y"], color="cyan", linewidth=0.6, linestyle="--", label="admittance p_a")
    q.plot(t["p_W.x"], t["p_W.y"], color="red", linewidth=0.8, label="actual p")
    pushing = [i for i, v in enumerate(t["button.s1"]) if any(t[f"button.s{k}"][i] > 0 for k in range(1, n_sensors(t) + 1))]
    q.plot([t["p_W.x"][i] for i in pushing], [t["p_W.y"][i] for i in pushing], "k.", markersize=3, label="pushed")
    q.set_aspect("equal", adjustable="datalim")
    q.set_xlabel("x [m]")
    q.set_ylabel("y [m]")
    q.set_title(f"XY, σ = {sigma}")
    q.legend(fontsize=8)
    p = fig.add_subplot(g[0, 1])
    p.plot(t["t_s"], t["F_int_H.x"], color="red", label="F̂_int_x")
    p.plot(t["t_s"], t["F_int_H.y"], color="green", label="F̂_int_y")
    p.set_title("estimated interaction force [N]")
    p.legend(fontsize=8)
    p = fig.add_subplot(g[1, 1])
    p.plot(t["t_s"], t["F_dis_H.x"], color="red", label="F̂_dis_x")
    p.plot(t["t_s"], t["F_dis_H.y"], color="green", label="F̂_dis_y")
    p.set_title("estimated disturbance force [N]")
    p.legend(fontsize=8)
    p = fig.add_subplot(g[2, :])
    p.plot(t["t_s"], t["err_p_d.norm"], color="black", label="|p − p_d|")
    p.plot(t["t_s"], t["err_p_a.norm"], color="grey", label="|p − p_a|")
    p.set_title("deviation from the circle [m]")
    p.set_xlabel("t [s]")
    p.legend(fontsize=8)
    for a in fig.axes:
        a.grid(alpha=0.3)
    fig.suptitle(f"Fig. 11 — circle of 3 m at 0.3 m/s with pushes, admittance stiffness σ = {sigma}")
    finish(fig, os.path.join(out, f"fig11_tracking_sigma{sigma}.png"), written)


def overview(name, t, out, written):
    fig, ax = plt.subplots(4, 1, figsize=(12, 12), sharex=True)
    for a, c in zip(AXES, ("red", "green", "blue")):
        ax[0].plot(t["t_s"], t[f"p_W.{a}"], color=c, label=f"p_{a}")
        ax[0].plot(t["t_s"], t[f"p_d_W.{a}"], color=c, linestyle="--", linewidth=0.7, label=f"p_d {a}")
        ax[1].plot(t["t_s"], t[f"F_int_H.{a}"], color=c, label=f"F̂_int_{a}")
        ax[1].plot(t["t_s"], t[f"F_int_true_H.{a}"], color=c, linestyle=":", linewidth=0.7)
        ax[2].plot(t["t_s"], t[f"F_dis_H.{a}"], color=c, label=f"F̂_dis_{a}")
        ax[2].plot(t["t_s"], t[f"F_dis_true_H.{a}"], color=c, linestyle=":", linewidth=0.7)
    buttons(ax[3], t)
    ax[0].set_title(f"{name}: position (dashed: desired) [m]")
    ax[1].set_title("interaction force: estimate (dotted: truth) [N]")
    ax[2].set_title("disturbance force: estimate (dotted: truth) [N]")
    ax[3].set_title("buttons")
    ax[3].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, ncol=3)
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name)
    finish(fig, os.path.join(out, f"overview_{safe}.png"), written)


def xy_all(vehicles, out, written, title):
    fig, ax = plt.subplots(figsize=(8, 8))
    for name, t in vehicles.items():
        ax.plot(t["p_W.x"], t["p_W.y"], linewidth=0.8, label=name)
        ax.plot(t["p_d_W.x"], t["p_d_W.y"], linewidth=0.5, linestyle="--", color="grey")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title(title)
    finish(fig, os.path.join(out, "xy_vehicles.png"), written)


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--out", help="folder for the PNGs (default: RUN_DIR)")
    args = ap.parse_args(argv)
    try:
        scenario, summary, vehicles = load_run(args.run_dir)
    except (OSError, ValueError, KeyError) as e:
        print(f"plot_run.py: {args.run_dir}: not a run directory ({e})", file=sys.stderr)
        return 2
    if not vehicles:
        print(f"plot_run.py: {args.run_dir}: no telemetry CSV", file=sys.stderr)
        return 2
    out = args.out or args.run_dir
    os.makedirs(out, exist_ok=True)
    name = scenario.get("name", "")
    first_name, first = next(iter(vehicles.items()))
    contacts = (summary or {}).get("vehicles", {}).get(first_name, {}).get("contacts", [])
    written = []
    if name == "paper-hil-sec7":
        fig5_hil(first, out, written)
    elif name == "paper-estimator-sec8-force":
        fig_estimator(first, out, written, False, "Fig. 7 — known forces: applied (dashed) vs estimated F̂_ext [N]",
                      "fig7_force.png")
    elif name == "paper-estimator-sec8-torque-x":
        fig_estimator(first, out, written, True, "Fig. 8 — known torque about x: applied (dashed) vs estimated τ̂_ext",
                      "fig8_torque_x.png")
    elif name == "paper-estimator-sec8-torque-z":
        fig_estimator(first, out, written, True, "Fig. 9 — known torque about z: applied (dashed) vs estimated τ̂_ext",
                      "fig9_torque_z.png")
    elif name == "paper-phui-sec9-1":
        fig10(first, out, written, contacts)
    elif name.startswith("paper-tracking-sec9-2-sigma"):
        fig11(first, out, written, name[len("paper-tracking-sec9-2-sigma"):])
    else:
        for vname, t in vehicles.items():
            overview(vname, t, out, written)
        if len(vehicles) > 1:
            xy_all(vehicles, out, written, f"{name}: XY paths (dashed: desired)")
    for w in written:
        print(w)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
