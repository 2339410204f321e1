#!/usr/bin/python3
"""Where a topology-aware critic wins: one row per regime (fleet size,
failures, scenario) of TAG-MAPPO against MLP-MAPPO, read from committed
results folders alone:

    deploy/study/regimes.py PART [PART ...] [--out FILE.md] [--figure FILE.png]
    PART = docs/results/<plan>-<date>/<part>[:<scenario>]   (default: every scenario in it)

Each PART is a folder publish.py filled (evaluation.csv.gz, plan.yaml). Per
regime, at the end of training, greedy: the difference TAG-MAPPO -
MLP-MAPPO in coverage over all six tasks (phase x failure), over the tasks
without and with a failure, and per phase (both failure settings
averaged), each paired over training seeds with its 95 % interval from a
bootstrap over seeds (a seed's tasks kept together) and the p of the exact
sign-flip test over seeds (tagtools/seed_stats.py);
P(TAG-MAPPO > MLP-MAPPO) over seed pairs of the six tasks' mean coverage,
with its bootstrap over seeds. The tests are corrected for their number:
the all-task differences, one per regime, by Holm (bold when the adjusted p
is below 0.05); the per-phase differences, three per regime, by
Benjamini-Hochberg (bold when q < 0.05). And how even the TA-GAT critic's
attention is at the end of training, the mechanism the paper argues
through: its entropy over the nodes present divided by ln of their number
(1: uniform, every neighbour weighed alike), over the stored updates of
the last 20 % in the part's data/tag-mappo-<scenario>-s<seed>.updates.csv.gz,
mean over seeds ("-" where the part holds no such data). The figure shows
the per-phase coverage differences.
"""
import argparse
import glob
import math
import os
import sys

import numpy as np
import yaml

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import evaluation  # noqa: E402
from tagtools.fleets import fleet_size  # noqa: E402
from tagtools.runs import read_csv_gz  # noqa: E402
from tagtools import seed_stats  # noqa: E402
from tagtools.stats import TAIL_SHARE  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402

REFERENCE, OTHER = "tag-mappo", "mlp-mappo"
PAPER_HANDOFF_WEIGHT = 0.1  # the spec's 0.1 C_ho


def regime_of(plan):
    """(fleet size, failures as text, handoff weight) of a study plan."""
    sets = dict(s.split("=", 1) for s in plan.get("set") or [])
    if "failure.share" in sets:
        failures = f"{float(sets['failure.share']):.0%}"
    elif "failure.count" in sets:
        failures = f"{sets['failure.count']} UAVs"
    else:
        failures = "1 UAV"
    if sets.get("failure.staggered") == "true":
        failures += ", staggered"
    weight = float(sets.get("reward.handoff_weight", PAPER_HANDOFF_WEIGHT))
    return fleet_size(plan.get("config"), plan.get("set") or []), failures, weight


def task_means(final, method, scenario, tasks):
    """{seed: mean over `tasks` (phase, failure)} of one method, over the
    seeds every one of those tasks has."""
    per = [final.get((method, scenario, p, f), {}) for p, f in tasks]
    seeds = set.intersection(*(set(d) for d in per)) if per else set()
    return {s: float(np.mean([d[s] for d in per])) for s in seeds}


ALL_TASKS = [(p, f) for p in evaluation.PHASES for f in evaluation.FAILURES]


def attention_evenness(part, scenario):
    """(mean over seeds, seeds) of the TA-GAT critic's attention entropy /
    ln(nodes present), each seed's mean over its stored updates in the last
    20 % of its updates (data/ keeps every 50th), for the TAG-MAPPO runs of
    the scenario in part/data/; None without such data."""
    values = []
    pattern = os.path.join(part, "data", f"{REFERENCE}-{scenario}-s*.updates.csv.gz")
    for path in sorted(glob.glob(pattern)):
        rows = read_csv_gz(path)
        if not rows or not rows[-1].get("attention_entropy"):
            continue
        evenness, line = [], len(rows) + 1  # the last row's line, until the loop starts
        try:
            last = int(rows[-1]["update"])
            for line, r in enumerate(rows, start=2):
                if int(r["update"]) < (1 - TAIL_SHARE) * last:
                    continue
                entropy, nodes = float(r["attention_entropy"]), float(r["present_neighbours"])
                if nodes > 1:
                    evenness.append(entropy / math.log(nodes))
        except (KeyError, TypeError, ValueError):
            raise ValueError(f"{path}: line {line}: no update, attention_entropy and "
                             "present_neighbours numbers") from None
        if evenness:
            values.append(float(np.mean(evenness)))
    return (float(np.mean(values)), len(values)) if values else None


