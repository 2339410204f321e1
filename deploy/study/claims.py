#!/usr/bin/python3
"""The claims table: each headline claim of the paper beside the value this
study measured, computed from its CSVs (nothing is typed in).

    deploy/study/claims.py runs/quick [--out runs/quick/claims.md] [--plan-name quick]

Every comparison is paired: the same seeds for both methods (training: each
seed's mean over the last 20 % of its episodes), and for the resilience test
the same seeds and episodes too (the same users, failure slot and failed
UAV). A cell gives the mean paired difference with its 95 % confidence
interval [lo, hi] (Student t over the n pairs); resilience numbers give the
interval over seeds (each seed's mean over its episodes; this decides) and
over episodes within seeds.

The verdict rule: "agrees" only when the 95 % interval lies wholly on the
side of the claim, "**disagrees**" when it lies wholly on the other side,
otherwise "inconclusive". A claim's side: TAG-MAPPO has fewer handoffs /
more coverage / more energy efficiency than the named method; Jain's index
is higher after the failure than before; the restored share exceeds 90 %.

Definitions (f: the failure slot of a resilience episode, T: its slots):
  pre-failure coverage     mean coverage over slots [f-10, f)
  restored share           mean coverage over slots [f+11, f+15] / pre-failure coverage
  slots to 90 %            first s >= f whose 5-slot mean coverage [s, s+5) is >= 0.9 x
                           pre-failure coverage, minus f
  Jain before / after      mean Jain index over slots [f-30, f) / [T-30, T)
  end of training          the last 20 % of a run's training episodes (per seed)
"""
import argparse
import datetime
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools.methods import METHOD_ORDER, SCENARIO_ORDER, label  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402
from tagtools.stats import interval_verdict, level, paired_difference, seed_means  # noqa: E402
from tagtools.study import end_of_training, generated_by, open_study, recovery, write_report  # noqa: E402

REFERENCE = "tag-mappo"
# The methods whose recovery a resilience test measures (random has none to speak of).
RESILIENCE_METHODS = [m for m in METHOD_ORDER if m != "random"]





def interval(mean, half, n, scale=1.0, digits=3, unit=""):
    if n == 0:
        return "n/a"
    if not np.isfinite(half):
        return f"{mean * scale:+.{digits}f}{unit} (n={n})"
    return (f"{mean * scale:+.{digits}f}{unit} [{(mean - half) * scale:+.{digits}f}, "
            f"{(mean + half) * scale:+.{digits}f}] (n={n})")


def one_sample(values):
    """mean and 95 % half-width of a {key: value} set (a paired difference against 0)."""
    return paired_difference(values, {k: 0.0 for k in values})



def comparison_row(claim, paper, tag, other, other_label, sign, scale=1.0, digits=3, unit="",
                   relative=None):
    """A paired TAG - other row; sign +1: the claim is TAG > other, -1: TAG < other."""
    mean, half, n = paired_difference(tag, other)
    ours = (f"TAG {level(tag.values(), scale, digits)}, {other_label} "
            f"{level(other.values(), scale, digits)}; TAG - {other_label} "
            f"{interval(mean, half, n, scale, digits, unit)}")
    if relative == "fewer" and n:
        ours += f"; {100 * (1 - np.mean(list(tag.values())) / np.mean(list(other.values()))):.0f} % fewer"
    if relative == "ratio" and n:
        ours += f"; {np.mean(list(tag.values())) / np.mean(list(other.values())):.2f}x"
    return claim, paper, ours, interval_verdict(mean, half, sign) if n else "n/a"


def recovery_rows(study, scenario):
    rows = []
    for method in RESILIENCE_METHODS:
        share = recovery(study.traces, scenario, method, "share")
        if not share:
            continue
        # The claim: the restored share exceeds 90 %, i.e. share - 0.9 > 0.
        by_seed = {s: v - 0.9 for s, v in seed_means(share).items()}
        ms, hs, ns = one_sample(by_seed)
        me, he, ne = one_sample({k: v - 0.9 for k, v in share.items()})
        to90 = np.array(list(recovery(study.traces, scenario, method, "to90").values()))
        ours = (f"restored {level(share.values(), 100, 1)} %; minus 90 %: over seeds "
                f"{interval(ms, hs, ns, 100, 1, ' %')}, over episodes {interval(me, he, ne, 100, 1, ' %')}; "
                f"slots to 90 %: median {np.median(to90):.0f}")
        if method == "tag-mappo":
            paper, v = "over 90 % within 15 slots", interval_verdict(ms, hs, +1)
        elif method == "qmix":
            paper, v = "QMIX unusable after a failure (fixed mixer)", "differs: our masked QMIX keeps working"
        else:
            paper, v = "(not claimed)", "-"
        rows.append((f"Coverage restored after the failure, {label(method)}, {scenario}", paper, ours, v))
    return rows


