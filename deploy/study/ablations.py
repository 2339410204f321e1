#!/usr/bin/python3
"""The ablation table: every arm of a study against a reference arm
(TAG-MAPPO), seed by seed, from the study's CSVs (nothing is typed in).

    deploy/study/ablations.py runs/ablations [--reference tag-mappo] [--out FILE]

Each cell is the paired difference arm - reference: the mean over the keys
both have of (arm - reference), +- the half-width of its 95 % Student-t
confidence interval, and n. Training numbers pair seeds (each seed's mean
over the last 20 % of its episodes); resilience numbers pair seeds (each
seed's mean over its episodes) and, in the second table, episodes within
seeds (the same seed and episode index: the same users, failure slot and
failed UAV for every arm). An interval that excludes 0 is marked *.
The definitions of the recovery numbers are those of deploy/study/claims.py.
"""
import argparse
import datetime
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools.methods import label  # noqa: E402
from tagtools.runs import parse_run_name, read_columns  # noqa: E402
from tagtools.stats import TAIL_SHARE, level, paired_difference, seed_means, tail_mean  # noqa: E402
from tagtools.study import end_of_training, generated_by, open_study, recovery, write_report  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402
TRAINING = [("coverage", "coverage", 1.0, 3), ("handoffs", "handoffs / episode", 1.0, 0),
            ("energy_efficiency_bps_per_w", "EE (Mbit/J)", 1e-6, 3),
            ("uav_distance_m", "flown (m / UAV)", 1.0, 0), ("reward", "reward", 1.0, 1)]
RECOVERY = [("share", "restored share (%)", 100.0, 1), ("dip", "lowest dip (%)", 100.0, 1),
            ("to90", "slots to 90 %", 1.0, 1), ("coverage_after", "coverage [f, f+30)", 1.0, 3),
            ("jain_rise", "Jain after - before", 1.0, 3)]
DIAGNOSTICS = [("explained_variance", "EV"), ("explained_variance_after_failure", "EV after failure"),
               ("attention_entropy", "attention entropy"), ("present_neighbours", "nodes attended"),
               ("hover_share", "hover share")]


def cell(a, b, scale, digits):
    mean, half, n = paired_difference(a, b)
    if n == 0:
        return "n/a"
    star = "*" if np.isfinite(half) and abs(mean) > half else ""
    return f"{mean * scale:+.{digits}f} ± {half * scale:.{digits}f}{star} (n={n})"


def diagnostics(study_root, arm, scenario):
    """Means over seeds of each train.csv diagnostic over the last 20 % of updates."""
    out = {}
    for key, _ in DIAGNOSTICS:
        vals = []
        for folder in sorted(os.listdir(os.path.join(study_root, "train"))):
            if parse_run_name(folder)[:2] != (arm, scenario):
                continue
            path = os.path.join(study_root, "train", folder, "train.csv")
            if not os.path.exists(path):
                continue
            col = read_columns(path).get(key)
            if isinstance(col, np.ndarray):
                vals.append(tail_mean(col))
            elif col is not None:  # some updates have no value (no failure, MLP critic)
                nums = [float(x) for x in col if x != ""]
                if nums:
                    vals.append(tail_mean(nums))
        out[key] = f"{np.mean(vals):.3f}" if vals else "-"
    return out


def build(study, root, reference):
    lines = []
    for scenario in study.scenarios(study.training):
        arms = [a for a in study.methods(study.training[scenario]) if a != reference]
        ref_label = label(reference)
        lines += [f"## {scenario}: end of training (last {int(TAIL_SHARE * 100)} % of episodes)", "",
                  f"{ref_label} itself: " + "; ".join(
                      f"{name} {level(end_of_training(study, scenario, reference, col).values(), s, d)}"
                      for col, name, s, d in TRAINING), ""]
        lines += markdown_table(
            ["arm - " + ref_label] + [n for _, n, _, _ in TRAINING],
            [[label(arm)] + [cell(end_of_training(study, scenario, arm, col),
                                  end_of_training(study, scenario, reference, col), s, d)
                             for col, _, s, d in TRAINING] for arm in arms])
        if scenario in study.traces:
            for pairing in ("seeds", "episodes within seeds"):
                lines += ["", f"## {scenario}: recovery after the failure, paired over {pairing}", ""]
                ref = {k: recovery(study.traces, scenario, reference, k) for k, *_ in RECOVERY}
                lines.append(f"{ref_label} itself: " + "; ".join(
                    f"{name} {level(ref[k].values(), s, d)}" for k, name, s, d in RECOVERY))
                table = []
                for arm in [a for a in study.methods(study.traces[scenario]) if a != reference]:
                    cells = []
                    for k, _, s, d in RECOVERY:
                        a, b = recovery(study.traces, scenario, arm, k), ref[k]
                        if pairing == "seeds":
                            a, b = seed_means(a), seed_means(b)
                        cells.append(cell(a, b, s, d))
                    table.append([label(arm)] + cells)
                lines += [""] + markdown_table(
                    ["arm - " + ref_label] + [n for _, n, _, _ in RECOVERY], table)
        lines += ["", f"## {scenario}: learner diagnostics (train.csv, last {int(TAIL_SHARE * 100)} % "
                  "of updates, mean over seeds)", ""]
        diag = {arm: diagnostics(root, arm, scenario) for arm in [reference] + arms}
        lines += markdown_table(["arm"] + [n for _, n in DIAGNOSTICS],
                                [[label(arm)] + [d[k] for k, _ in DIAGNOSTICS]
                                 for arm, d in diag.items()])
        lines.append("")
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("study")
    p.add_argument("--reference", default="tag-mappo")
    p.add_argument("--out", help="Markdown file (default: <study>/ablations.md)")
    args = p.parse_args()
    study = open_study(args.study, "ablations")
    if not any(args.reference in by for by in study.training.values()):
        print(f"ablations: error: no training runs of the reference '{args.reference}'",
              file=sys.stderr)
        return 2
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = ["# Ablations against " + label(args.reference), "",
             f"Generated {now} by {generated_by('ablations.py', args.study)} from the study's CSVs.",
             "",
             "Each cell: arm - reference, mean ± 95 % CI half-width (Student t), n pairs; "
             "* marks an interval that excludes 0.", ""]
    lines += build(study, args.study, args.reference)
    lines += ["Definitions:", "", "```"] + __doc__.strip().splitlines() + ["```"]
    write_report(lines, args.out or os.path.join(args.study, "ablations.md"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
