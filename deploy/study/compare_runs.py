#!/usr/bin/python3
"""Whether two run folders hold the same run, byte for byte: metrics.csv
(all but wall_time_s), train.csv (all but its timings) and policy.tagw of a
training; metrics.csv and trace.csv of an evaluation (`envsim run --policy`,
`run_local.py --policy`), all but wall_time_s and policy_version (the
service records the version its actors answered with).

    deploy/study/compare_runs.py RUN_A RUN_B

For a synchronous distributed run and its in-process twin (the same method,
scenario, seed, episodes, E and checkpoint interval) they must be equal
(docs/service.md: "The service is the algorithm, bit for bit"). A file in
one folder and not in the other is a difference. Exit status 0 if equal, 1
otherwise, naming the first difference.
"""
import csv
import filecmp
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools.runs import TIMING_COLUMNS as TIMINGS  # noqa: E402


def table(path, ignore):
    with open(path) as f:
        rows = list(csv.reader(f))
    keep = [i for i, c in enumerate(rows[0]) if c not in ignore]
    return [[r[i] for i in keep] for r in rows]


def main():
    import argparse
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_a", metavar="RUN_A")
    p.add_argument("run_b", metavar="RUN_B")
    args = p.parse_args()
    a, b = args.run_a, args.run_b
    for folder in (a, b):
        if not os.path.isdir(folder):
            p.error(f"{folder}: not a run folder")
    evaluation = not os.path.exists(os.path.join(a, "train.csv"))
    ignore = TIMINGS | ({"policy_version"} if evaluation else set())
    same = True
    for name in ("metrics.csv", "trace.csv") if evaluation else ("metrics.csv", "train.csv"):
        there = [os.path.exists(os.path.join(x, name)) for x in (a, b)]
        if not all(there):
            same = False
            print(f"{name}: only in {a if there[0] else b}" if any(there) else f"{name}: in neither")
            continue
        ta, tb = table(os.path.join(a, name), ignore), table(os.path.join(b, name), ignore)
        diff = next((i for i, (x, y) in enumerate(zip(ta, tb)) if x != y), None)
        if len(ta) != len(tb) or diff is not None:
            same = False
            print(f"{name}: differ ({len(ta)} and {len(tb)} lines; first differing line "
                  f"{diff + 1 if diff is not None else min(len(ta), len(tb)) + 1})")
        else:
            print(f"{name}: equal, {len(ta) - 1} rows (timings left out)")
    if evaluation:
        return 0 if same else 1
    if filecmp.cmp(os.path.join(a, "policy.tagw"), os.path.join(b, "policy.tagw"), shallow=False):
        print("policy.tagw: identical")
    else:
        same = False
        print("policy.tagw: differ")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
