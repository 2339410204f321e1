#!/usr/bin/python3
"""The service with real process deaths, as long as you like (issue 23,
item 5): one policy flown in-process (`envsim run --policy`, a share of the
fleet failing, staggered, in every episode) and over DDS (envsim and one
actor process per UAV, `run_local.py --policy`, failures off) with the
actors of those UAVs SIGKILLed at those slots of those episodes, started
again at their back slots (--recover-after) or as the next episode begins;
then `compare_runs.py` on the two folders (metrics.csv and trace.csv, every
slot of every episode).  With --train it trains instead (TAG-MAPPO, one
environment an iteration): `tag_learn train` with those failures against
the synchronous service with those deaths, and compare_runs.py compares
metrics.csv, train.csv and the final weights; the failures' episodes and
slots are read from a hover run of the same seed and settings (a failure
schedule depends on the seed alone, not on how the fleet flies).

    deploy/soak/fleet_deaths.py [--config deploy/configs/fleets/k16.yaml] [--episodes 10]
        [--share 0.25] [--recover-after SLOTS] [--seed 5] [--policy P | --train]
        [--run-dir DIR] [--bin-dir build] [--set key=value]...

Without --policy (and without --train) it first trains one for 4 episodes.
It prints the kills it asked for and compare_runs.py's verdict, and exits
with the latter's status.  CTest `fleet_service_several_kills` is the short
version.
"""
import argparse
import csv
import os
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def failure_plan(share, recover_after):
    """The in-process failures: `share` of the fleet in every episode, staggered."""
    sets = ["failure.probability=1", f"failure.share={share}", "failure.staggered=true"]
    if recover_after:
        sets.append(f"failure.recover_after_slots={recover_after}")
    return sum((["--set", s] for s in sets), [])


def in_process(bin_dir, policy, config, episodes, seed, run_dir, extra):
    """`envsim run` of `policy` (None: the hover controller over the training's
    phase schedule, for its failures)."""
    flown = (["--policy", policy, "--method", "tag-mappo", "--phase", "standard"] if policy else
             ["--controller", "hover", "--phase", "schedule"])
    subprocess.run([os.path.join(bin_dir, "services", "envsim", "envsim"), "run"] + flown +
                   ["--config", config, "--episodes", str(episodes), "--seed", str(seed),
                    "--run-dir", run_dir, "--quiet"] + extra, check=True, stdout=subprocess.DEVNULL)


def train_in_process(bin_dir, config, episodes, seed, run_dir, extra):
    subprocess.run([os.path.join(bin_dir, "services", "learner", "tag_learn"), "train", "--config",
                    config, "--episodes", str(episodes), "--envs", "1", "--seed", str(seed),
                    "--checkpoint-every", "1", "--run-dir", run_dir, "--quiet"] + extra,
                   check=True, stdout=subprocess.DEVNULL)


def deaths(trace_path):
    """{(episode, uav): (first slot down, first slot back after it or None)}
    from an in-process trace.csv."""
    out = {}
    with open(trace_path, newline="") as f:
        for r in csv.DictReader(f):
            e, t = int(r["episode"]), int(r["slot"])
            for key in r:
                if not (key.startswith("uav") and key.endswith("_alive")):
                    continue
                k = int(key[3:-len("_alive")])
                down = out.get((e, k))
                if r[key] == "0" and down is None:
                    out[(e, k)] = (t, None)
                elif r[key] == "1" and down is not None and down[1] is None:
                    out[(e, k)] = (down[0], t)
    return out


def kill_flags(died):
    """run_local.py's --kill-actor K:EPISODE:SLOT[:BACK] for each death."""
    flags = []
    for (e, k), (down, back) in sorted(died.items()):
        flags += ["--kill-actor", f"{k}:{e}:{down}" + (f":{back}" if back is not None else "")]
    return flags