def jain_rows(study, scenario):
    rows = []
    for method in RESILIENCE_METHODS:
        rise = recovery(study.traces, scenario, method, "jain_rise")
        if not rise:
            continue
        ms, hs, ns = one_sample(seed_means(rise))
        me, he, ne = one_sample(rise)
        before = recovery(study.traces, scenario, method, "jain_before")
        after = recovery(study.traces, scenario, method, "jain_after")
        ours = (f"before {level(before.values())}, after {level(after.values())}; after - before "
                f"over seeds {interval(ms, hs, ns)}, over episodes {interval(me, he, ne)}")
        claimed = method == "tag-mappo"
        rows.append((f"Jain's index after vs before the failure, {label(method)}, {scenario}",
                     "rises after the failure" if claimed else "(not claimed; the model's own change)",
                     ours, interval_verdict(ms, hs, +1) if claimed else "-"))
    return rows


def build_table(study):
    rows = []  # (claim, paper, ours, verdict)
    scenarios = [s for s in SCENARIO_ORDER if s in study.training or s in study.traces]
    for scenario in scenarios:
        rows += recovery_rows(study, scenario)
    for scenario in scenarios:
        tag = end_of_training(study, scenario, REFERENCE, "handoffs")
        mlp = end_of_training(study, scenario, "mlp-mappo", "handoffs")
        if tag and mlp:
            rows.append(comparison_row(f"Handoffs per episode, end of training, {scenario}",
                                       "TAG-MAPPO up to 50 % fewer than MLP-MAPPO", tag, mlp,
                                       "MLP", -1, digits=0, relative="fewer"))
        rt = recovery(study.traces, scenario, REFERENCE, "handoffs")
        rm = recovery(study.traces, scenario, "mlp-mappo", "handoffs")
        if rt and rm:
            rows.append(comparison_row(f"Handoffs per episode, greedy evaluation, {scenario}",
                                       "TAG-MAPPO up to 50 % fewer than MLP-MAPPO", rt, rm, "MLP", -1,
                                       digits=0, relative="fewer"))
    tag = end_of_training(study, "urban", REFERENCE, "energy_efficiency_bps_per_w")
    km = end_of_training(study, "urban", "kmeans", "energy_efficiency_bps_per_w")
    if tag and km:
        rows.append(comparison_row("Energy efficiency, urban, end of training (Mbit/J = Mbit/s/W)",
                                   "TAG-MAPPO about 5 vs K-Means 3.4 (1.47x)", tag, km, "K-Means", +1,
                                   scale=1e-6, relative="ratio"))
    rt = recovery(study.traces, "urban", REFERENCE, "ee")
    rk = recovery(study.traces, "urban", "kmeans", "ee")
    if rt and rk:
        rows.append(comparison_row("Energy efficiency, urban, greedy evaluation (Mbit/J)",
                                   "TAG-MAPPO about 5 vs K-Means 3.4 (1.47x)", rt, rk, "K-Means", +1,
                                   scale=1e-6, relative="ratio"))
    for scenario in scenarios:
        rows += jain_rows(study, scenario)
    for scenario in scenarios:
        tag = end_of_training(study, scenario, REFERENCE, "coverage")
        for other in ("mlp-mappo", "qmix", "kmeans"):
            o = end_of_training(study, scenario, other, "coverage")
            if tag and o:
                rows.append(comparison_row(f"Coverage, end of training, {scenario}, vs {label(other)}",
                                           f"TAG-MAPPO outperforms {label(other)}", tag, o,
                                           label(other), +1))
    return rows


def variant_table(study):
    """Recovery in every resilience variant (phase x greedy/stochastic), per method."""
    lines = []
    for variant, traces in sorted(study.variants.items()):
        for scenario in study.scenarios(traces):
            lines += [f"### {scenario}, {variant}", ""]
            table = []
            for method in study.methods(traces[scenario]):
                share = recovery(traces, scenario, method, "share")
                cov = recovery(traces, scenario, method, "coverage_after")
                before = recovery(traces, scenario, method, "jain_before")
                after = recovery(traces, scenario, method, "jain_after")
                ms, hs, ns = one_sample(seed_means(recovery(traces, scenario, method, "jain_rise")))
                table.append([label(method), level(share.values(), 100, 1), level(cov.values()),
                              level(before.values()), level(after.values()), interval(ms, hs, ns)])
            lines += markdown_table(["method", "restored share (%)", "coverage [f, f+30)",
                                     "Jain before", "Jain after", "after - before (over seeds)"],
                                    table)
            lines.append("")
    return lines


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
    lines = ["# Claims of the paper against this study", "",
             f"Generated {now} by {generated_by('claims.py', args.study)} from the study's CSVs"
             + (f" (plan `{args.plan_name}`)" if args.plan_name else "")
             + f": {episodes} training episodes per run, seeds {seeds}.", "",
             ] + markdown_table(["claim", "paper", "this study", "verdict"], rows)
    lines += ["", "How to read it:", "", "```"]
    lines += ("Every comparison" + __doc__.split("Every comparison", 1)[1]).rstrip().splitlines()
    lines += ["```", ""]
    if study.variants:
        lines += ["## Resilience by phase and action choice", "",
                  "Means over every episode; the last column is the paired after - before "
                  "difference of Jain's index with its 95 % interval over seeds.", ""]
        lines += variant_table(study)
    write_report(lines, args.out or os.path.join(args.study, "claims.md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
