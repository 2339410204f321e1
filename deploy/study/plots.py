#!/usr/bin/python3
"""The study's figures as PNG, laid out like the paper's, from the CSVs of a
study folder (deploy/study/experiments.py):

    deploy/study/plots.py runs/quick [--out runs/quick/figures] [--smooth 25]

Writes:
  training_reward.png, training_coverage.png      per episode, one panel per scenario,
  training_handoffs.png, training_energy_efficiency.png
                                                  mean over seeds with a 95% confidence band,
                                                  phase boundaries dashed
  resilience_<scenario>.png                       coverage and Jain's index per slot around
                                                  the failure, mean +- standard deviation
  resilience_map_<scenario>.png                   top-down: UAV trajectories, users by serving
                                                  node, the failed UAV, in one resilience episode
It prints each file it writes; missing data is reported and skipped.
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools.methods import LEARNED, color, label  # noqa: E402
from tagtools.runs import failure_slot  # noqa: E402
from tagtools.stats import mean_and_ci, smooth  # noqa: E402
from tagtools.study import open_study  # noqa: E402

COLORS = {"tag-mappo": "#d62728", "mlp-mappo": "#1f77b4", "qmix": "#2ca02c",
          "kmeans": "#ff7f0e", "greedy": "#000000", "hover": "#7f7f7f",
          "random": "#9467bd"}
TRAINING_FIGURES = [
    ("reward", "training_reward.png", "episode reward", 1.0),
    ("coverage", "training_coverage.png", "coverage", 1.0),
    ("handoffs", "training_handoffs.png", "handoffs per episode", 1.0),
    ("energy_efficiency_bps_per_w", "training_energy_efficiency.png",
     "energy efficiency (Mbit/J)", 1e-6),
]


def training_figure(study, column, filename, ylabel, scale, window, out_dir):
    scenarios = study.scenarios(study.training)
    if not scenarios:
        return None
    width = max(7.5, 5.2 * len(scenarios))  # room for the title over one panel
    fig, axes = plt.subplots(1, len(scenarios), figsize=(width, 4.2), squeeze=False)
    for ax, scenario in zip(axes[0], scenarios):
        by_method = study.training[scenario]
        for method in study.methods(by_method):
            seeds = by_method[method]
            series = [smooth(c[column] * scale, window) for c in seeds.values()]
            mean, half = mean_and_ci(series)
            x = np.arange(len(mean))
            ax.plot(x, mean, color=color(method, COLORS), lw=1.4,
                    label=f"{label(method)} (n={len(series)})")
            ax.fill_between(x, mean - half, mean + half, color=color(method, COLORS), alpha=0.18, lw=0)
        for name, ep in sorted(study.phase_boundaries(scenario).items(), key=lambda kv: kv[1]):
            ax.axvline(ep, color="k", ls="--", lw=0.9)
            ax.text(ep, 0.98, f" {name}", transform=ax.get_xaxis_transform(), va="top",
                    fontsize=8)
        ax.set_title(scenario.capitalize())
        ax.set_xlabel("episode")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    handles, labels = axes[0][0].get_legend_handles_labels()
    ncol = len(labels) if len(scenarios) > 1 else 3  # one panel: the legend wraps
    rows = -(-len(labels) // ncol)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.suptitle(f"Training: {ylabel} (moving average of {window}; band: 95% CI over seeds)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0.065 * rows, 1, 1))
    path = os.path.join(out_dir, filename)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def resilience_figure(study, scenario, out_dir):
    by_method = study.traces[scenario]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    fail_slot = None
    for method in study.methods(by_method):
        episodes = by_method[method]
        for ax, column in zip(axes, ("coverage", "jain")):
            stack = np.vstack([e[column] for e in episodes])
            mean, std = stack.mean(axis=0), stack.std(axis=0)
            x = episodes[0]["slot"]
            ax.plot(x, mean, color=color(method, COLORS), lw=1.3,
                    label=f"{label(method)} (n={len(episodes)})")
            ax.fill_between(x, mean - std, mean + std, color=color(method, COLORS), alpha=0.15, lw=0)
        fail_slot = fail_slot if fail_slot is not None else failure_slot(episodes[0])
    for ax, ylabel in zip(axes, ("coverage", "Jain's fairness index")):
        if fail_slot is not None:
            ax.axvline(fail_slot, color="k", ls="--", lw=0.9)
            ax.text(fail_slot, 0.02, " UAV failure", transform=ax.get_xaxis_transform(), fontsize=8)
        ax.set_xlabel("slot")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Resilience, {scenario}: a random UAV fails at t = {fail_slot} "
                 f"(mean +- std over runs)", fontsize=10)
    fig.tight_layout()
    path = os.path.join(out_dir, f"resilience_{scenario}.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def resilience_map(study, scenario, out_dir):
    by_method = study.traces[scenario]
    # The map shows the first method present of the learned ones, else K-Means.
    method = next((m for m in LEARNED + ("kmeans",) if m in by_method), None)
    if method is None:
        return None
    episode = by_method[method][0]
    seed = episode["seed"]
    k_count = sum(1 for key in episode if key.startswith("uav") and key.endswith("_alive"))
    fail_slot = failure_slot(episode)
    fig, ax = plt.subplots(figsize=(9.0, 6.0))
    users = study.users.get(scenario, {}).get(method, {}).get(seed)
    if users:
        sel_ep = users["episode"] == episode["episode"][0]
        slots = np.unique(users["slot"][sel_ep])
        last = slots.max()
        if fail_slot is not None and fail_slot in slots:
            s = sel_ep & (users["slot"] == fail_slot)
            ax.scatter(users["x_m"][s], users["y_m"][s], s=6, c="#cccccc",
                       label=f"users at t = {fail_slot}")
        s = sel_ep & (users["slot"] == last)
        node = users["serving_node"][s]
        cmap = plt.get_cmap("tab10")
        for n in np.unique(node):
            sel = node == n
            name = "GBS" if n == 0 else f"UAV {int(n) - 1}"
            ax.scatter(users["x_m"][s][sel], users["y_m"][s][sel], s=9, color=cmap(int(n) % 10),
                       label=f"users served by {name} (t = {int(last)})")
    for k in range(k_count):
        x, y, alive = episode[f"uav{k}_x"], episode[f"uav{k}_y"], episode[f"uav{k}_alive"]
        up = alive > 0
        ax.plot(x[up], y[up], color=plt.get_cmap("tab10")((k + 1) % 10), lw=1.2)
        ax.scatter(x[0], y[0], marker="^", color="k", s=18)
        if not up.all():
            i = int(np.argmax(~up))
            ax.scatter(x[i], y[i], marker="X", color="k", s=120, zorder=5,
                       label=f"UAV {k} fails (t = {int(episode['slot'][i])})")
        else:
            ax.scatter(x[-1], y[-1], marker="o", color=plt.get_cmap("tab10")((k + 1) % 10), s=40,
                       edgecolor="k", zorder=5)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0))  # off the map
    ax.set_title(f"{label(method)}, {scenario}, resilience episode (seed {seed}): "
                 "UAV tracks (^ start)", fontsize=9)
    fig.tight_layout()
    path = os.path.join(out_dir, f"resilience_map_{scenario}.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study", help="a study folder (with train/ and resilience/)")
    p.add_argument("--out", help="output folder (default: <study>/figures)")
    p.add_argument("--smooth", type=int, help="moving-average window (default: episodes / 40)")
    args = p.parse_args()
    study = open_study(args.study, "plots")
    out = args.out or os.path.join(args.study, "figures")
    os.makedirs(out, exist_ok=True)
    longest = max((len(c["episode"]) for sc in study.training.values() for m in sc.values()
                   for c in m.values()), default=1)
    window = args.smooth or max(1, longest // 40)
    written = []
    for column, filename, ylabel, scale in TRAINING_FIGURES:
        path = training_figure(study, column, filename, ylabel, scale, window, out)
        if path:
            written.append(path)
    if not study.training:
        print("plots: no training runs: training figures skipped")
    for scenario in study.scenarios(study.traces):
        written.append(resilience_figure(study, scenario, out))
        path = resilience_map(study, scenario, out)
        if path:
            written.append(path)
    if not study.traces:
        print("plots: no resilience runs: resilience figures skipped")
    for path in written:
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
