#!/usr/bin/python3
"""A study's per-run data, small enough to commit beside its tables:

    deploy/study/compact.py STUDY OUT_DIR [--every 10]

For each training run STUDY/train/<run>/ (and each run folder found under
STUDY/trials/ of a tune study) it writes, into OUT_DIR:
  <run>.updates.csv.gz   every --every-th update of train.csv (and the last):
                         the learner's diagnostics (losses, entropy, approx-KL,
                         clip fraction, explained variance against the GAE
                         targets and against the Monte Carlo return, ...)
  <run>.episodes.csv.gz  per block of --every episodes, the means of the
                         per-episode metrics (reward, coverage, Jain,
                         handoffs, energy efficiency, UAVs alive at the end),
                         with the block's first episode and its phase
Numbers keep 5 significant digits. A tune study's trial runs are named
<method>-trial<NNN>-<run>. Prints what it wrote and the total size.
"""
import argparse
import glob
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools.runs import TIMING_COLUMNS, read_rows, write_csv_gz  # noqa: E402

EPISODE_COLUMNS = ["reward", "coverage", "jain", "handoffs", "energy_efficiency_bps_per_w",
                   "alive_uavs_end"]


def short(v):
    try:
        return f"{float(v):.5g}"
    except ValueError:
        return v


def compact_run(folder, name, out, every):
    written = []
    updates = read_rows(os.path.join(folder, "train.csv"))
    if updates:
        keep = [c for c in updates[0] if c not in TIMING_COLUMNS]
        picked = [r for i, r in enumerate(updates) if i % every == every - 1 or i == len(updates) - 1]
        path = os.path.join(out, f"{name}.updates.csv.gz")
        write_csv_gz(path, keep, [[short(r[c]) for c in keep] for r in picked])
        written.append(path)
    episodes = read_rows(os.path.join(folder, "metrics.csv"))
    if episodes:
        rows = []
        for b in range(0, len(episodes), every):
            block = episodes[b:b + every]
            rows.append([block[0]["episode"], block[0]["phase"], len(block)] +
                        [short(sum(float(r[c]) for r in block) / len(block)) for c in EPISODE_COLUMNS])
        path = os.path.join(out, f"{name}.episodes.csv.gz")
        write_csv_gz(path, ["first_episode", "phase", "episodes"] + EPISODE_COLUMNS, rows)
        written.append(path)
    return written


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("study")
    p.add_argument("out")
    p.add_argument("--every", type=int, default=10)
    a = p.parse_args()
    if a.every < 1:
        p.error("--every must be at least 1")
    runs = [(f, os.path.basename(f)) for f in sorted(glob.glob(os.path.join(a.study, "train", "*")))]
    for f in sorted(glob.glob(os.path.join(a.study, "trials", "*", "trial*", "*"))):
        if os.path.isdir(f) and os.path.exists(os.path.join(f, "metrics.csv")):
            method, trial = f.split(os.sep)[-3:-1]
            runs.append((f, f"{method}-{trial}-{os.path.basename(f)}"))
    if not runs:
        print(f"compact: error: '{a.study}' holds no train/* nor trials/*/*/* run folders",
              file=sys.stderr)
        return 2
    os.makedirs(a.out, exist_ok=True)
    total = 0
    for folder, name in runs:
        for path in compact_run(folder, name, a.out, a.every):
            total += os.path.getsize(path)
    print(f"compact: {len(runs)} runs -> {a.out} ({total / 1024:.0f} kB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
