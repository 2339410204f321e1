#!/usr/bin/python3
"""The distributed service at K_U = 4, 16 and 64 UAVs: missed actions, the
obs -> action round trip and episodes per second, from real runs of
deploy/run_local.py (learner, envsim, actors over DDS on loopback).

    deploy/bench/bench_scale.py [--bin-dir build] [--episodes 4] [--envs 2]
                          [--sizes 4:140:1,16:140:1,64:10000:16]

A size is UAVS:USERS:UAVS_PER_ACTOR_PROCESS. Each run trains --episodes
episodes; episodes/s is over the whole run after start-up (the learner's
update included), the round trip and the missed actions are envsim's own
summary at exit, and the longest liveliness gap is the largest time any
actor went without asserting its liveliness (its own log at exit): the
margin to the 0.5 s lease under this load. Prints a markdown table.
"""
import argparse
import csv
import os
import re
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
GAP = re.compile(r"longest time without a liveliness assertion (\d+) ms")
SUMMARY = re.compile(r"(\d+) slots, (\d+) missed actions, .*?(\d+) liveliness failures.*"
                     r"round trip p50 (\d+) us, p99 (\d+) us")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bin-dir", default=os.path.join(ROOT, "build"))
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--envs", type=int, default=2)
    p.add_argument("--sizes", default="4:140:1,16:140:1,64:10000:16")
    args = p.parse_args()
    sizes = []
    for s in args.sizes.split(","):
        parts = s.split(":")
        if len(parts) != 3 or not all(x.isdigit() and int(x) > 0 for x in parts):
            p.error(f"--sizes: {s!r} is not UAVS:USERS:UAVS_PER_PROCESS")
        sizes.append(tuple(int(x) for x in parts))
    tmp = tempfile.mkdtemp(prefix="tag_bench_scale_")
    rows = []
    try:
        for k, m, per in sizes:
            run = os.path.join(tmp, f"k{k}-m{m}")
            cmd = [sys.executable, os.path.join(HERE, "run_local.py"), "--bin-dir", args.bin_dir,
                   "--episodes", str(args.episodes), "--envs", str(args.envs), "--agents", str(k),
                   "--set", f"uav.count={k}", "--set", f"users.count={m}",
                   "--actors-per-process", str(per), "--run-dir", run, "--checkpoint-every", "1000"]
            res = subprocess.run(cmd, capture_output=True, text=True)
            if res.returncode != 0:
                print(res.stdout[-3000:], res.stderr[-3000:], file=sys.stderr)
                return 1
            with open(os.path.join(run, "logs", "envsim0.log")) as f:
                found = SUMMARY.search(f.read())
            with open(os.path.join(run, "metrics.csv")) as f:
                metrics = list(csv.DictReader(f))
            wall = float(metrics[-1]["wall_time_s"])
            gaps = []
            for name in os.listdir(os.path.join(run, "logs")):
                if name.startswith("actor"):
                    with open(os.path.join(run, "logs", name)) as f:
                        gaps += [int(g) for g in GAP.findall(f.read())]
            slots, missed, lost, p50, p99 = (int(x) for x in found.groups())
            row = (k, m, -(-k // per), slots, missed, lost, p50 / 1000, p99 / 1000,
                   len(metrics) / wall, max(gaps) if gaps else float("nan"))
            rows.append(row)
            print(f"K_U {k:3d}  M {m:6d}  {row[2]:2d} actor processes  {slots} slots  "
                  f"{missed} missed  round trip p50 {row[6]:.2f} ms p99 {row[7]:.2f} ms  "
                  f"{row[8]:.3f} episodes/s  longest liveliness gap {row[9]} ms", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("\n| K_U | M | actor processes | slots | missed actions | liveliness failures | "
          "round trip p50 (ms) | p99 (ms) | episodes/s | longest liveliness gap (ms; lease 500) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]} | {r[4]} | {r[5]} | {r[6]:.2f} | {r[7]:.2f} | "
              f"{r[8]:.3f} | {r[9]} |")
    print(f"\n({args.episodes} episodes of E = {args.envs} per run, synchronous, loopback UDP)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
