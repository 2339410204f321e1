#!/usr/bin/python3
"""Fault-injection soak: the local deployment under repeated process deaths.

    deploy/fault_soak.py [--kills 20] [--episodes 400] [--envs 4] [--seed 0]
                         [--run-dir DIR] [--set key=value]...

At random moments it sends SIGKILL or SIGTERM to a random process (an actor,
the envsim or the learner), then restarts it. When the kills are done it lets
the run finish and checks that:
- the learner completed every episode;
- metrics.csv numbers the episodes 0..N-1, each once, never going back;
- no checkpoint was ever half-written (the learner sets an unreadable one
  aside as *.bad);
- every kill it was asked for happened before the run finished;
- at the end every process stopped on SIGTERM by itself (none had to be
  SIGKILLed), and no process of its DDS domain is left (read from /proc);
- no Fast DDS shared-memory file was added.
It prints what it did, one line a kill, then a summary line.
"""
import argparse
import csv
import glob
import os
import random
import signal
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import run_local  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--kills", type=int, default=20)
    p.add_argument("--episodes", type=int, default=400)
    p.add_argument("--envs", type=int, default=4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--run-dir")
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--min-gap", type=float, default=0.5, help="seconds between kills, at least")
    p.add_argument("--max-gap", type=float, default=3.0)
    p.add_argument("--timeout", type=float, default=600)
    a = p.parse_args()
    sys.argv = [sys.argv[0], "--episodes", str(a.episodes), "--envs", str(a.envs), "--seed",
                str(a.seed), "--checkpoint-every", "1"] + sum((["--set", s] for s in a.set), [])
    if a.run_dir:
        if os.path.exists(os.path.join(a.run_dir, "metrics.csv")):
            sys.exit(f"fault_soak: {a.run_dir} already holds a run; give a new --run-dir")
        sys.argv += ["--run-dir", a.run_dir]
    launcher = run_local.Launcher(run_local.parse_args())
    shm_before = set(glob.glob("/dev/shm/fastrtps_*"))
    rng = random.Random(a.seed)
    kinds = {"actor": 0, "envsim": 0, "learner": 0}
    launcher.start_all()
    t_end = time.time() + a.timeout
    forced = []
    try:
        for i in range(a.kills):
            time.sleep(rng.uniform(a.min_gap, a.max_gap))
            learner = launcher.procs["learner"]
            if learner.poll() is not None:
                print(f"[soak] the run finished before kill {i + 1}", flush=True)
                break
            victim = rng.choice(["learner", "envsim0"] + [f"actor{k}" for k in range(4)])
            sig = rng.choice([signal.SIGKILL, signal.SIGTERM])
            proc = launcher.procs[victim]
            proc.send_signal(sig)
            proc.wait(timeout=30)
            kinds[victim.rstrip("0123456789")] += 1
            print(f"[soak] kill {i + 1}: {signal.Signals(sig).name} {victim} (pid {proc.pid}); "
                  f"restarting", flush=True)
            time.sleep(0.3)
            launcher.restart(victim)
        learner = launcher.procs["learner"]
        code = learner.wait(timeout=max(1, t_end - time.time()))
    except Exception as e:  # a timeout or a wedged process: report and fail
        print(f"[soak] FAILED: {e!r}", flush=True)
        code = 1
    finally:
        forced = launcher.stop_all()

    problems = []
    if code != 0:
        problems.append(f"learner exit {code}")
    total = sum(kinds.values())
    if total != a.kills:
        problems.append(f"only {total} of {a.kills} kills happened before the run finished")
    if forced:
        problems.append(f"ignored SIGTERM and were SIGKILLed: {forced}")
    domain_left = run_local.domain_processes(launcher.domain)
    if domain_left:
        problems.append(f"processes of DDS domain {launcher.domain} left: pids {domain_left}")
    rows = list(csv.DictReader(open(os.path.join(launcher.run_dir, "metrics.csv"))))
    episodes = [int(r["episode"]) for r in rows]
    if episodes != list(range(a.episodes)):
        problems.append(f"metrics.csv episodes are not 0..{a.episodes - 1} once each "
                        f"({len(episodes)} rows)")
    bad = glob.glob(os.path.join(launcher.run_dir, "checkpoints", "*.bad"))
    if bad:
        problems.append(f"{len(bad)} unreadable checkpoint(s)")
    new_shm = set(glob.glob("/dev/shm/fastrtps_*")) - shm_before
    if new_shm:
        problems.append(f"{len(new_shm)} new shared-memory files")
    print(f"[soak] {total} kills survived (actor {kinds['actor']}, envsim {kinds['envsim']}, "
          f"learner {kinds['learner']}); {len(rows)} episodes; "
          + ("OK" if not problems else "PROBLEMS: " + "; ".join(problems)), flush=True)
    print(f"{0 if problems else 1} passed, {1 if problems else 0} failed")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
