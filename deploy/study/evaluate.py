#!/usr/bin/python3
"""The greedy evaluations of a study, apart from training, read as one:

    deploy/study/evaluate.py STUDY [--reference tag-mappo] [--metric reward]
    (the reward's report is STUDY/evaluation.md, another metric's evaluation-METRIC.md)

STUDY/evaluation/<run>/ep<N>-<phase>-<failure>/metrics.csv are the runs of
deploy/study/experiments.py's evaluation stage (tagtools/evaluation.py: the
protocol). It writes, into STUDY:
  evaluation.csv.gz   every evaluation episode (method, scenario, seed,
                      trained episodes, phase, failure, episode, the metrics):
                      the compact data every figure and claim here derives from
  marl_eval.json      the same in instadeepai/marl-eval's raw-data layout
  evaluation.md       at the end of training, per task (scenario x phase x
                      failure): each method's mean; the interquartile mean of
                      the normalised score over tasks and seeds with its 95 %
                      stratified-bootstrap interval; the probability that the
                      reference improves on each other method; the paired
                      difference reference - other per phase (over seeds) with
                      its 95 % interval and verdict; then the same for each
                      fleet the final policies were flown at zero-shot
                      (scenario <scenario>@<fleet>), the methods that cannot
                      fly it marked
A task's score is min-max normalised over every method's runs of the task
(score_matrices).
"""
import argparse
import datetime
import json
import os
import re
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import evaluation  # noqa: E402
from tagtools.methods import BASELINES, label, ordered  # noqa: E402
from tagtools.stats import (interval_verdict, iqm_interval, paired_difference,  # noqa: E402
                            probability_of_improvement_interval)
from tagtools.runs import write_csv_gz  # noqa: E402
from tagtools.study import generated_by, write_report  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402

COLUMNS = ["method", "scenario", "seed", "trained", "phase", "failure", "episode"] + \
    list(evaluation.METRICS)


def plain(v):
    """A number as people read it: integers bare, others to 6 significant digits."""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


# Metrics where less is better: their scores and verdicts are turned round.
LOWER_IS_BETTER = {"handoffs"}


def score_matrices(final, methods, metric):
    """{method: [seeds, tasks] matrix} of the final scores (tasks in a fixed
    order; a seed missing in a task is dropped from every task), min-max
    normalised per task over every method's seeds, as marl-eval does: 0 the
    worst run of the task, 1 the best, turned round where less is better. (The
    first version scaled random to 0 and K-Means to 1; where K-Means is no
    better than random, as in urban merging's coverage, that flips the sign.)"""
    tasks = sorted({(s, p, f) for (_, s, p, f) in final})
    lo = np.array([min(v for m in methods for v in final.get((m, *t), {}).values()) for t in tasks])
    hi = np.array([max(v for m in methods for v in final.get((m, *t), {}).values()) for t in tasks])
    span = np.where(hi - lo == 0, 1.0, hi - lo)
    out = {}
    for m in methods:
        per_task = [final.get((m, *t), {}) for t in tasks]
        seeds = sorted(set.intersection(*(set(d) for d in per_task))) if per_task else []
        mat = np.array([[d[s] for d in per_task] for s in seeds], dtype=float)
        if len(mat):
            mat = (hi - mat) / span if metric in LOWER_IS_BETTER else (mat - lo) / span
        out[m] = mat
    return tasks, out


