#!/usr/bin/python3
"""A finished study part, made ready to commit under docs/results/:

    deploy/study/publish.py STUDY DEST [--every 50] [--scenario NAME] [--reference METHOD]

STUDY is a runs/<plan>/ folder that deploy/study/experiments.py filled. This
writes the reports a part's results folder holds, then copies them into
DEST (made if missing):
  evaluation.md, evaluation-coverage.md, evaluation-handoffs.md
                     deploy/study/evaluate.py with each metric
  evaluation.csv.gz  every evaluation episode (what the tables derive from)
  marl_eval.json.gz  the same in marl-eval's layout, gzipped
  ablations.md       deploy/study/ablations.py (training diagnostics, critics)
  claims.md, plan.yaml, and every figure (STUDY/figures/*.png; a figure
                     of plots.py's that an earlier publication left and this
                     one does not write, resilience_urban.png say, is removed)
  data/              deploy/study/compact.py's per-run data (--every updates
                     and episode blocks), made anew: an earlier data/ is replaced
DEST/README.md, the part's own account, is not written: it is kept if there,
and its absence is reported. A study without evaluation runs is an error.

--reference METHOD (default tag-mappo) is the method every report compares
the others with (evaluate.py's and ablations.py's --reference): a part that
compares two settings of another method, without TAG-MAPPO, names one of
them. It must have training runs in STUDY (in the scenario published).

--scenario NAME publishes one scenario of a study folder that holds several
(a plan run one scenario at a time into the same runs root): the reports,
figures, claims and data are made anew from a view of STUDY that links only
that scenario's runs (its zero-shot fleets, NAME@k12, included), so every
table, IQM and probability of improvement covers that scenario alone.
"""
import argparse
import glob
import gzip
import os
import shutil
import subprocess
import sys
import tempfile

import yaml

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402
from tagtools.runs import parse_run_name  # noqa: E402
from tagtools.study import SCENARIO_VIEW_ENV  # noqa: E402

COMPACT = os.path.join(tp.DEPLOY, "study", "compact.py")
METRICS = ("reward", "coverage", "handoffs")  # reward's report is evaluation.md
PLOTS_FIGURES = ("training_*.png", "resilience_*.png")  # the names plots.py writes
COPIED = ("evaluation.md", "evaluation-coverage.md", "evaluation-handoffs.md",
          "evaluation.csv.gz", "ablations.md", "claims.md", "plan.yaml")


def run(cmd):
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{os.path.basename(cmd[1])} exited {done.returncode}:\n"
                           f"{done.stdout[-1500:]}{done.stderr[-1500:]}")


def stage_folders(study):
    """The stage folders of a study (train, evaluation, resilience...)."""
    return sorted(d for d in os.listdir(study) if os.path.isdir(os.path.join(study, d))
                  and (d in ("train", "evaluation") or d.startswith("resilience")))


