"""The local deployment's processes: the flags of deploy/run_local.py, the
Launcher that starts the learner, envsim(s), actors and monitor, pumps their
logs, kills and restarts actors for scripted faults and stops everything,
and the cleanup of Fast DDS's shared memory.  deploy/run_local.py is its
command; the fault soak (deploy/soak/fault_soak.py) drives it too.
"""
import argparse
import datetime
import glob
import json
import os
import re
import signal
import subprocess
import threading
import time

from tagtools import paths as tp
from tagtools.methods import LEARNED, PHASES, SCENARIO_ORDER
from tagtools.runs import run_name

ROOT = tp.ROOT
# How long after the learner's end an envsim may take to stop (the learner
# itself waits until the envsims have heard its SHUTDOWN and left).
ENVSIM_STOP_WAIT_S = 5


def config_values(p, path, sets):
    """The keys the launcher itself needs (uav.count, episode.slots) from the
    --config file and then the --set overrides (the services check the rest)."""
    values = {}
    if path:
        import yaml
        try:
            with open(path) as f:
                doc = yaml.safe_load(f) or {}
        except (OSError, yaml.YAMLError) as e:
            p.error(f"--config {path!r}: {e}")
        for section, key in (("uav", "count"), ("episode", "slots")):
            v = (doc.get(section) or {}).get(key) if isinstance(doc, dict) else None
            if v is not None:
                values[f"{section}.{key}"] = v
    for s in sets:
        key, _, value = s.partition("=")
        if key in ("uav.count", "episode.slots"):
            values[key] = value
    return values