def regime_rows(part, scenario_wanted):
    """One row a scenario of `part`: its regime and the comparisons."""
    with open(os.path.join(part, "plan.yaml")) as f:
        plan = yaml.safe_load(f)
    rows = evaluation.read_csv_gz(os.path.join(part, "evaluation.csv.gz"))
    rows = [r for r in rows if evaluation.split_fleet(r["scenario"])[1] is None]  # not zero-shot
    uavs, failures, weight = regime_of(plan)
    cover, reward = evaluation.final_scores(rows, "coverage"), evaluation.final_scores(rows, "reward")
    scenarios = sorted({k[1] for k in cover if k[0] in (REFERENCE, OTHER)})
    if scenario_wanted:
        if scenario_wanted not in scenarios:
            raise ValueError(f"{part}: no {REFERENCE} and {OTHER} runs in scenario "
                             f"'{scenario_wanted}' (it has {', '.join(scenarios) or 'none'})")
        scenarios = [scenario_wanted]
    out = []
    for scenario in scenarios:
        def diff(tasks):
            return seed_stats.paired(task_means(cover, REFERENCE, scenario, tasks),
                                     task_means(cover, OTHER, scenario, tasks))
        phases = {phase: diff([(phase, f) for f in evaluation.FAILURES])
                  for phase in evaluation.PHASES}
        by_failure = {f: diff([(p, f) for p in evaluation.PHASES]) for f in evaluation.FAILURES}
        p_cov = seed_stats.probability_of_improvement(
            task_means(cover, REFERENCE, scenario, ALL_TASKS),
            task_means(cover, OTHER, scenario, ALL_TASKS))
        out.append({"part": part, "scenario": scenario, "uavs": uavs, "failures": failures,
                    "handoff_weight": weight, "episodes": plan.get("episodes"),
                    "all": diff(ALL_TASKS), "by_failure": by_failure, "phases": phases,
                    "p_coverage": p_cov, "attention": attention_evenness(part, scenario)})
    return out


def difference_text(d, adjusted=None):
    """mean [95 % interval] of a Bootstrap, bold when the corrected p (or q)
    is below 0.05, which is then shown."""
    lo, hi = d.interval()
    text = f"{d.mean:+.3f} [{lo:+.3f}, {hi:+.3f}]"
    if adjusted is None:
        return text
    text += f" ({adjusted:.2g})"
    return f"**{text}**" if adjusted < 0.05 else text


def correct(regimes):
    """Holm over the all-task tests, Benjamini-Hochberg over the per-phase
    ones; returns the adjusted p per regime and {(regime, phase): q}."""
    holm = seed_stats.holm([g["all"].p for g in regimes])
    keys = [(i, p) for i in range(len(regimes)) for p in evaluation.PHASES]
    bh = seed_stats.benjamini_hochberg([regimes[i]["phases"][p].p for i, p in keys])
    return holm, dict(zip(keys, bh))


