#!/usr/bin/python3
"""The claims table: each headline claim of the paper beside the value this
study measured, computed from its CSVs (nothing is typed in).

    deploy/claims.py runs/quick [--out runs/quick/claims.md] [--plan-name quick]

Definitions (f: the failure slot of a resilience episode, T: its slots):
  pre-failure coverage     mean coverage over slots [f-10, f)
  restored share           mean coverage over slots [f+11, f+15] / pre-failure coverage
  slots to 90 %            first s >= f whose 5-slot mean coverage [s, s+5) is >= 0.9 x
                           pre-failure coverage, minus f
  Jain before / after      mean Jain index over slots [f-30, f) / [T-30, T)
  end of training          the last 20 % of a run's training episodes (per seed), then the
                           mean and standard deviation over seeds
Spreads are standard deviations over seeds (training) or over episodes (resilience).
"""
import argparse
import datetime
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from study_data import METHOD_LABEL, episode_recovery, open_study  # noqa: E402

TAIL_SHARE = 0.2


def fmt(values, scale=1.0, digits=3, unit=""):
    v = np.asarray(values, dtype=float) * scale
    if len(v) == 0:
        return "n/a"
    spread = f" ± {v.std(ddof=1):.{digits}f}" if len(v) > 1 else ""
    return f"{v.mean():.{digits}f}{spread}{unit} (n={len(v)})"


def end_of_training(study, scenario, method, column):
    """Per seed: the mean of `column` over the last 20 % of training episodes."""
    runs = study.training.get(scenario, {}).get(method, {})
    out = []
    for cols in runs.values():
        x = cols[column]
        tail = max(1, int(round(len(x) * TAIL_SHARE)))
        out.append(float(np.mean(x[-tail:])))
    return out


def resilience_stats(study, scenario, method):
    episodes = study.traces.get(scenario, {}).get(method, [])
    numbers = [episode_recovery(study, e) for e in episodes]
    keys = ("share", "to90", "dip", "jain_before", "jain_after", "handoffs", "ee")
    out = {k: [n[k] for n in numbers if k in n] for k in keys}
    out["n"] = len(episodes)
    return out


def verdict(ok, partly=False):
    return "agrees" if ok else ("partly" if partly else "**disagrees**")


def handoff_row(claim, tag, mlp):
    reduction = 1 - np.mean(tag) / np.mean(mlp)
    return (claim, "TAG-MAPPO up to 50 % fewer than MLP-MAPPO",
            f"TAG {fmt(tag, digits=0)}, MLP {fmt(mlp, digits=0)}: {100 * reduction:.0f} % fewer",
            verdict(reduction >= 0.45, reduction > 0))


def ee_row(claim, tag, kmeans):
    ratio = np.mean(tag) / np.mean(kmeans)
    return (claim, "TAG-MAPPO about 5 vs K-Means 3.4 (1.47x)",
            f"TAG {fmt(tag, 1e-6)}, K-Means {fmt(kmeans, 1e-6)}: {ratio:.2f}x",
            verdict(ratio >= 1.3, ratio > 1.0))


