#!/usr/bin/python3
"""The resilience test with a real process death, beside the scripted one:
the same trained policies, seeds and episodes, UAV K failing at slot 100.

    deploy/resilience_service.py STUDY [--scenario urban] [--method tag-mappo]
                                 [--seeds 1,2,3,4,5] [--episodes 5] [--agent 2]
                                 [--seed-offset 1000] [--bin-dir build] [--out FILE]

scripted: `envsim run --policy` in one process, with the spec's scheduled
failure (failure.uav = K, failure.slot = 100).
service:  deploy/run_local.py --policy: envsim and 4 actor processes over DDS,
no learner, and the launcher SIGKILLs actor K when envsim reaches slot 100
of the episode (--kill-actor K:EPISODE:100); envsim sees the liveliness
lapse and fails the UAV. One launcher run per episode (episode e is the last
of e + 1), since a killed actor's UAV stays down for the rest of its run.
Greedy, standard phase, 200 slots, no random failure; the policies are
STUDY/train/<method>-<scenario>-s<seed>/policy.tagw.

Prints and writes (--out) a Markdown table: each recovery number of the two
(deploy/study_data.py's definitions) and the paired difference service -
scripted with its 95 % interval over seeds (each seed's mean over its
episodes), and how many episodes have identical per-slot coverage.
"""
import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
from study_data import episode_recovery, paired_difference, seed_means, write_report  # noqa: E402

COMMON = ["--set", "episode.slots=200", "--phase", "standard"]
NUMBERS = [("share", "restored share (%)", 100.0, 1), ("dip", "lowest dip (%)", 100.0, 1),
           ("to90", "slots to 90 %", 1.0, 1), ("coverage_after", "coverage [f, f+30)", 1.0, 3),
           ("handoffs", "handoffs / episode", 1.0, 0)]


class _FailureSlot:
    """study_data.episode_recovery's view of a study: the failure slot only."""
    @staticmethod
    def failure_slot(e):
        drops = np.nonzero(e["alive_uavs"] < e["alive_uavs"][0])[0]
        return int(e["slot"][drops[0]]) if len(drops) else None


def episodes(trace_csv):
    """{episode: {column: array}} of a trace.csv."""
    by = {}
    with open(trace_csv) as f:
        for row in csv.DictReader(f):
            by.setdefault(int(row["episode"]), []).append(row)
    out = {}
    for ep, rows in by.items():
        cols = {}
        for key in ("slot", "coverage", "jain", "handoffs", "energy_efficiency_bps_per_w",
                    "alive_uavs"):
            cols[key] = np.array([float(r[key]) for r in rows])
        out[ep] = cols
    return out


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
    p.add_argument("--bin-dir", default=os.path.join(ROOT, "build"))
    p.add_argument("--out")
    a = p.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    tmp = tempfile.mkdtemp(prefix="tag_resilience_service_")
    results = {"scripted": {}, "service": {}}
    identical = 0
    try:
        for seed in seeds:
            policy = os.path.join(a.study, "train", f"{a.method}-{a.scenario}-s{seed}", "policy.tagw")
            if not os.path.isfile(policy):
                p.error(f"no trained policy {policy}")
            scripted = os.path.join(tmp, f"scripted-s{seed}")
            subprocess.run([os.path.join(a.bin_dir, "services", "envsim", "envsim"), "run", "--quiet",
                            "--policy", policy, "--method", a.method, "--scenario", a.scenario,
                            "--episodes", str(a.episodes), "--seed", str(seed + a.seed_offset),
                            "--run-dir", scripted, "--set", "failure.mode=scheduled", "--set",
                            f"failure.uav={a.agent}", "--set", "failure.slot=100"] + COMMON,
                           check=True, stdout=subprocess.DEVNULL)
            ref = episodes(os.path.join(scripted, "trace.csv"))
            for e in range(a.episodes):
                service = os.path.join(tmp, f"service-s{seed}-e{e}")
                res = subprocess.run(
                    [sys.executable, os.path.join(HERE, "run_local.py"), "--bin-dir", a.bin_dir,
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
                results["service"][(seed, e)] = episode_recovery(_FailureSlot, got)
                results["scripted"][(seed, e)] = episode_recovery(_FailureSlot, ref[e])
                shutil.rmtree(service, ignore_errors=True)
            print(f"seed {seed}: done", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    n_eps = len(seeds) * a.episodes
    lines = [f"Resilience with a real process death against the scripted failure: {a.method}, "
             f"{a.scenario}, UAV {a.agent} fails at slot 100, greedy, standard phase; seeds "
             f"{seeds}, {a.episodes} episodes each (`deploy/resilience_service.py`).", "",
             "| measure | scripted (in-process) | service (SIGKILL of the actor) | service - scripted, over seeds |",
             "|---|---|---|---|"]
    for key, name, scale, digits in NUMBERS:
        per = {w: {k: v[key] for k, v in results[w].items() if key in v} for w in results}
        s_means = {w: seed_means(per[w]) for w in per}
        mean, half, n = paired_difference(s_means["service"], s_means["scripted"])
        lvl = {w: np.mean(list(per[w].values())) * scale for w in per}
        lines.append(f"| {name} | {lvl['scripted']:.{digits}f} | {lvl['service']:.{digits}f} | "
                     f"{mean * scale:+.{digits}f} [{(mean - half) * scale:+.{digits}f}, "
                     f"{(mean + half) * scale:+.{digits}f}] (n={n}) |")
    lines += ["", f"Episodes whose per-slot coverage is identical in the two: {identical} of {n_eps}."]
    if a.out:
        write_report(lines, a.out)
    else:
        print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
