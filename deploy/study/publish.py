#!/usr/bin/python3
"""A finished study part, made ready to commit under docs/results/:

    deploy/study/publish.py STUDY DEST [--every 50]

STUDY is a runs/<plan>/ folder that deploy/study/experiments.py filled. This
writes the reports a part's results folder holds, then copies them into
DEST (made if missing):
  evaluation.md, evaluation-coverage.md, evaluation-handoffs.md
                     deploy/study/evaluate.py with each metric
  evaluation.csv.gz  every evaluation episode (what the tables derive from)
  marl_eval.json.gz  the same in marl-eval's layout, gzipped
  ablations.md       deploy/study/ablations.py (training diagnostics, critics)
  claims.md, plan.yaml, and every figure (STUDY/figures/*.png)
  data/              deploy/study/compact.py's per-run data (--every updates
                     and episode blocks)
DEST/README.md, the part's own account, is not written: it is kept if there,
and its absence is reported. A study without evaluation runs is an error.
"""
import argparse
import glob
import gzip
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402

COMPACT = os.path.join(tp.DEPLOY, "study", "compact.py")
METRICS = ("reward", "coverage", "handoffs")  # reward's report is evaluation.md
COPIED = ("evaluation.md", "evaluation-coverage.md", "evaluation-handoffs.md",
          "evaluation.csv.gz", "ablations.md", "claims.md", "plan.yaml")


def run(cmd):
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"{os.path.basename(cmd[1])} exited {done.returncode}:\n"
                           f"{done.stdout[-1500:]}{done.stderr[-1500:]}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("study", help="runs/<plan>/")
    p.add_argument("dest", help="docs/results/<plan>-<date>/<part>/")
    p.add_argument("--every", type=int, default=50, help="compact.py's --every (default 50)")
    a = p.parse_args()
    if not os.path.isdir(os.path.join(a.study, "evaluation")):
        print(f"publish: error: {a.study} has no evaluation/ (not a study of the evaluation "
              "protocol, or not run yet)", file=sys.stderr)
        return 2
    if a.every < 1:
        p.error("--every must be at least 1")
    try:
        for metric in METRICS:
            run([sys.executable, tp.EVALUATE, a.study, "--metric", metric])
        run([sys.executable, tp.ABLATIONS, a.study])
        os.makedirs(a.dest, exist_ok=True)
        run([sys.executable, COMPACT, a.study, os.path.join(a.dest, "data"), "--every",
             str(a.every)])
    except RuntimeError as e:
        print(f"publish: error: {e}", file=sys.stderr)
        return 1
    missing = [name for name in COPIED if not os.path.isfile(os.path.join(a.study, name))]
    if missing:
        print(f"publish: error: {a.study} lacks {', '.join(missing)}", file=sys.stderr)
        return 1
    for name in COPIED:
        shutil.copyfile(os.path.join(a.study, name), os.path.join(a.dest, name))
    with open(os.path.join(a.study, "marl_eval.json"), "rb") as src, \
            gzip.GzipFile(os.path.join(a.dest, "marl_eval.json.gz"), "wb", mtime=0) as out:
        shutil.copyfileobj(src, out)
    figures = sorted(glob.glob(os.path.join(a.study, "figures", "*.png")))
    for path in figures:
        shutil.copyfile(path, os.path.join(a.dest, os.path.basename(path)))
    size = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(a.dest) for f in fs)
    print(f"publish: {a.dest}: {len(COPIED) + 1} reports, {len(figures)} figures, "
          f"{len(os.listdir(os.path.join(a.dest, 'data')))} data files, {size / 1e6:.1f} MB")
    if not os.path.isfile(os.path.join(a.dest, "README.md")):
        print(f"publish: {a.dest}/README.md is still to write (what was run, the numbers, "
              "what they say)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