def parse_args(argv=None, description=None):
    """run_local.py's flags, checked; `argv` None: the command line."""
    p = argparse.ArgumentParser(description=description,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--method", default="tag-mappo", choices=LEARNED)
    p.add_argument("--scenario", default="urban", choices=SCENARIO_ORDER)
    p.add_argument("--episodes", type=int, default=5000)
    p.add_argument("--envs", type=int, default=8, help="environments per envsim")
    p.add_argument("--envsims", type=int, default=1)
    p.add_argument("--agents", type=int, help="UAVs (default: the configuration's uav.count, 4)")
    p.add_argument("--config", help="simulator YAML config, as envsim's --config (e.g. "
                                    "deploy/configs/fleets/k16.yaml)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--run-dir")
    p.add_argument("--domain", type=int, help="DDS domain (default: derived from the PID)")
    p.add_argument("--profile", default=tp.QOS_LOCAL)
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--kill-actor", action="append", default=[], metavar="K:EPISODE:SLOT[:BACK]",
                   help="SIGKILL actor K at slot SLOT of the iteration that holds EPISODE (its "
                        "UAV fails in all of that iteration's episodes) and start it again as "
                        "the next iteration begins (in-process a failed UAV is back at the next "
                        "episode); with BACK, start it again at slot BACK of that iteration, "
                        "its UAV serving from there (as failure.recover_after_slots = BACK - "
                        "SLOT in-process)")
    p.add_argument("--restart-after", type=float, help="restart a killed actor after S seconds")
    p.add_argument("--deaf-actor", action="append", default=[], metavar="K:N",
                   help="fault injection: actor K receives nothing after N answers while its "
                        "liveliness stays asserted (a wedged transport's symptom); envsim asks "
                        "for its replacement after --wedged-after-slots slots")
    p.add_argument("--wedged-after-slots", type=int, metavar="N",
                   help="envsim asks for an actor's replacement after N slots in a row "
                        "unanswered with its liveliness asserted (default 20; 0: never)")
    p.add_argument("--set", action="append", default=[], help="simulator override key=value")
    p.add_argument("--preset", default="tuned",
                   help="the learner's settings: tuned (the default) or table2 (the paper's "
                        "Table II); deploy/configs/learner/presets.yaml")
    p.add_argument("--ppo", action="append", default=[], help="MAPPO override key=value")
    p.add_argument("--qmix", action="append", default=[], help="QMIX override key=value")
    p.add_argument("--checkpoint-every", type=int, default=10)
    p.add_argument("--async", dest="async_mode", action="store_true",
                   help="asynchronous training with a bounded policy lag")
    p.add_argument("--max-policy-lag", type=int, default=2)
    p.add_argument("--actor-scheduling", choices=["batch", "normal"], default="batch",
                   help="Linux scheduling policy of the actors (see the actor's --scheduling)")
    p.add_argument("--actor-cpus", choices=["spread", "none"], default="none",
                   help="none: the kernel places the actors; spread: actor k runs on the "
                        "k-th CPU this launcher may use (modulo their number; the actor's "
                        "--cpu), slower since the critic's epochs overlap the rollout "
                        "(docs/benchmarks.md)")
    p.add_argument("--policy", help="evaluate this trained policy (a policy.tagw) over the "
                   "service: envsim and the actors, no learner")
    p.add_argument("--policy-arch", choices=["mlp", "attention"],
                   help="the actors' architecture (default: --ppo actor=..., else mlp)")
    p.add_argument("--sample", action="store_true",
                   help="with --policy: the actors sample their policy (default: greedy)")
    p.add_argument("--phase", choices=PHASES, default="standard",
                   help="with --policy: the mobility phase of every episode")
    p.add_argument("--action-timeout", type=float, metavar="S",
                   help="envsim's deadline for a slot's actions (default 1 s); a long one "
                        "keeps a loaded machine's late actors from hovering")
    p.add_argument("--round-trip-log", action="store_true",
                   help="envsim writes every slot's obs->action round trip (us) to "
                        "logs/envsim<i>_round_trip_us.txt at exit")
    p.add_argument("--live", nargs="?", const=8765, type=int, metavar="PORT",
                   help="start the monitor: the live view on http://127.0.0.1:PORT/ "
                        "(default 8765; 0: any free port)")
    p.add_argument("--actors-per-process", type=int, default=1, metavar="N",
                   help="UAVs per actor process (each UAV still on a liveliness writer of its "
                        "own, so killing a process fails exactly its UAVs); default 1")
    p.add_argument("--allow-faults", action="store_true",
                   help="with --live: the page may kill or restart actors")
    p.add_argument("--no-supervise", dest="supervise", action="store_false",
                   help="do not start again a process that died (by default any process that "
                        "dies, but for an exit 0 or a kill this launcher made on purpose, is "
                        "started again after a back-off, within --restart-budget)")
    p.add_argument("--standby-learner", action="store_true",
                   help="a second learner process follows the first and takes over when its "
                        "DDS liveliness is lost (resuming from the newest checkpoint; DDS "
                        "exclusive ownership keeps one learner heard); a new standby is "
                        "started after each takeover, within --restart-budget")
    p.add_argument("--restart-budget", type=int, default=5, metavar="N",
                   help="restarts a process may have before the run ends with an error "
                        "naming it (default 5)")
    p.add_argument("--restart-backoff", type=float, default=1.0, metavar="S",
                   help="seconds before a restart of a process, doubled for each of its "
                        "restarts in the last minute, at most 10 (default 1)")
    p.add_argument("--progress-every", type=int, default=0, metavar="EPISODES",
                   help="print the learner's progress line once every EPISODES episodes "
                        "(default 0: every line, one an iteration)")
    a = p.parse_args(argv)
    if a.progress_every < 0:
        p.error(f"--progress-every {a.progress_every}: a number of episodes, 0 or more")
    configured = config_values(p, a.config, a.set)
    if a.agents is None:
        a.agents = int(configured.get("uav.count", 4))
    elif "uav.count" in configured and int(configured["uav.count"]) != a.agents:
        p.error(f"--agents {a.agents} but the configuration's uav.count is {configured['uav.count']}")
    if a.live is not None and not 0 <= a.live <= 65535:
        p.error(f"--live {a.live}: a TCP port is 0 to 65535")
    if not 1 <= a.actors_per_process <= a.agents:
        p.error(f"--actors-per-process {a.actors_per_process}: between 1 and --agents {a.agents}")
    if a.allow_faults and a.live is None:
        p.error("--allow-faults is for --live")
    if a.standby_learner and a.policy:
        p.error("--standby-learner is for training; --policy evaluates with no learner")
    if a.restart_budget < 0 or a.restart_backoff < 0:
        p.error("--restart-budget and --restart-backoff must not be negative")
    if a.episodes < 1 or a.envs < 1 or a.envsims < 1:
        p.error("--episodes, --envs and --envsims must be positive")
    for f in a.deaf_actor:
        parts = f.split(":")
        if len(parts) != 2 or not all(x.isdigit() for x in parts) or int(parts[0]) >= a.agents:
            p.error(f"--deaf-actor {f!r} is not K:N with K < {a.agents}")
    if a.wedged_after_slots is not None and a.wedged_after_slots < 0:
        p.error("--wedged-after-slots must not be negative")
    slots = int(configured.get("episode.slots", 200)) if str(configured.get("episode.slots", 200)).isdigit() else 200
    for f in a.kill_actor:
        parts = f.split(":")
        if len(parts) not in (3, 4) or not all(x.isdigit() for x in parts) or \
                int(parts[0]) >= a.agents:
            p.error(f"--kill-actor {f!r} is not K:EPISODE:SLOT[:BACK] with K < {a.agents}")
        if len(parts) == 4 and not int(parts[2]) < int(parts[3]) < slots:
            p.error(f"--kill-actor {f!r}: slot BACK {parts[3]} must follow slot {parts[2]} "
                    f"within the episode's {slots} slots")
        if int(parts[1]) >= a.episodes:
            p.error(f"--kill-actor {f!r}: episode {parts[1]} is not one of the run's "
                    f"{a.episodes} episodes (0..{a.episodes - 1})")
        if int(parts[2]) >= slots:
            p.error(f"--kill-actor {f!r}: slot {parts[2]} is not one of an episode's {slots} "
                    f"slots (0..{slots - 1})")
    if a.policy is not None:
        if not os.path.isfile(a.policy):
            p.error(f"--policy: no file {a.policy!r}")
        if a.envsims != 1:
            p.error("--policy evaluates with one envsim")
    elif a.sample:
        p.error("--sample is for --policy")
    for name in ("learner", "envsim_node", "actor") + (("monitor",) if a.live is not None else ()):
        if not os.access(tp.binary(a.bin_dir, name), os.X_OK):
            p.error(f"--bin-dir {a.bin_dir!r}: no executable {tp.relative_binary(name)} "
                    "(build first: bash deploy/setup.sh build)")
    if not os.path.isfile(a.profile):
        p.error(f"--profile: no file {a.profile!r}")
    return a


