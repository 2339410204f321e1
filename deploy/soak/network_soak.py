#!/usr/bin/python3
"""The service on three hosts under network faults, against the same run
without them.

    deploy/soak/network_soak.py [--bin-dir build] [--episodes 64] [--envs 8] [--seed 7]
        [--loss 0.05] [--cut actor2:AT_S:DURATION_S[:oneway]]... [--plan-seed N --faults 20]
        [--standby] [--discovery-server] [--restart actor2:eN]...
        [--no-clean] [--out DIR] [--set key=value]...

The hosts are network namespaces on one bridge (deploy/soak/netbed.py):
`learner`, `envsim` and `actor0` .. `actor3` (one UAV's actor each, as a
Kubernetes pod is), with --standby a seventh, `standby`, running a standby
learner (`--standby`, a higher ownership strength) on the same run
folder, as the Kubernetes manifests do; discovery by
unicast initial peers (deploy/qos/make_profile.py --peers) or, with
--discovery-server, through a Fast DDS Discovery Server on a host of its
own, `discovery` (as the containers and Kubernetes find each other); the
learner and envsim in synchronous mode. Faults:
  --loss RATE        that share of every packet between any two hosts
                     dropped at random, the whole run long;
  --cut ...          HOST cut off from the others AT seconds after the
                     service starts (or, as eN, once N episodes are written),
                     for DURATION_S (one-way: HOST's packets do not reach the
                     others); repeatable;
  --plan-seed N      a seeded mix of --faults losses and cuts over the run
                     (netbed.seeded_plan; the span is --span seconds);
  --restart HOST:eN  the process on HOST SIGKILLed once N episodes are
                     written and started again at once, as a supervisor
                     does (only in the run with faults); repeatable.
Unless --no-clean, the same run is made first without faults (the
reference). The summary (printed, and summary.json in --out) lists each
fault as it happened, then: the run's span and time per episode, envsim's
counters (missed actions, liveliness failures, round trips p50/p99), the
UAVs alive at each episode's end where fewer than the fleet, and how many
episodes differ from the reference (metrics.csv and train.csv but their
clock columns; policy.tagw byte for byte). Root only.
"""
import argparse
import csv
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))
import netbed  # noqa: E402
from tagtools import paths as tp  # noqa: E402

CLOCKS = {"wall_time_s", "env_steps_per_s"}
AGENTS = 4  # the default fleet; --agents with a fleet's --config for others


def actor_hosts(a):
    return [f"actor{k}" for k in range(a.agents)]


DISCOVERY_PORT = 11811


def hosts(a):
    return (["learner", "envsim"] + actor_hosts(a) + (["standby"] if a.standby else [])
            + (["discovery"] if a.discovery_server else []))


def parse_restart(text):
    """HOST:eN -> (HOST, N)."""
    m = re.fullmatch(r"([a-z0-9]+):e(\d+)", text)
    if not m:
        raise argparse.ArgumentTypeError(f"--restart {text!r}: HOST:eN (once N episodes are written), "
                                         "e.g. actor2:e16")
    return m.group(1), int(m.group(2))


class Restarts:
    """Kills the process of a host once so many episodes are written and
    starts it again at once with the same command, its log continued."""

    def __init__(self, bed, planned, written):
        self.bed, self.pending, self.written = bed, sorted(planned, key=lambda r: r[1]), written
        self.procs, self.happened = {}, []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def launch(self, host, cmd, log):
        self.procs[host] = (cmd, log, self.bed.popen(host, cmd, log))
        return self.procs[host][2]

    def current(self, host):
        return self.procs[host][2]

    def start(self):
        self._thread.start()
        return self

    def stop(self):
        self._stop.set()
        self._thread.join(10)

    def _loop(self):
        while self.pending and not self._stop.wait(0.05):
            written = self.written()
            while self.pending and written >= self.pending[0][1]:
                host, at = self.pending.pop(0)
                cmd, log, proc = self.procs[host]
                killed = self.bed.elapsed()
                proc.kill()
                proc.wait()
                self.procs[host] = (cmd, log, self.bed.popen(host, cmd, log, append=True))
                self.happened.append({"host": host, "at_episodes": at, "episodes_at_kill": written,
                                      "killed_at_s": killed, "restarted_at_s": self.bed.elapsed()})