def build_table(study):
    rows = []  # (claim, paper, ours, verdict)
    scenarios = [s for s in ("urban", "suburban", "rural")
                 if s in study.training or s in study.traces]

    # 1. Recovery after the failure at t = 100.
    for scenario in scenarios:
        for method in ("tag-mappo", "mlp-mappo", "qmix", "kmeans"):
            r = resilience_stats(study, scenario, method)
            if not r["share"]:
                continue
            share, to90 = np.array(r["share"]), np.array(r["to90"])
            ours = (f"restored {fmt(share * 100, digits=1, unit=' %')}; slots to 90 %: median "
                    f"{np.median(to90):.0f} (max {to90.max():.0f}); lowest dip {fmt(np.array(r['dip']) * 100, digits=1, unit=' %')}")
            ok = share.mean() >= 0.9 and np.median(to90) <= 15
            paper = "over 90 % within 15 slots" if method == "tag-mappo" else (
                "QMIX unusable after a failure (fixed mixer)" if method == "qmix" else "(not claimed)")
            v = verdict(ok) if method == "tag-mappo" else (
                "differs: our masked QMIX keeps working" if method == "qmix" else "-")
            rows.append((f"Coverage restored after the failure, {METHOD_LABEL[method]}, {scenario}",
                         paper, ours, v))

    # 2. Handoffs, TAG-MAPPO against the MLP baseline.
    for scenario in scenarios:
        tag = end_of_training(study, scenario, "tag-mappo", "handoffs")
        mlp = end_of_training(study, scenario, "mlp-mappo", "handoffs")
        if not tag or not mlp:
            continue
        rows.append(handoff_row(f"Handoffs per episode, end of training, {scenario}", tag, mlp))
        rt = resilience_stats(study, scenario, "tag-mappo")["handoffs"]
        rm = resilience_stats(study, scenario, "mlp-mappo")["handoffs"]
        if rt and rm:
            rows.append(handoff_row(f"Handoffs per episode, greedy evaluation, {scenario}", rt, rm))

    # 3. Energy efficiency against K-Means in urban.
    tag = end_of_training(study, "urban", "tag-mappo", "energy_efficiency_bps_per_w")
    km = end_of_training(study, "urban", "kmeans", "energy_efficiency_bps_per_w")
    if tag and km:
        rows.append(ee_row("Energy efficiency, urban, end of training (Mbit/J = Mbit/s/W)", tag, km))
    rt = resilience_stats(study, "urban", "tag-mappo")["ee"]
    rk = resilience_stats(study, "urban", "kmeans")["ee"]
    if rt and rk:
        rows.append(ee_row("Energy efficiency, urban, greedy evaluation (Mbit/J)", rt, rk))

    # 4. Jain's index after the failure against before it, urban.
    r = resilience_stats(study, "urban", "tag-mappo")
    if r["jain_before"]:
        before, after = np.array(r["jain_before"]), np.array(r["jain_after"])
        rose = float(np.mean(after > before))
        rows.append(("Jain's index after vs before the failure, TAG-MAPPO, urban",
                     "rises after the failure",
                     f"before {fmt(before)}, after {fmt(after)}; rose in {100 * rose:.0f} % of episodes",
                     verdict(after.mean() > before.mean())))

    # 5. TAG-MAPPO beats the learned baselines (the paper's overall claim).
    for scenario in scenarios:
        tag = end_of_training(study, scenario, "tag-mappo", "coverage")
        if not tag:
            continue
        parts, wins = [f"TAG {fmt(tag)}"], []
        for other in ("mlp-mappo", "qmix", "kmeans"):
            o = end_of_training(study, scenario, other, "coverage")
            if o:
                parts.append(f"{METHOD_LABEL[other]} {fmt(o)}")
                if other != "kmeans":
                    wins.append(np.mean(tag) > np.mean(o))
        rows.append((f"Coverage, end of training, {scenario}",
                     "TAG-MAPPO outperforms MLP-MAPPO and QMIX", "; ".join(parts),
                     verdict(all(wins), any(wins)) if wins else "n/a"))
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study")
    p.add_argument("--out", help="Markdown file (default: <study>/claims.md)")
    p.add_argument("--plan-name", default=None)
    args = p.parse_args()
    study = open_study(args.study, "claims")
    rows = build_table(study)
    seeds = sorted({s for sc in study.training.values() for m in sc.values() for s in m})
    episodes = max((len(c["episode"]) for sc in study.training.values() for m in sc.values()
                    for c in m.values()), default=0)
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [f"# Claims of the paper against this study",
             "",
             f"Generated {now} by `deploy/claims.py {args.study}` from the study's CSVs"
             + (f" (plan `{args.plan_name}`)" if args.plan_name else "")
             + f": {episodes} training episodes per run, seeds {seeds}.",
             "",
             "| claim | paper | this study | verdict |",
             "|---|---|---|---|"]
    lines += [f"| {c} | {p_} | {o} | {v} |" for c, p_, o, v in rows]
    lines += ["", "Definitions:", "", "```"]
    lines += __doc__.split("Definitions")[1].split("\n", 1)[1].rstrip().splitlines()
    lines += ["```"]
    out = args.out or os.path.join(args.study, "claims.md")
    with open(out + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(out + ".tmp", out)
    print("\n".join(lines))
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
