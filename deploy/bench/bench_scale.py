#!/usr/bin/python3
"""The distributed service at K_U = 4, 16 and 64 UAVs: missed actions, the
obs -> action round trip and episodes per second, from real runs of
deploy/run_local.py (learner, envsim, actors over DDS on loopback).

    deploy/bench/bench_scale.py [--bin-dir build] [--episodes 4] [--envs 2]
                          [--sizes 4:140:1,16:140:1,64:10000:16] [--actor-cpus none|spread]

A size is UAVS:USERS:UAVS_PER_ACTOR_PROCESS. Each run trains --episodes
episodes; episodes/s is over the whole run after start-up (the learner's
update included), the round trip and the missed actions are envsim's own
summary.json at exit, and the longest liveliness gap is the largest time any
actor went without asserting its liveliness (the actors' summary.json): the
margin to the 0.5 s lease under this load. Prints a markdown table.
"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402
from tagtools.runs import read_rows, read_summary, summaries  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--episodes", type=int, default=4)
    p.add_argument("--envs", type=int, default=2)
    p.add_argument("--sizes", default="4:140:1,16:140:1,64:10000:16")
    p.add_argument("--actor-cpus", choices=["none", "spread"], default="none",
                   help="run_local.py --actor-cpus")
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
            cmd = [sys.executable, tp.RUN_LOCAL, "--bin-dir", args.bin_dir,
                   "--episodes", str(args.episodes), "--envs", str(args.envs), "--agents", str(k),
                   "--set", f"uav.count={k}", "--set", f"users.count={m}",
                   "--actors-per-process", str(per), "--run-dir", run, "--checkpoint-every", "1000",
                   "--actor-cpus", args.actor_cpus]
            res = subprocess.run(cmd, capture_output=True, text=True)
            if res.returncode != 0:
                print(res.stdout[-3000:], res.stderr[-3000:], file=sys.stderr)
                return 1
            envsim = read_summary(os.path.join(run, "logs", "envsim0.summary.json"))
            metrics = read_rows(os.path.join(run, "metrics.csv"))
            wall = float(metrics[-1]["wall_time_s"])
            gaps = [a["longest_liveliness_gap_ms"] for s in summaries(run, "actor").values()
                    for a in s["agents"]]
            slots, missed, lost = envsim["slots"], envsim["missed_actions"], envsim["liveliness_failures"]
            p50, p99 = envsim["round_trip_us"]["p50"], envsim["round_trip_us"]["p99"]
            row = (k, m, -(-k // per), slots, missed, lost, p50 / 1000, p99 / 1000,
                   len(metrics) / wall, max(gaps) if gaps else float("nan"))
            rows.append(row)
            print(f"K_U {k:3d}  M {m:6d}  {row[2]:2d} actor processes  {slots} slots  "
                  f"{missed} missed  round trip p50 {row[6]:.2f} ms p99 {row[7]:.2f} ms  "
                  f"{row[8]:.3f} episodes/s  longest liveliness gap {row[9]:.0f} ms", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print()
    print("\n".join(markdown_table(
        ["K_U", "M", "actor processes", "slots", "missed actions", "liveliness failures",
         "round trip p50 (ms)", "p99 (ms)", "episodes/s", "longest liveliness gap (ms; lease 500)"],
        [[r[0], r[1], r[2], r[3], r[4], r[5], f"{r[6]:.2f}", f"{r[7]:.2f}", f"{r[8]:.3f}",
          f"{r[9]:.0f}"] for r in rows])))
    print(f"\n({args.episodes} episodes of E = {args.envs} per run, synchronous, loopback UDP)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