def scenario_view(study, scenario, view_parent):
    """A folder named as `study` under `view_parent` whose stage folders link
    only the runs of `scenario` (and of its fleets, scenario@kN), with the
    plan narrowed to it; the number of runs linked."""
    view = os.path.join(view_parent, os.path.basename(os.path.normpath(study)))
    linked = 0
    for stage in stage_folders(study):
        os.makedirs(os.path.join(view, stage))
        for run in sorted(os.listdir(os.path.join(study, stage))):
            try:
                run_scenario = parse_run_name(run)[1]
            except ValueError:
                continue  # not a run folder
            if run_scenario.split("@")[0] == scenario:
                os.symlink(os.path.abspath(os.path.join(study, stage, run)),
                           os.path.join(view, stage, run))
                linked += 1
    with open(os.path.join(study, "plan.yaml")) as f:
        plan = yaml.safe_load(f)
    plan["scenarios"] = [scenario]
    with open(os.path.join(view, "plan.yaml"), "w") as f:
        yaml.safe_dump(plan, f, sort_keys=False)
    return view, linked, plan


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("study", help="runs/<plan>/")
    p.add_argument("dest", help="docs/results/<plan>-<date>/<part>/")
    p.add_argument("--every", type=int, default=50, help="compact.py's --every (default 50)")
    p.add_argument("--scenario", help="publish this scenario of the study alone")
    p.add_argument("--reference", default="tag-mappo",
                   help="the method the reports compare the others with (default tag-mappo)")
    a = p.parse_args()
    if not os.path.isdir(os.path.join(a.study, "evaluation")):
        print(f"publish: error: {a.study} has no evaluation/ (not a study of the evaluation "
              "protocol, or not run yet)", file=sys.stderr)
        return 2
    if a.every < 1:
        p.error("--every must be at least 1")

    def reference_trained(study):
        methods = trained_methods(study)
        if a.reference in methods:
            return True
        where = f"{a.study}" + (f" (scenario {a.scenario})" if a.scenario else "")
        print(f"publish: error: --reference {a.reference}: no training run of it in {where}; "
              f"trained: {', '.join(sorted(methods)) or 'none'}", file=sys.stderr)
        return False

    if a.scenario is None:
        if not reference_trained(a.study):
            return 2
        return publish(a.study, a.dest, a.every, a.reference)
    with tempfile.TemporaryDirectory(prefix="tag_publish_") as tmp:
        view, linked, plan = scenario_view(a.study, a.scenario, tmp)
        if not os.listdir(os.path.join(view, "evaluation")):
            print(f"publish: error: {a.study} has no evaluation run of scenario "
                  f"'{a.scenario}'", file=sys.stderr)
            return 2
        if not reference_trained(view):  # the view holds the scenario's runs alone
            return 2
        print(f"publish: {a.scenario}: {linked} runs of {a.study}")
        os.environ[SCENARIO_VIEW_ENV] = f"{a.scenario}:{a.study}"  # the reports' provenance
        try:  # what experiments.py's post-processing writes, for this scenario alone
            run([sys.executable, tp.PLOTS, view])
            run([sys.executable, tp.CLAIMS, view, "--plan-name", plan["name"]])
        except RuntimeError as e:
            print(f"publish: error: {e}", file=sys.stderr)
            return 1
        return publish(view, a.dest, a.every, a.reference)


def trained_methods(study):
    """The methods with a training run in `study`."""
    train = os.path.join(study, "train")
    methods = set()
    for name in os.listdir(train) if os.path.isdir(train) else []:
        try:
            methods.add(parse_run_name(name)[0])
        except ValueError:
            continue
    return methods


def publish(study, dest, every, reference="tag-mappo"):
    """Writes the reports of `study` and copies them into `dest`."""
    try:
        for metric in METRICS:
            run([sys.executable, tp.EVALUATE, study, "--metric", metric, "--reference", reference])
        run([sys.executable, tp.ABLATIONS, study, "--reference", reference])
        os.makedirs(dest, exist_ok=True)
        # data/ is made whole, so no file of an earlier publication of more
        # runs stays behind; the old one goes only once the new one is there.
        fresh = os.path.join(dest, "data.new")
        shutil.rmtree(fresh, ignore_errors=True)
        run([sys.executable, COMPACT, study, fresh, "--every", str(every)])
        shutil.rmtree(os.path.join(dest, "data"), ignore_errors=True)
        os.rename(fresh, os.path.join(dest, "data"))
    except RuntimeError as e:
        print(f"publish: error: {e}", file=sys.stderr)
        return 1
    missing = [name for name in COPIED if not os.path.isfile(os.path.join(study, name))]
    if missing:
        print(f"publish: error: {study} lacks {', '.join(missing)}", file=sys.stderr)
        return 1
    for name in COPIED:
        shutil.copyfile(os.path.join(study, name), os.path.join(dest, name))
    with open(os.path.join(study, "marl_eval.json"), "rb") as src, \
            gzip.GzipFile(os.path.join(dest, "marl_eval.json.gz"), "wb", mtime=0) as out:
        shutil.copyfileobj(src, out)
    figures = sorted(glob.glob(os.path.join(study, "figures", "*.png")))
    written = {os.path.basename(path) for path in figures}
    for pattern in PLOTS_FIGURES:  # plots.py's of an earlier publication, not made now
        for path in glob.glob(os.path.join(dest, pattern)):
            if os.path.basename(path) not in written:
                os.remove(path)
    for path in figures:
        shutil.copyfile(path, os.path.join(dest, os.path.basename(path)))
    size = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(dest) for f in fs)
    print(f"publish: {dest}: {len(COPIED) + 1} reports, {len(figures)} figures, "
          f"{len(os.listdir(os.path.join(dest, 'data')))} data files, {size / 1e6:.1f} MB")
    if not os.path.isfile(os.path.join(dest, "README.md")):
        print(f"publish: {dest}/README.md is still to write (what was run, the numbers, "
              "what they say)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