def domain_processes(domain):
    """PIDs of the processes whose command line names `--domain <domain>`."""
    pids = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                args = f.read().split(b"\0")
        except OSError:
            continue
        if any(x == b"--domain" and y == str(domain).encode() for x, y in zip(args, args[1:])):
            pids.append(int(pid))
    return pids


class Launcher:
    def __init__(self, args):
        self.a = args
        stamp = datetime.datetime.utcnow().strftime("%Y%m%d-%H%M%S")
        self.run_dir = args.run_dir or os.path.join(
            "runs", f"{run_name(args.method, args.scenario, args.seed)}-{stamp}")
        self.logs = os.path.join(self.run_dir, "logs")
        os.makedirs(self.logs, exist_ok=True)
        self.domain = args.domain if args.domain is not None else os.getpid() % 200 + 10
        # What an earlier run of this domain left (killed participants' ports
        # and participant-id claims) goes first, while none of it runs.
        clean_shared_memory(self.domain)
        self.procs = {}   # name -> Popen
        self.cmds = {}    # name -> (command, line handler): restart() starts it again
        self.lock = threading.Lock()
        self.stopping = False
        self.stop_signal = None  # set by the signal handler; the main loop stops everything
        self.kills = 0
        self.lingering = []  # envsims still there after the learner's end (run)
        # Scripted kills asked for (K:EPISODE:SLOT) and those envsim announced.
        # A kill with a BACK slot is also a restart asked for, (K, E, BACK).
        self.faults_asked = {tuple(int(x) for x in f.split(":")[:3]) for f in args.kill_actor}
        self.restarts_asked = {(int(k), int(e), int(b)) for k, e, _, b in
                               (f.split(":") for f in args.kill_actor if f.count(":") == 3)}
        self.faults_announced = set()
        self.restarts_announced = set()
        # Fault injection: UAV -> answers before its actor goes deaf (its first
        # start only: the replacement hears again).
        self.deaf = {int(k): int(n) for k, n in (f.split(":") for f in args.deaf_actor)}
        self.replacements = 0  # actors replaced at envsim's "FAULT replace-actor"
        # The supervisor's state: processes this launcher killed on purpose
        # (not restarted unless asked), restarts due, each restart's cause.
        self.intended = set()
        self.pending = set()
        self.restarts = {}  # name -> [{"after_s", "cause"}]
        self.gave_up = None  # (name, cause) of a process past its budget
        # Every learner start gets a higher DDS ownership strength: a learner
        # stopped and continued after another took over is not heard again.
        self.learner_strength = 0
        self.learner_died_at = None  # when the active learner was seen dead (standby mode)
        self.takeovers = 0
        self.t0 = time.time()
        self.progress_printed = None  # the last progress line's episodes // --progress-every

    def common(self):
        sim = ["--config", os.path.abspath(self.a.config)] if self.a.config else []
        for s in self.a.set:
            sim += ["--set", s]
        return ["--domain", str(self.domain), "--profile", self.a.profile], sim

    def summary_path(self, name):
        """Where process `name` writes its summary.json at exit."""
        return os.path.join(self.logs, f"{name}.summary.json")

    def start(self, name, cmd, on_line=None):
        """Starts process `name` (its log: logs/<name>.log; its summary at exit:
        logs/<name>.summary.json, by the --summary flag every service takes).
        Returns its Popen, or None once the launcher is stopping."""
        if "--summary" not in cmd:
            cmd = cmd + ["--summary", self.summary_path(name)]
        self.cmds[name] = (cmd, on_line)
        # Under the lock stop_processes sets `stopping` with: a restart due as
        # the run ends (the supervisor's timer, envsim's restart of a killed
        # actor) either starts before the processes are listed to be stopped
        # or not at all; a later start would outlive the run.  The process and
        # `intended` together, under the lock the supervisor reads both with:
        # between the two it saw a scripted kill's dead process as not
        # intended and started a second actor beside the one envsim's restart
        # asked for.
        with self.lock:
            if self.stopping:
                return None
            log = open(os.path.join(self.logs, f"{name}.log"), "a")
            proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True, bufsize=1, start_new_session=True)
            self.procs[name] = proc
            self.intended.discard(name)

        def pump():
            for line in proc.stdout:
                log.write(line)
                log.flush()
                if on_line:
                    on_line(line)
            log.close()
        threading.Thread(target=pump, daemon=True).start()
        return proc

    def restart(self, name):
        if name in ("learner", "learner-standby"):  # a new ownership strength
            return self.start_learner(standby=name == "learner-standby")
        cmd, on_line = self.cmds[name]
        return self.start(name, cmd, on_line)

    def start_learner(self, standby=False):
        """The learner (name `learner`) or its standby (`learner-standby`)."""
        a = self.a
        dds, sim = self.common()
        ppo = sum((["--ppo", s] for s in a.ppo), []) + sum((["--qmix", s] for s in a.qmix), [])
        self.learner_strength += 1
        name = "learner-standby" if standby else "learner"
        if not standby:
            self.learner_died_at = None  # a new learner: its death waits for the standby anew
        # A standby's summary is its own (a takeover, then the next standby's
        # leaving, would write one file twice).
        summary = self.summary_path(f"{name}-{self.learner_strength}" if standby else name)
        return self.start(name, [tp.binary(a.bin_dir, "learner"), "--summary", summary,
                                 "--method", a.method, "--preset", a.preset,
                                 "--episodes", str(a.episodes), "--seed", str(a.seed),
                                 "--run-dir", self.run_dir, "--envsims", str(a.envsims),
                                 "--envs", str(a.envs), "--checkpoint-every",
                                 str(a.checkpoint_every), "--max-policy-lag", str(a.max_policy_lag),
                                 "--ownership-strength", str(self.learner_strength)]
                          + (["--async"] if a.async_mode else [])
                          + (["--standby"] if standby else [])
                          + ["--scenario", a.scenario] + sim + ppo + dds,
                          self.on_standby_line if standby else self.on_learner_line)

    def on_standby_line(self, line):
        self.on_learner_line(line)
        if "learner: standby took over" not in line or self.stopping:
            return
        # The standby is the learner now; the one it replaced is ended if it
        # is still there (stopped), and a new standby follows.
        with self.lock:
            old = self.procs.get("learner")
            self.procs["learner"] = self.procs.pop("learner-standby")
        if old is not None and old.poll() is None:
            old.kill()
            old.wait()
            cause = "stopped (liveliness lost), SIGKILLed"
        else:
            code = old.returncode if old is not None else 0
            cause = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit status {code}"
        self.takeovers += 1
        self.learner_died_at = None  # the standby is the learner now
        self.restarts.setdefault("learner", []).append(
            {"after_s": round(time.time() - self.t0, 1), "cause": f"{cause}; the standby took over"})
        self.write_restarts()
        print(f"[launcher] the standby learner took over ({cause})", flush=True)
        if len(self.restarts["learner"]) <= self.a.restart_budget:
            self.start_learner(standby=True)
        else:
            print("[launcher] no new standby: the learner's restart budget is spent", flush=True)

    def actor_name(self, k):
        """The process serving UAV k: actor<k>, or actors<a>-<b> with
        --actors-per-process > 1."""
        n = self.a.actors_per_process
        if n == 1:
            return f"actor{k}"
        first = k - k % n
        return f"actors{first}-{min(first + n, self.a.agents) - 1}"

    def start_actor(self, k):
        """Starts the process serving UAV k (and, in groups, its neighbours)."""
        dds, _ = self.common()
        b = tp.binary(self.a.bin_dir, "actor")
        cpus = sorted(os.sched_getaffinity(0))
        n = self.a.actors_per_process
        group = k // n
        pin = (["--cpu", str(cpus[group % len(cpus)])]
               if self.a.actor_cpus == "spread" and len(cpus) > 1 else [])
        first = group * n
        who = (["--agent", str(k)] if n == 1 else
               ["--agents-range", f"{first}-{min(first + n, self.a.agents) - 1}"])
        # The actors run the architecture the learner trains (--ppo actor=...).
        arch = self.a.policy_arch or next(
            (s.split("=", 1)[1] for s in reversed(self.a.ppo) if s.startswith("actor=")), "mlp")
        weights = ["--policy", self.a.policy] if self.a.policy else []
        if k in self.deaf:
            weights += ["--deaf-after", str(self.deaf.pop(k))]
        self.start(self.actor_name(k), [b] + who + ["--agents", str(self.a.agents),
                                 "--seed", str(self.a.seed), "--policy-arch", arch] + weights + [
                                 "--scheduling", self.a.actor_scheduling] + pin + dds)

    def replace_actor(self, k, why):
        """envsim found actor k wedged (answers nothing, liveliness asserted):
        a new process, a new participant and ports.  Counted as a restart of
        that process, within its budget."""
        name = self.actor_name(k)
        with self.lock:
            proc = self.procs.get(name)
        done = len(self.restarts.get(name, []))
        if done >= self.a.restart_budget:
            self.gave_up = (name, f"wedged ({why}) past its restart budget")
            return
        self.restarts.setdefault(name, []).append(
            {"after_s": round(time.time() - self.t0, 1), "cause": f"wedged transport: {why}"})
        self.write_restarts()
        if proc and proc.poll() is None:
            self.intended.add(name)
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
        self.replacements += 1
        print(f"[launcher] replacing {name} (pid {proc.pid if proc else '-'}): {why}", flush=True)
        self.start_actor(k)

    def on_envsim_line(self, line):
        if line.startswith("FAULT replace-actor"):
            words = line.split(maxsplit=5)  # FAULT replace-actor K slot T (why)
            if not self.stopping:
                self.replace_actor(int(words[2]), words[5].strip("()\n"))
            return
        if line.startswith("FAULT restart-missed"):
            words = line.split()  # FAULT restart-missed K episode E slot B
            self.restarts_announced.discard((int(words[2]), int(words[4]), int(words[6])))
            return
        if line.startswith("FAULT restart-actor"):
            words = line.split()  # FAULT restart-actor K episode E slot B
            k = int(words[2])
            self.restarts_announced.add((k, int(words[4]), int(words[6])))
            with self.lock:
                proc = self.procs.get(self.actor_name(k))
            if not self.stopping and (proc is None or proc.poll() is not None):
                print(f"[launcher] restarting actor {k}: {line.strip()}", flush=True)
                self.start_actor(k)
            return
        if not line.startswith("FAULT kill-actor"):
            return
        words = line.split()  # FAULT kill-actor K episode E slot S
        k = int(words[2])
        if len(words) == 7:
            self.faults_announced.add((k, int(words[4]), int(words[6])))
        if self.kill_actor(k, line.strip()) and self.a.restart_after is not None:
            def restart():
                time.sleep(self.a.restart_after)
                if not self.stopping:
                    print(f"[launcher] restarting actor {k}", flush=True)
                    self.start_actor(k)
            threading.Thread(target=restart, daemon=True).start()

    def faults_missed(self):
        """The scripted kills (K:E:S) and restarts (K:E:BACK, "restart") asked
        for that envsim never announced (a restart whose actor did not answer
        in time is not served: envsim's "FAULT restart-missed")."""
        return sorted([":".join(map(str, f)) for f in self.faults_asked - self.faults_announced] +
                      ["restart " + ":".join(map(str, f))
                       for f in self.restarts_asked - self.restarts_announced])

    def kill_actor(self, k, why):
        """SIGKILLs actor k if this launcher runs it; True if it did."""
        with self.lock:
            proc = self.procs.get(self.actor_name(k))
        if not proc or proc.poll() is not None:
            return False
        self.intended.add(self.actor_name(k))  # a scripted failure: not restarted by the supervisor
        os.kill(proc.pid, signal.SIGKILL)  # a real node failure
        self.kills += 1
        print(f"[launcher] SIGKILL actor {k} (pid {proc.pid}): {why}", flush=True)
        return True

    def on_monitor_line(self, line):
        if line.startswith("MONITOR listening on "):
            print(f"[launcher] live view: {line.split()[-1]}", flush=True)
            return
        parts = line.split()
        # From the page (--allow-faults): only actors this launcher started.
        if len(parts) == 3 and parts[0] == "FAULT" and parts[2].isdigit() and \
                int(parts[2]) < self.a.agents and not self.stopping:
            k = int(parts[2])
            if parts[1] == "kill-actor":
                self.kill_actor(k, "asked by the live view")
            elif parts[1] == "restart-actor":
                with self.lock:
                    proc = self.procs.get(self.actor_name(k))
                if proc and proc.poll() is not None:
                    print(f"[launcher] restarting actor {k}: asked by the live view", flush=True)
                    self.start_actor(k)

    def start_monitor(self):
        if self.a.live is None:
            return
        dds, _ = self.common()
        b = tp.binary(self.a.bin_dir, "monitor")
        self.start("monitor", [b, "--port", str(self.a.live), "--web-dir", tp.MONITOR_WEB]
                   + (["--allow-faults"] if self.a.allow_faults else []) + dds,
                   self.on_monitor_line)

    def on_learner_line(self, line):
        if line.startswith("episode"):  # "episode    200/1500  reward ..."
            every = self.a.progress_every
            done = line.split()[1].split("/")
            if every and done[0].isdigit():
                step = int(done[0]) // every
                if step == self.progress_printed and done[0] != done[-1]:
                    return  # the last line is always printed
                self.progress_printed = step
            print(line.rstrip(), flush=True)
        elif line.startswith("learner:") or "error" in line:
            print(line.rstrip(), flush=True)

    def on_evaluation_line(self, line):
        if "evaluation:" in line or "error" in line:
            print(line.rstrip(), flush=True)
        self.on_envsim_line(line)

    def restart_count(self):
        return sum(len(v) for v in self.restarts.values())

    def write_restarts(self):
        """<run>/restarts.json: every restart the supervisor made, with its cause."""
        path = os.path.join(self.run_dir, "restarts.json")
        with open(path + ".tmp", "w") as f:
            json.dump(self.restarts, f, indent=1)
        os.replace(path + ".tmp", path)

    def supervise(self, main):
        """Starts again, after a back-off, any process that died: not by an
        exit 0 (its work is done), not killed by this launcher on purpose, and
        not the main process of an evaluation (a restart would redo its run
        folder).  A process past its budget sets gave_up."""
        with self.lock:
            procs = dict(self.procs)
            intended = set(self.intended)
        for name, p in procs.items():
            code = p.poll()
            if code is None or code == 0 or name in intended or name in self.pending:
                continue
            if name == "learner" and self.standby_alive():
                # The standby takes over within about its lease; if it has
                # not after 15 s, the learner is restarted as without one.
                self.learner_died_at = self.learner_died_at or time.time()
                if time.time() - self.learner_died_at < 15:
                    continue
            cause = f"signal {signal.Signals(-code).name}" if code < 0 else f"exit status {code}"
            if self.a.policy and name == main:
                self.gave_up = (name, cause)
                return
            done = len(self.restarts.get(name, []))
            if done >= self.a.restart_budget:
                self.gave_up = (name, cause)
                return
            self.restarts.setdefault(name, []).append(
                {"after_s": round(time.time() - self.t0, 1), "cause": cause})
            self.write_restarts()
            # The back-off doubles with each restart of the last minute (a
            # process that stayed up that long starts again at the base).
            now_s = time.time() - self.t0
            recent = sum(1 for r in self.restarts[name][:-1] if now_s - r["after_s"] < 60)
            delay = min(10.0, self.a.restart_backoff * 2 ** recent)
            print(f"[launcher] {name} died ({cause}); restart {done + 1} of "
                  f"{self.a.restart_budget} in {delay:.1f} s", flush=True)
            self.pending.add(name)

            def again(n=name, dead=p):
                with self.lock:
                    current = self.procs.get(n)
                # Not if another started it meanwhile (envsim's restart of a killed actor).
                if not self.stopping and self.stop_signal is None and current is dead:
                    self.restart(n)
                self.pending.discard(n)
            timer = threading.Timer(delay, again)
            timer.daemon = True  # a run that ends meanwhile need not wait for it
            timer.start()

    def standby_alive(self):
        with self.lock:
            p = self.procs.get("learner-standby")
        return p is not None and p.poll() is None

    def run(self):
        # The process whose end is the run's: the learner, or in evaluation envsim.
        main = "envsim0" if self.a.policy else "learner"
        self.start_all()
        # Poll rather than wait(): a signal handler must never have to wait on
        # a Popen that the interrupted main thread is waiting on (it holds its
        # lock: the launcher hung for good on Ctrl-C).
        while self.stop_signal is None:
            with self.lock:
                code = self.procs[main].poll()
            if code is not None and code != 0 and main == "learner" and self.standby_alive() \
                    and not self.a.supervise:
                time.sleep(0.1)  # the standby takes over
                continue
            if code == 0 or (code is not None and not self.a.supervise):
                break
            if self.a.supervise:
                self.supervise(main)
            if self.gave_up:  # the supervisor's, or a wedged actor's replacements
                name, cause = self.gave_up
                print(f"[launcher] error: {name} died ({cause}) past its restart budget "
                      f"({len(self.restarts.get(name, []))} restart(s) made); ending the run "
                      f"(what it wrote is kept in {self.run_dir})", flush=True)
                return 1
            time.sleep(0.1)
        if self.stop_signal is not None:
            print(f"[launcher] signal {self.stop_signal}: stopping every process", flush=True)
            return 128 + self.stop_signal
        code = self.procs[main].returncode
        # The learner told the envsims to shut down; give them a moment.
        # One that is still there is named in the report (lingering) with
        # the status stop_all leaves it: the run's code stays the learner's.
        deadline = time.time() + ENVSIM_STOP_WAIT_S
        for name, p in list(self.procs.items()):
            if name.startswith("envsim") and name != main:
                try:
                    p.wait(timeout=max(0.1, deadline - time.time()))
                except subprocess.TimeoutExpired:
                    self.lingering.append(name)
        return code

    def lingering_report(self):
        """Lines naming each envsim that had not stopped after the learner's
        end, with the exit status it ended with (after stop_all)."""
        return [f"[launcher] {name} had not stopped {ENVSIM_STOP_WAIT_S} s after the learner's "
                f"end: stopped, exit {self.procs[name].returncode}" for name in self.lingering]

    def envsim_flags(self):
        """Flags of every envsim, in training and in evaluation."""
        flags = []
        if self.a.action_timeout is not None:
            flags += ["--action-timeout", str(self.a.action_timeout)]
        if self.a.wedged_after_slots is not None:
            flags += ["--wedged-after-slots", str(self.a.wedged_after_slots)]
        if self.a.kill_actor:  # this launcher starts a killed actor again when envsim asks
            flags += ["--restart-killed-next-iteration"]
        return flags

    def start_all(self):
        a = self.a
        dds, sim = self.common()
        scenario = ["--scenario", a.scenario]
        be = tp.binary(a.bin_dir, "envsim_node")
        if a.policy:
            print(f"[launcher] evaluating {a.policy} ({a.method}) on {a.scenario}: {a.episodes} "
                  f"episodes, {'sampled' if a.sample else 'greedy'}, {a.phase} phase, 1 envsim x "
                  f"{a.envs} envs, {a.agents} actors, no learner, DDS domain {self.domain} -> "
                  f"{self.run_dir}", flush=True)
            extra = sum((["--fault", f] for f in a.kill_actor), []) + self.envsim_flags()
            envsim = self.start("envsim0", [be, "--id", "0", "--envs", str(a.envs), "--seed",
                                            str(a.seed), "--evaluate", str(a.episodes),
                                            "--run-dir", self.run_dir, "--method", a.method,
                                            "--phase", a.phase] + (["--sample"] if a.sample else [])
                                + scenario + sim + extra + dds, self.on_evaluation_line)
            for k in range(0, a.agents, a.actors_per_process):
                self.start_actor(k)
            self.start_monitor()
            return envsim
        print(f"[launcher] {a.method} on {a.scenario}: {a.episodes} episodes, {a.envsims} envsim(s) "
              f"x {a.envs} envs, {a.agents} actors, DDS domain {self.domain} -> {self.run_dir}",
              flush=True)
        learner = self.start_learner()
        if a.standby_learner:
            self.start_learner(standby=True)
        for i in range(a.envsims):
            extra = self.envsim_flags()
            for f in a.kill_actor:
                extra += ["--fault", f]
            if a.round_trip_log:
                extra += ["--round-trip-log",
                           os.path.join(self.logs, f"envsim{i}_round_trip_us.txt")]
            self.start(f"envsim{i}", [be, "--id", str(i), "--envs", str(a.envs), "--seed",
                                      str(a.seed)] + scenario + sim + extra + dds,
                       self.on_envsim_line)
        for k in range(0, a.agents, a.actors_per_process):
            self.start_actor(k)
        self.start_monitor()
        return learner

    def stop_all(self, grace=10.0):
        """SIGTERM to every process, SIGKILL after `grace` s, then the shared-
        memory segments left by killed processes are removed; returns the
        names of those that had to be killed."""
        forced = self.stop_processes(grace)
        clean_shared_memory(self.domain)
        return forced

    def stop_processes(self, grace=10.0):
        """stop_all without the shared-memory cleanup (the fault soak checks
        what is left before it)."""
        forced = []
        with self.lock:  # no process starts after this (see start)
            self.stopping = True
            procs = dict(self.procs)
        # A standby first and alone (it would take over from a learner that
        # stops), then the learner (it checkpoints), then everyone else.
        standby = procs.pop("learner-standby", None)
        if standby is not None and standby.poll() is None:
            standby.send_signal(signal.SIGTERM)
            try:
                standby.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                print("[launcher] learner-standby ignored SIGTERM: SIGKILL", flush=True)
                forced.append("learner-standby")
                standby.kill()
                standby.wait()
        order = sorted(procs.items(), key=lambda kv: kv[0] != "learner")
        for _, p in order:
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        deadline = time.time() + grace
        for name, p in order:
            try:
                p.wait(timeout=max(0.1, deadline - time.time()))
            except subprocess.TimeoutExpired:
                print(f"[launcher] {name} ignored SIGTERM: SIGKILL", flush=True)
                forced.append(name)
                p.kill()
                p.wait()
        return forced


def shared_memory_files():
    """Fast DDS's shared-memory segments, ports and their locks here, and the
    participant ids our processes claimed (common/dds/dds.cc)."""
    return set(glob.glob("/dev/shm/fastrtps_*") + glob.glob("/dev/shm/sem.fastrtps_*")
               + glob.glob("/dev/shm/tag-participant-d*"))


def clean_shared_memory(domain=None):
    """Removes the segments no live process holds (those of killed ones) with
    `fastdds shm clean`.  That leaves the port files of a SIGKILLed
    participant (seen in the fault soak: 9 after 12 kills), so with `domain`,
    once no process of it is left, its ports go too: a domain's ports are
    7400 + 250 * domain + [0, 250), as for UDP."""
    subprocess.run(["fastdds", "shm", "clean"], stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    if domain is None or domain_processes(domain):
        return
    first = 7400 + 250 * domain
    for path in shared_memory_files():
        m = re.search(r"fastrtps_port(\d+)", path)
        if (m and first <= int(m.group(1)) < first + 250) or \
                re.fullmatch(rf"/dev/shm/tag-participant-d{domain}-\d+", path):
            try:
                os.remove(path)
            except FileNotFoundError:
                pass