def report(regimes, root, command):
    header = ["K_U", "failures", "λ_ho", "scenario", "episodes", "seeds",
              "Δ coverage, all tasks (Holm p)", "Δ without failure", "Δ with failure",
              "Δ standard (BH q)", "Δ merging (BH q)", "Δ evacuation (BH q)",
              "P(TAG > MLP) over seeds", "TA-GAT attention H / ln n", "folder"]
    holm, bh = correct(regimes)
    table = []
    for i, g in enumerate(regimes):
        cells = [str(g["uavs"]), g["failures"], f"{g['handoff_weight']:.3g}", g["scenario"],
                 str(g["episodes"]), str(g["all"].n), difference_text(g["all"], holm[i]),
                 difference_text(g["by_failure"]["none"]), difference_text(g["by_failure"]["one"])]
        cells += [difference_text(g["phases"][p], bh[(i, p)]) for p in evaluation.PHASES]
        cells += ["{:.2f} [{:.2f}, {:.2f}]".format(*g["p_coverage"]),
                  "{:.2f} (n={})".format(*g["attention"]) if g["attention"] else "-"]
        name = "/".join(os.path.normpath(g["part"]).split(os.sep)[-2:])  # <plan>-<date>/<part>
        cells.append(f"[{name}]({os.path.relpath(g['part'], root)}/README.md)")
        table.append(cells)
    n = len(regimes)
    return ["# Where the topology-aware critic wins: TAG-MAPPO against MLP-MAPPO by regime", "",
            "Generated from the committed results folders' `evaluation.csv.gz` and "
            "`plan.yaml` by", "", "```", command, "```", "", "Greedy evaluation apart from training, at the "
            "end of training; Δ = TAG-MAPPO − MLP-MAPPO coverage, paired over training seeds, "
            f"with its 95 % interval from {seed_stats.REPS} bootstrap resamples of the seeds (a "
            "seed's tasks kept together) and the p of the exact sign-flip test over seeds (with n "
            "seeds it is at least 2 / 2^n: 0.0625 for 5): over all six tasks (phase × failure), over the three "
            "tasks without a failure and the three with one, and per phase (both failure "
            f"settings averaged). Corrected for the number of tests: the all-task column's {n} "
            "tests by Holm (the adjusted p in brackets, **bold** below 0.05), the per-phase "
            f"columns' {3 * n} by Benjamini-Hochberg (q in brackets, **bold** below 0.05). "
            "P(TAG > MLP): over pairs of seeds of the six tasks' mean coverage, with its "
            "bootstrap over seeds. TA-GAT attention H / ln n: the critic's attention "
            "entropy over the n nodes present divided by its largest value, ln n (1: every "
            "node weighed alike), over TAG-MAPPO's stored updates of the last 20 % of "
            "training, mean over seeds.", ""] + \
        markdown_table(header, table)


def figure(regimes, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7.5, 0.45 * len(regimes) + 1.4))
    offsets = {p: o for p, o in zip(evaluation.PHASES, (-0.22, 0.0, 0.22))}
    markers = {"standard": "o", "merging": "s", "evacuation": "^"}
    for i, g in enumerate(regimes):
        for phase in evaluation.PHASES:
            d = g["phases"][phase]
            lo, hi = d.interval()
            ax.errorbar(d.mean, i + offsets[phase], xerr=[[d.mean - lo], [hi - d.mean]],
                        fmt=markers[phase], color=f"C{evaluation.PHASES.index(phase)}",
                        label=phase if i == 0 else None, capsize=2, ms=4)
    ax.axvline(0, color="grey", lw=0.8)
    ax.set_yticks(range(len(regimes)))
    ax.set_yticklabels([f"K_U={g['uavs']}, {g['failures'].split(',')[0]}, {g['scenario']} "
                        f"(n={g['all'].n})" for g in regimes], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("coverage, TAG-MAPPO − MLP-MAPPO (greedy, end of training, 95 % seed bootstrap)")
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("parts", nargs="+", metavar="PART")
    p.add_argument("--out", help="the Markdown table (default: print it)")
    p.add_argument("--figure", help="a PNG of the coverage differences")
    a = p.parse_args()
    regimes = []
    try:
        for spec in a.parts:
            part, _, scenario = spec.partition(":")
            for needed in ("evaluation.csv.gz", "plan.yaml"):
                if not os.path.isfile(os.path.join(part, needed)):
                    raise ValueError(f"{part}: no {needed} (not a results folder of publish.py)")
            regimes += regime_rows(part, scenario or None)
        if not regimes:
            raise ValueError("no regime to report")
    except (ValueError, OSError, yaml.YAMLError) as e:
        print(f"regimes: error: {e}", file=sys.stderr)
        return 2
    command = " \\\n    ".join(["/usr/bin/python3 deploy/study/regimes.py"] + a.parts + (
        [f"--out {a.out}"] if a.out else []) + ([f"--figure {a.figure}"] if a.figure else []))
    lines = report(regimes, os.path.dirname(os.path.abspath(a.out)) if a.out else os.getcwd(),
                   command)
    if a.out:
        with open(a.out, "w") as f:
            f.write("\n".join(lines) + "\n")
    else:
        print("\n".join(lines))
    if a.figure:
        figure(regimes, a.figure)
    return 0


if __name__ == "__main__":
    sys.exit(main())