def serve(bin_dir, policy, config, episodes, seed, run_dir, kills, extra, domain):
    """The same episodes over DDS, one environment an iteration (a killed
    actor fails its UAV in every environment of the iteration), flying
    `policy` or (None) training as train_in_process does; returns the
    launcher's output."""
    what = ["--policy", policy] if policy else ["--checkpoint-every", "1"]
    res = subprocess.run([sys.executable, os.path.join(SOURCE, "deploy", "run_local.py"),
                          "--bin-dir", bin_dir] + what + ["--config", config,
                          "--episodes", str(episodes), "--envs", "1", "--seed", str(seed),
                          "--run-dir", run_dir, "--domain", str(domain), "--set", "failure.mode=none"]
                         + extra + kills, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"the service run failed (exit {res.returncode}):\n{res.stdout}{res.stderr}")
    return res.stdout


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--config", default=os.path.join(SOURCE, "deploy", "configs", "fleets", "k16.yaml"))
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--share", type=float, default=0.25, help="of the fleet failing in every episode")
    p.add_argument("--recover-after", type=int, metavar="SLOTS",
                   help="failed UAVs come back after this many slots (their actors started again)")
    p.add_argument("--seed", type=int, default=5)
    p.add_argument("--policy", help="a policy.tagw for the fleet (default: trained for 4 episodes)")
    p.add_argument("--train", action="store_true", help="train in both, rather than fly a policy")
    p.add_argument("--run-dir", default=os.path.join(SOURCE, "runs", "fleet-deaths"))
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--domain", type=int, default=os.getpid() % 150 + 60)
    p.add_argument("--set", action="append", default=[], help="simulator override key=value, both runs")
    a = p.parse_args()
    if a.episodes < 1 or not 0 < a.share <= 1:
        p.error("--episodes must be at least 1 and --share in (0, 1]")
    if a.train and a.policy:
        p.error("--train trains its own policy: give --policy or --train, not both")
    if os.path.exists(os.path.join(a.run_dir, "service")):
        sys.exit(f"fleet_deaths: {a.run_dir} already holds a run; give a new --run-dir")
    sets = sum((["--set", s] for s in a.set), [])
    failures = sets + failure_plan(a.share, a.recover_after)
    local = os.path.join(a.run_dir, "in-process")
    if a.train:
        schedule = os.path.join(a.run_dir, "schedule")
        in_process(a.bin_dir, None, a.config, a.episodes, a.seed, schedule, failures)
        died = deaths(os.path.join(schedule, "trace.csv"))
        train_in_process(a.bin_dir, a.config, a.episodes, a.seed, local, failures)
        return report(a, None, died, local, sets)
    policy = a.policy
    if policy is None:
        train = os.path.join(a.run_dir, "train")
        subprocess.run([os.path.join(a.bin_dir, "services", "learner", "tag_learn"), "train",
                        "--config", a.config, "--episodes", "4", "--envs", "2", "--set",
                        "failure.mode=none", "--run-dir", train, "--quiet"] + sets,
                       check=True, stdout=subprocess.DEVNULL)
        policy = os.path.join(train, "policy.tagw")
    in_process(a.bin_dir, policy, a.config, a.episodes, a.seed, local, failures)
    return report(a, policy, deaths(os.path.join(local, "trace.csv")), local, sets)


def report(a, policy, died, local, sets):
    """The service run with `died`'s deaths, then compare_runs.py's verdict."""
    back = sum(1 for _, b in died.values() if b is not None)
    print(f"fleet_deaths: in-process, {len(died)} UAV failures over {a.episodes} episodes, "
          f"{back} back; the service kills those actors at those slots", flush=True)
    out = serve(a.bin_dir, policy, a.config, a.episodes, a.seed, os.path.join(a.run_dir, "service"),
                kill_flags(died), sets, a.domain)
    print(next((l for l in out.splitlines() if l.startswith("[launcher] done")), out[-500:]), flush=True)
    return subprocess.run([sys.executable, os.path.join(SOURCE, "deploy", "study", "compare_runs.py"),
                           local, os.path.join(a.run_dir, "service")]).returncode


if __name__ == "__main__":
    sys.exit(main())