def parse_cut(text):
    """HOST:AT:DURATION_S[:oneway]; AT in seconds from the start, or eN: once
    N episodes are written (a cut that falls in the same iteration on a
    fast or a loaded machine)."""
    parts = text.split(":")
    try:
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] != "oneway"):
            raise ValueError
        at_s, at_note = (0.0, int(parts[1][1:])) if parts[1].startswith("e") else (float(parts[1]), None)
        return netbed.PlannedFault(at_s, float(parts[2]), "cut", [parts[0]], one_way=len(parts) == 4,
                                   at_note=at_note)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--cut {text!r}: HOST:AT:DURATION_S[:oneway], AT seconds or "
                                         "eN (once N episodes are written), e.g. actor2:e16:2") from None


def rows(path):
    if not os.path.isfile(path):
        return []
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in CLOCKS} for r in csv.DictReader(f)]


def percentile(values, q):
    if not values:
        return None
    values = sorted(values)
    return values[min(len(values) - 1, int(q * len(values)))]


def one_run(a, work, name, plan=None, loss=None):
    """Runs the service on a fresh testbed; returns what it measured."""
    folder = os.path.join(work, name)
    os.makedirs(folder)
    bed = netbed.Testbed(hosts(a), subnet="10.238.0", tag=f"ns{os.getpid() % 100000}")
    sim = sum((["--set", s] for s in a.set), []) + (["--config", a.config] if a.config else [])
    with bed:
        profile = os.path.join(folder, "profile.xml")
        discovery = (["--discovery-server", f"{bed.addresses['discovery']}:{DISCOVERY_PORT}"]
                     if a.discovery_server else ["--peers", ",".join(bed.addresses.values())])
        subprocess.run(["/usr/bin/python3", os.path.join(tp.ROOT, "deploy", "qos", "make_profile.py")]
                       + discovery + ["-o", profile], check=True)
        if a.discovery_server:
            bed.popen("discovery", ["fast-discovery-server", "-i", "0", "-l", bed.addresses["discovery"],
                                    "-p", str(DISCOVERY_PORT)], os.path.join(folder, "discovery.log"))
        dds = ["--domain", "7", "--profile", profile]
        faults = []
        bed.start_clock()  # fault times from the service's start
        if loss:
            for host in bed.hosts:  # on every link: each host drops that share of what reaches it
                faults.append(bed.loss(host, loss, direction="in"))
        start = time.monotonic()

        def learner_on(host, extra):
            return bed.popen(host, [tp.binary(a.bin_dir, "learner"), "--run-dir",
                                    os.path.join(folder, "run"), "--episodes", str(a.episodes),
                                    "--envs", str(a.envs), "--seed", str(a.seed),
                                    "--summary", os.path.join(folder, f"{host}.json")] + extra + sim + dds,
                             os.path.join(folder, f"{host}.log"))
        learner = learner_on("learner", ["--ownership-strength", "1"])
        # The standby follows the learner over DDS and takes over the run
        # folder once the learner's writers are unmatched.
        standby = learner_on("standby", ["--standby", "--ownership-strength", "2"]) if a.standby else None
        timeout = ["--action-timeout", str(a.action_timeout)] if a.action_timeout is not None else []
        envsim = bed.popen("envsim", [tp.binary(a.bin_dir, "envsim_node"), "--envs", str(a.envs)] + timeout + [
                                      "--summary", os.path.join(folder, "envsim.json"),
                                      "--round-trip-log", os.path.join(folder, "round_trips.txt")]
                           + sim + dds, os.path.join(folder, "envsim.log"))
        metrics_csv = os.path.join(folder, "run", "metrics.csv")
        restarts = Restarts(bed, a.restart if plan is not None else [], lambda: len(rows(metrics_csv)))
        for k in range(a.agents):
            restarts.launch(f"actor{k}", [tp.binary(a.bin_dir, "actor"), "--agent", str(k), "--agents",
                                          str(a.agents)] + dds, os.path.join(folder, f"actor{k}.log"))
        restarts.start()
        sched = netbed.Scheduler(bed, plan, note=lambda: len(rows(metrics_csv))).start() if plan else None
        deadline = time.monotonic() + a.timeout

        def wait(p):
            try:
                return p.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:  # stalled: reported as exit None
                return None
        code = wait(learner)
        standby_code = wait(standby) if standby else None
        span = time.monotonic() - start
        restarts.stop()
        if sched:
            sched.stop()
            faults += sched.happened
        actors = [restarts.current(h) for h in actor_hosts(a)]
        for f in faults:
            bed.remove(f)
        rest = [envsim] + actors + [p for p in (learner, standby) if p is not None]
        for p in rest:
            if p.poll() is None:
                p.terminate()
        for p in rest:
            try:
                p.wait(15)
            except Exception:
                p.kill()
        left_rules = {h: bed.fault_rules(h) for h in bed.hosts}
    out = {"name": name, "learner_exit": code, "standby_exit": standby_code, "span_s": round(span, 2),
           "faults": [{"fault": f.description, "applied_at_s": f.applied_at_s, "removed_at_s": f.removed_at_s,
                       "episodes_at_apply": f.note_at_apply, "episodes_at_heal": f.note_at_heal,
                       "rules": f.rules} for f in faults],
           "restarts": restarts.happened,
           "fault_rules_left": {h: r for h, r in left_rules.items() if r},
           "namespaces_left": bed.leftovers()}
    for side in ("envsim", "learner", "standby"):
        path = os.path.join(folder, f"{side}.json")
        out[side] = json.load(open(path)) if os.path.isfile(path) else None
    trips = [int(x) for x in open(os.path.join(folder, "round_trips.txt")).read().split()] \
        if os.path.isfile(os.path.join(folder, "round_trips.txt")) else []
    out["round_trip_ms"] = {"p50": round(percentile(trips, 0.5) / 1000, 2) if trips else None,
                            "p99": round(percentile(trips, 0.99) / 1000, 2) if trips else None}
    log = open(os.path.join(folder, "envsim.log")).read() if os.path.isfile(os.path.join(folder, "envsim.log")) else ""
    out["lost_liveliness"] = re.findall(r"actor (\d+) lost liveliness", log)
    out["back"] = re.findall(r"actor (\d+) is back", log)
    # Where a reconnected actor was heard again: [agent, first episode of that iteration, slot].
    out["back_at"] = [[int(k), int(e), int(t)] for k, t, e in
                      re.findall(r"actor (\d+) is back at slot (\d+) of episodes (\d+)-", log)]
    out["metrics"] = rows(os.path.join(folder, "run", "metrics.csv"))
    out["train"] = rows(os.path.join(folder, "run", "train.csv"))
    policy = os.path.join(folder, "run", "policy.tagw")
    out["policy"] = open(policy, "rb").read() if os.path.isfile(policy) else None
    return out


