#!/usr/bin/python3
"""The obs -> action round trip of the local deployment, measured.

    deploy/bench/bench_round_trip.py [--runs 5] [--episodes 320] [--envs 16]
                               [--profile deploy/qos/local_shm.xml] [--bin-dir build]
                               [--actor-scheduling batch,normal] [--actor-cpus spread,none]
                               [--out-dir DIR]

Runs deploy/run_local.py (learner + envsim + 4 actors, real DDS) --runs
times per variant (each actor scheduling policy with each actor CPU
placement), interleaved so that the machine's drift falls on every variant
alike, with envsim logging each slot's round trip
(observations published -> every action in).  Prints one line per run and
then, per variant, the quantiles of all runs' slots pooled, the median of the
runs' p99, and the training speed (ms per episode in the steady state, from
metrics.csv).  Slot 0 of an iteration waits for new weights and is not a
round trip, so it is not counted.  Exit status 1 if any run failed, 2 if
--out-dir already holds run folders (run_local.py would resume them).
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402
from tagtools.runs import steady_ms_per_episode  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402


def parse_args():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=5)
    p.add_argument("--episodes", type=int, default=320)
    p.add_argument("--envs", type=int, default=16)
    p.add_argument("--profile", default=tp.QOS_LOCAL_SHM)
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--actor-scheduling", default="batch,normal",
                   help="comma-separated variants: batch, normal")
    p.add_argument("--actor-cpus", default="none",
                   help="comma-separated variants: spread, none (run_local.py --actor-cpus)")
    p.add_argument("--out-dir", help="keep the run folders here (default: a temporary folder)")
    a = p.parse_args()
    scheds = [v.strip() for v in a.actor_scheduling.split(",") if v.strip()]
    cpus = [v.strip() for v in a.actor_cpus.split(",") if v.strip()]
    for v in scheds:
        if v not in ("batch", "normal"):
            p.error(f"--actor-scheduling: '{v}' is neither batch nor normal")
    for v in cpus:
        if v not in ("spread", "none"):
            p.error(f"--actor-cpus: '{v}' is neither spread nor none")
    if not scheds or not cpus:
        p.error("--actor-scheduling and --actor-cpus need at least one variant each")
    a.variants = [f"{s}/{c}" for s in scheds for c in cpus]
    if a.runs < 1 or a.episodes < a.envs:
        p.error("--runs must be at least 1 and --episodes at least --envs")
    if not os.path.isfile(a.profile):
        p.error(f"--profile: no file '{a.profile}'")
    return a


def quantile(sorted_values, q):
    return sorted_values[min(len(sorted_values) - 1, int(q * len(sorted_values)))]


def one_run(a, variant, run_dir):
    sched, cpus = variant.split("/")
    cmd = [sys.executable, tp.RUN_LOCAL, "--episodes", str(a.episodes),
           "--envs", str(a.envs), "--profile", a.profile, "--bin-dir", a.bin_dir,
           "--run-dir", run_dir, "--actor-scheduling", sched, "--actor-cpus", cpus,
           "--round-trip-log"]
    out = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    log = os.path.join(run_dir, "logs", "envsim0_round_trip_us.txt")
    if out.returncode != 0 or not os.path.isfile(log):
        tail = "\n".join(out.stdout.splitlines()[-5:])
        return None, f"run failed (exit {out.returncode}):\n{tail}"
    with open(log) as f:
        rtt = sorted(int(line) for line in f if line.strip())
    return (rtt, steady_ms_per_episode(run_dir, a.envs)), None


def main():
    a = parse_args()
    base = a.out_dir or tempfile.mkdtemp(prefix="tag-bench-rtt-")
    os.makedirs(base, exist_ok=True)
    # run_local.py resumes an existing run folder: a benchmark must start afresh.
    def folder(v, r):
        return f"{v.replace('/', '-')}-{r}"
    taken = [d for d in (folder(v, r) for r in range(a.runs) for v in a.variants)
             if os.path.exists(os.path.join(base, d))]
    if taken:
        print(f"bench_round_trip: {base} already holds run folders ({', '.join(taken[:3])}"
              f"{', ...' if len(taken) > 3 else ''}); choose another --out-dir", file=sys.stderr)
        return 2
    pooled = {v: [] for v in a.variants}
    p99s = {v: [] for v in a.variants}
    speeds = {v: [] for v in a.variants}
    failed = False
    print(f"{a.runs} run(s) x {a.variants}, {a.episodes} episodes, E = {a.envs}, "
          f"{os.path.basename(a.profile)}; run folders in {base}"
          f"{'' if a.out_dir else ' (removed at the end unless a run fails)'}", flush=True)
    for r in range(a.runs):
        for v in a.variants:
            res, err = one_run(a, v, os.path.join(base, folder(v, r)))
            if err:
                print(f"run {r} {v}: {err}", flush=True)
                failed = True
                continue
            rtt, ms = res
            pooled[v] += rtt
            p99s[v].append(quantile(rtt, 0.99))
            speeds[v].append(ms)
            print(f"run {r} {v:13s}: {len(rtt)} slots, p50 {quantile(rtt, 0.5)} us, "
                  f"p99 {quantile(rtt, 0.99)} us, {ms:.1f} ms/episode", flush=True)
    table = []
    for v in a.variants:
        s = sorted(pooled[v])
        if s:
            table.append([v, len(s), quantile(s, 0.5), quantile(s, 0.9), quantile(s, 0.99),
                          quantile(s, 0.999), f"{statistics.median(p99s[v]):.0f}",
                          f"{statistics.median(speeds[v]):.1f}"])
    print()
    print("\n".join(markdown_table(["actor scheduling/CPUs", "slots", "p50 us", "p90 us", "p99 us",
                                   "p99.9 us", "median run p99 us", "ms/episode (median)"], table)))
    if not a.out_dir and not failed:
        shutil.rmtree(base, ignore_errors=True)  # a failed run's logs stay for reading
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