def report(rows, reference, metric, study):
    """The report: the training fleet's tasks, then each zero-shot fleet's
    (scenario <scenario>@<fleet>) on its own, where the methods of the
    training fleet that cannot fly it are marked."""
    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = ["# Greedy evaluation apart from training", "",
             f"Generated {now} by {generated_by('evaluate.py', study)} from "
             f"`evaluation.csv.gz` ({len(rows)} evaluation episodes). Metric: {metric}, the "
             "mean over a seed's evaluation episodes at the end of training; greedy (MAPPO: "
             "the argmax; QMIX: epsilon 0) on the evaluation seeds."]
    fleet_of = lambda r: evaluation.split_fleet(r["scenario"])[1]  # noqa: E731
    home = [r for r in rows if fleet_of(r) is None]
    lines += task_report(home, reference, metric, "##")
    trained = ordered({r["method"] for r in home})
    natural = lambda f: [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", f)]  # noqa: E731
    for fleet in sorted({fleet_of(r) for r in rows} - {None}, key=natural):  # k4, k8, k12
        lines += ["", f"## The final policies at the fleet `{fleet}`", "",
                  f"Flown without further training at the plan's evaluation fleet `{fleet}` "
                  "(zero-shot where its size lies outside the sizes trained on); a method that "
                  f"cannot fly this fleet's size is marked \"{evaluation.CANNOT_FLY}\"."]
        at = [r for r in rows if fleet_of(r) == fleet]
        ref = reference
        if ref not in {r["method"] for r in at}:  # e.g. TAG-MAPPO's MLP actor: another reference
            ref = next((m for m in ordered({r["method"] for r in at}) if m not in BASELINES), ref)
            lines += ["", f"{label(reference)} cannot fly this fleet: the reference here is "
                      f"{label(ref)}."]
        lines += task_report(at, ref, metric, "###", expected=trained)
    return lines


def task_report(rows, reference, metric, heading, expected=()):
    """Means per task, IQM, probability of improvement and the paired
    differences per phase of `rows`; methods of `expected` absent from them
    are marked as unable to fly these tasks."""
    final = evaluation.final_scores(rows, metric)
    methods = ordered({k[0] for k in final})
    absent = [m for m in expected if m not in methods]
    tasks = sorted({(s, p, f) for (_, s, p, f) in final})
    lines = ["", f"{heading} Means per task", ""]
    header = ["scenario", "phase", "failure"] + [label(m) for m in methods + absent]
    table = []
    for t in tasks:
        cells = []
        for m in methods:
            v = list(final.get((m, *t), {}).values())
            cells.append(f"{np.mean(v):.4g} (n={len(v)})" if v else "n/a")
        table.append(list(t) + cells + [evaluation.CANNOT_FLY] * len(absent))
    lines += markdown_table(header, table)

    _, mats = score_matrices(final, methods, metric)
    what = ("min-max normalised per task over every method's runs (1: the best run, 0: the worst"
            + ("; fewer handoffs score higher" if metric in LOWER_IS_BETTER else "") + ")")
    lines += ["", f"{heading} Interquartile mean over {len(tasks)} tasks and the seeds, {metric} {what}", ""]
    lines += markdown_table(["method", "IQM", "95 % interval (stratified bootstrap)", "runs"],
                            [[label(m), f"{iqm_interval(mats[m])[0]:.3f}",
                              "[{1:.3f}, {2:.3f}]".format(*iqm_interval(mats[m])),
                              mats[m].shape[0]] for m in methods if len(mats[m])])
    if reference in mats and len(mats[reference]):
        lines += ["", f"{heading} Probability that {label(reference)} improves on each method", ""]
        lines += markdown_table(
            ["other", f"P({label(reference)} > other)", "95 % interval"],
            [[label(m)] + (lambda p: [f"{p[0]:.2f}", f"[{p[1]:.2f}, {p[2]:.2f}]"])(
                probability_of_improvement_interval(mats[reference], mats[m]))
             for m in methods if m != reference and len(mats[m])])
        better = -1 if metric in LOWER_IS_BETTER else +1
        lines += ["", f"{heading} {label(reference)} - other per phase (paired over seeds; both "
                  "failure settings averaged)", "",
                  "Verdict: 'agrees' when the 95 % interval lies wholly on the reference's "
                  f"better side of 0 ({'below: fewer' if better < 0 else 'above: more'} {metric}), "
                  "'**disagrees**' when wholly on the other, otherwise 'inconclusive'.", ""]
        phase_rows = []
        for scenario in sorted({t[0] for t in tasks}):
            for phase in [p for p in evaluation.PHASES if any(t[1] == p for t in tasks)]:
                ref = evaluation.phase_by_seed(final, reference, scenario, phase)
                for m in methods:
                    if m == reference:
                        continue
                    mean, half, n = paired_difference(
                        ref, evaluation.phase_by_seed(final, m, scenario, phase))
                    if n:
                        phase_rows.append([scenario, phase, label(m),
                                           f"{mean:+.4g} [{mean - half:+.4g}, {mean + half:+.4g}] (n={n})",
                                           interval_verdict(mean, half, better)])
        lines += markdown_table(["scenario", "phase", "other", f"{label(reference)} - other",
                                 "verdict"], phase_rows)
    return lines


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("study")
    p.add_argument("--reference", default="tag-mappo")
    p.add_argument("--metric", default="reward", choices=evaluation.METRICS)
    p.add_argument("--out", help="the report's Markdown file (default: STUDY/evaluation.md for "
                   "the reward, STUDY/evaluation-METRIC.md for another metric)")
    a = p.parse_args()
    rows = evaluation.collect(a.study)
    if not rows:
        print(f"evaluate: error: '{a.study}' holds no evaluation/*/*/metrics.csv", file=sys.stderr)
        return 2
    write_csv_gz(os.path.join(a.study, "evaluation.csv.gz"), COLUMNS,
                 ([plain(r[c]) for c in COLUMNS] for r in rows))
    with open(os.path.join(a.study, "marl_eval.json"), "w") as f:
        json.dump(evaluation.marl_eval_json(rows), f, separators=(",", ":"))
    # The reward's report is evaluation.md; another metric's evaluation-<metric>.md beside it.
    name = "evaluation.md" if a.metric == "reward" else f"evaluation-{a.metric}.md"
    write_report(report(rows, a.reference, a.metric, a.study), a.out or os.path.join(a.study, name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