def report(run, clean, agents):
    env = run["envsim"] or {}
    learner = run["learner"] or {}
    episodes = len(run["metrics"])
    line = {"run": run["name"], "learner_exit": run["learner_exit"], "episodes": episodes,
            "episode_numbers_in_order": [int(r["episode"]) for r in run["metrics"]] == list(range(episodes)),
            "span_s": run["span_s"],
            "ms_per_episode": round(1000 * run["span_s"] / episodes, 1) if episodes else None,
            "round_trip_ms": run["round_trip_ms"],
            "missed_actions": env.get("missed_actions"), "slots": env.get("slots"),
            "liveliness_failures": env.get("liveliness_failures"),
            "lost_liveliness": run["lost_liveliness"], "back": run["back"], "back_at": run["back_at"],
            # Iterations the learner asked an envsim to run again (steps lost to a partition).
            "repeated_iterations": learner.get("repeated_iterations"), "rollout_gaps": learner.get("rollout_gaps"),
            # With --standby: it took over (learner exit 4: superseded, it wrote nothing more).
            "standby_exit": run["standby_exit"],
            "learner_superseded": learner.get("superseded"),
            "standby_took_over": (run["standby"] or {}).get("took_over"),
            "standby_resumed_at_episode": (run["standby"] or {}).get("resumed_at_episode"),
            "alive_uavs_end_not_all": {r["episode"]: int(r["alive_uavs_end"]) for r in run["metrics"]
                                     if int(r["alive_uavs_end"]) != agents},
            "faults": run["faults"], "restarts": run["restarts"],
            "fault_rules_left": run["fault_rules_left"], "namespaces_left": run["namespaces_left"]}
    if clean is not None:
        differ = [i for i, (x, y) in enumerate(zip(run["metrics"], clean["metrics"])) if x != y]
        differ += list(range(min(len(run["metrics"]), len(clean["metrics"])),
                             max(len(run["metrics"]), len(clean["metrics"]))))
        updates = [i for i, (x, y) in enumerate(zip(run["train"], clean["train"])) if x != y]
        line["episodes_differing_from_clean"] = len(differ)
        line["first_differing_episode"] = differ[0] if differ else None
        line["updates_differing_from_clean"] = len(updates) + abs(len(run["train"]) - len(clean["train"]))
        line["policy_equal_to_clean"] = run["policy"] is not None and run["policy"] == clean["policy"]
        if clean["span_s"] and run["span_s"]:
            line["slowdown_vs_clean"] = round(run["span_s"] / clean["span_s"], 2)
    return line


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--episodes", type=int, default=64)
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--seed", type=int, default=7)
    p.add_argument("--set", action="append", default=[], help="simulator key=value, for both sides")
    p.add_argument("--config", help="a simulator YAML for both sides (a fleet: deploy/configs/fleets/k16.yaml)")
    p.add_argument("--agents", type=int, default=AGENTS,
                   help=f"UAVs, one actor host each (default {AGENTS}; the fleet's uav.count)")
    p.add_argument("--loss", type=float, help="share of every packet between hosts dropped")
    p.add_argument("--cut", type=parse_cut, action="append", default=[])
    p.add_argument("--plan-seed", type=int, help="a seeded mix of faults (with --faults, --span)")
    p.add_argument("--faults", type=int, default=10)
    p.add_argument("--span", type=float, default=60.0, help="seconds the seeded plan spreads over")
    p.add_argument("--standby", action="store_true",
                   help="a standby learner on a seventh host, `standby` (in both runs)")
    p.add_argument("--discovery-server", action="store_true",
                   help="discovery through a Fast DDS Discovery Server on a host of its own, `discovery`")
    p.add_argument("--restart", type=parse_restart, action="append", default=[],
                   help="HOST:eN: SIGKILL the process on HOST once N episodes are written, then start it again")
    p.add_argument("--no-clean", action="store_true", help="no reference run without faults")
    p.add_argument("--action-timeout", type=float, metavar="S",
                   help="envsim's deadline for a slot's actions (default: envsim's, 1 s)")
    p.add_argument("--timeout", type=float, default=1800)
    p.add_argument("--out", help="keep every log, run folder and summary.json here")
    a = p.parse_args()
    if os.geteuid() != 0:
        sys.exit("network_soak: needs root (ip netns, iptables)")
    # Stopped from outside (a test's timeout, Ctrl-C): the testbed stops its
    # processes and deletes its namespaces before the exit.
    netbed.exit_cleanly_on_signals()
    if a.loss is not None and not 0 < a.loss <= 1:
        p.error(f"--loss {a.loss}: a share in (0, 1]")
    for c in a.cut:
        if c.hosts[0] not in hosts(a):
            p.error(f"--cut {c.hosts[0]}: one of the hosts {', '.join(hosts(a))}")
    if a.out and os.path.exists(a.out) and os.listdir(a.out):
        sys.exit(f"network_soak: {a.out} is not empty; give a new --out")
    for host, _ in a.restart:
        if host not in actor_hosts(a):
            p.error(f"--restart {host}: an actor's host, actor0 .. actor{a.agents - 1}")
    plan = list(a.cut)
    if a.plan_seed is not None:
        plan += netbed.seeded_plan(a.plan_seed, a.span, hosts(a), a.faults)
    work = a.out or tempfile.mkdtemp(prefix="tag_netsoak.")
    os.makedirs(work, exist_ok=True)
    try:
        clean = None if a.no_clean else one_run(a, work, "clean")
        faulty = one_run(a, work, "faults", plan=plan, loss=a.loss)
        lines = ([report(clean, None, a.agents)] if clean else []) + [report(faulty, clean, a.agents)]
        for line in lines:
            print(json.dumps(line), flush=True)
        with open(os.path.join(work, "summary.json"), "w") as f:
            json.dump({"args": {k: v for k, v in vars(a).items() if k != "cut"},
                       "cuts": [vars(c) for c in a.cut], "plan": [vars(f) for f in plan],
                       "runs": lines}, f, indent=1)
        # With a standby, the run is done when one of the two finished it.
        finished = faulty["learner_exit"] == 0 or (a.standby and faulty["standby_exit"] == 0)
        bad = not finished or faulty["fault_rules_left"] or faulty["namespaces_left"]
        return 1 if bad else 0
    finally:
        if not a.out:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
