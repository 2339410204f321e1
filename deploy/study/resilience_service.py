#!/usr/bin/python3
"""The resilience test with a real process death, beside the scripted one:
the same trained policies, seeds and episodes, UAV K failing at slot 100.

    deploy/study/resilience_service.py STUDY [--scenario urban] [--method tag-mappo]
                                 [--seeds 1,2,3,4,5] [--episodes 5] [--agent 2]
                                 [--seed-offset 1000] [--bin-dir build] [--out FILE]

scripted: `envsim run --policy` in one process, with the spec's scheduled
failure (failure.uav = K, failure.slot = 100).
service:  deploy/run_local.py --policy: envsim and 4 actor processes over DDS,
no learner, and the launcher SIGKILLs actor K when envsim reaches slot 100
of the episode (--kill-actor K:EPISODE:100); envsim sees the liveliness
lapse and fails the UAV. One launcher run per episode (episode e is the last
of e + 1), each standing alone.
Greedy, standard phase, 200 slots, no random failure; the policies are
STUDY/train/<method>-<scenario>-s<seed>/policy.tagw.

Prints and writes (--out) a Markdown table: each recovery number of the two
(deploy/tagtools/study.py's episode_recovery) and the paired difference service -
scripted with its 95 % interval over seeds (each seed's mean over its
episodes), and how many episodes have identical per-slot coverage.
"""
import argparse
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402
from tagtools.runs import read_columns, run_name, split_episodes  # noqa: E402
from tagtools.stats import paired_difference, seed_means  # noqa: E402
from tagtools.study import episode_recovery, write_report  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402

COMMON = ["--set", "episode.slots=200", "--phase", "standard"]
NUMBERS = [("share", "restored share (%)", 100.0, 1), ("dip", "lowest dip (%)", 100.0, 1),
           ("to90", "slots to 90 %", 1.0, 1), ("coverage_after", "coverage [f, f+30)", 1.0, 3),
           ("handoffs", "handoffs / episode", 1.0, 0)]


def episodes(trace_csv):
    """{episode: {column: array}} of a trace.csv."""
    return {int(e["episode"][0]): e for e in split_episodes(read_columns(trace_csv))}


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("study")
    p.add_argument("--scenario", default="urban")
    p.add_argument("--method", default="tag-mappo")
    p.add_argument("--seeds", default="1,2,3,4,5")
    p.add_argument("--episodes", type=int, default=5)
    p.add_argument("--agent", type=int, default=2)
    p.add_argument("--seed-offset", type=int, default=1000,
                   help="episode seeds are seed + this (the study's resilience test: 1000)")
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--out")
    a = p.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    tmp = tempfile.mkdtemp(prefix="tag_resilience_service_")
    results = {"scripted": {}, "service": {}}
    identical = 0
    try:
        for seed in seeds:
            policy = os.path.join(a.study, "train", run_name(a.method, a.scenario, seed), "policy.tagw")
            if not os.path.isfile(policy):
                p.error(f"no trained policy {policy}")
            scripted = os.path.join(tmp, f"scripted-s{seed}")
            subprocess.run([tp.binary(a.bin_dir, "envsim"), "run", "--quiet",
                            "--policy", policy, "--method", a.method, "--scenario", a.scenario,
                            "--episodes", str(a.episodes), "--seed", str(seed + a.seed_offset),
                            "--run-dir", scripted, "--set", "failure.mode=scheduled", "--set",
                            f"failure.uav={a.agent}", "--set", "failure.slot=100"] + COMMON,
                           check=True, stdout=subprocess.DEVNULL)
            ref = episodes(os.path.join(scripted, "trace.csv"))
            for e in range(a.episodes):
                service = os.path.join(tmp, f"service-s{seed}-e{e}")
                res = subprocess.run(
                    [sys.executable, tp.RUN_LOCAL, "--bin-dir", a.bin_dir,
                     "--policy", policy, "--method", a.method, "--scenario", a.scenario,
                     "--episodes", str(e + 1), "--envs", "1", "--seed", str(seed + a.seed_offset),
                     "--run-dir",
                     service, "--kill-actor", f"{a.agent}:{e}:100", "--set", "failure.mode=none"]
                    + COMMON, capture_output=True, text=True)
                if res.returncode != 0 or "1 actor kill(s)" not in res.stdout:
                    print(res.stdout[-2000:], res.stderr[-2000:], file=sys.stderr)
                    return 1
                got = episodes(os.path.join(service, "trace.csv"))[e]
                identical += bool(np.array_equal(got["coverage"], ref[e]["coverage"]))
                results["service"][(seed, e)] = episode_recovery(got)
                results["scripted"][(seed, e)] = episode_recovery(ref[e])
                shutil.rmtree(service, ignore_errors=True)
            print(f"seed {seed}: done", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n_eps = len(seeds) * a.episodes
    lines = [f"Resilience with a real process death against the scripted failure: {a.method}, "
             f"{a.scenario}, UAV {a.agent} fails at slot 100, greedy, standard phase; seeds "
             f"{seeds}, {a.episodes} episodes each (`deploy/study/resilience_service.py`).", ""]
    table = []
    for key, name, scale, digits in NUMBERS:
        per = {w: {k: v[key] for k, v in results[w].items() if key in v} for w in results}
        s_means = {w: seed_means(per[w]) for w in per}
        mean, half, n = paired_difference(s_means["service"], s_means["scripted"])
        lvl = {w: np.mean(list(per[w].values())) * scale for w in per}
        table.append([name, f"{lvl['scripted']:.{digits}f}", f"{lvl['service']:.{digits}f}",
                      f"{mean * scale:+.{digits}f} [{(mean - half) * scale:+.{digits}f}, "
                      f"{(mean + half) * scale:+.{digits}f}] (n={n})"])
    lines += markdown_table(["measure", "scripted (in-process)", "service (SIGKILL of the actor)",
                             "service - scripted, over seeds"], table)
    lines += ["", f"Episodes whose per-slot coverage is identical in the two: {identical} of {n_eps}."]
    if a.out:
        write_report(lines, a.out)
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
