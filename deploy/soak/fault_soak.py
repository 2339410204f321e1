#!/usr/bin/python3
"""Fault-injection soak: the local deployment under repeated process deaths.

    deploy/soak/fault_soak.py [--kills 20] [--episodes 400] [--envs 4] [--seed 0]
                         [--run-dir DIR] [--set key=value]... [--signals kill,term,stop]
                         [--supervised]

At random moments spread over the run it sends SIGKILL or SIGTERM (or, with
--signals ...,stop, SIGSTOP and SIGCONT 0.5-3 s later) to a random process
(an actor, the envsim or the learner), then restarts it.  Kill i of n waits
its random gap (--min-gap..--max-gap s) and then until the run has recorded
i/(n+1) of its episodes, so a fast machine cannot finish the run before the
last kill (CI's did, with gaps alone: 6 of 8 kills); with --supervised the launcher's
supervisor restarts what died, and the soak only what SIGTERM stopped
cleanly (exit 0 is "done" to the supervisor).  The long soak of
docs/operations.md:

    deploy/soak/fault_soak.py --kills 100 --episodes 12000 --envs 2 --set episode.slots=100 \
        --min-gap 0.5 --max-gap 1.5 --signals kill,term,stop --supervised --seed 1 \
        [--profile deploy/qos/local_shm.xml]

(12000 episodes: the run must outlast the kills' gaps; at 3000 it now ends
before the last of them.)

For each kind of process and signal it reports the time to recover: from
the signal to the first moment the run has recorded more episodes than it
had then (p50 and max).  When the kills are done it lets the run finish and
checks that:
- the learner completed every episode;
- metrics.csv numbers the episodes 0..N-1, each once, never going back;
- no checkpoint was ever half-written (the learner sets an unreadable one
  aside as *.bad), and every checkpoint left loads: a learner resumes from
  each one alone ("resumed at episode N") in a copy of the run folder;
- every kill it was asked for happened before the run finished;
- at the end every process stopped on SIGTERM by itself (none had to be
  SIGKILLed), and no process of its DDS domain is left (read from /proc,
  before anything is cleaned up);
- with the shared-memory profile (--profile deploy/qos/local_shm.xml):
  segments were in use during the run, and once the killed processes'
  segments are cleaned none of the run's is left (a segment some process
  still held would be).
- the run never stalls: an episode finishes at least every --stall seconds;
- every process of the end exited 0 (but one that had died and was
  awaiting the supervisor's restart when the run ended), and a learner killed during the soak
  came back by resuming (its summary.json's resumed_at_episode > 0), not by
  starting over.
The default profile is the local deployment's (UDP on loopback): with
shared memory, SIGKILLs can leave a port that no writer reaches again (seen
in 2 of 8 soaks of 12 kills: three actors received nothing more, every slot
missed its deadline); the stall check reports it.
It prints what it did, one line a kill, then a summary line.
"""
import argparse
import glob
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import launcher as run_local  # noqa: E402
from tagtools import paths as tp  # noqa: E402
from tagtools.runs import episodes_recorded, read_rows, read_summary  # noqa: E402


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
    p.add_argument("--agents", type=int, default=4, help="UAVs, one actor process each")
    p.add_argument("--profile", default=tp.QOS_LOCAL,
                   help="Fast DDS profiles (default: the local deployment's, UDP on loopback; "
                        "deploy/qos/local_shm.xml adds shared memory)")
    p.add_argument("--progress-every", type=int, default=100, metavar="EPISODES",
                   help="the learner's progress line once every EPISODES episodes (default 100: "
                        "the kills' lines stay in sight; 0: every iteration's)")
    p.add_argument("--stall", type=float, default=60.0,
                   help="seconds without a finished episode that count as a stalled run")
    p.add_argument("--signals", default="kill,term",
                   help="comma-separated, of kill (SIGKILL), term (SIGTERM), stop (SIGSTOP, then "
                        "SIGCONT 0.5-3 s later); default kill,term")
    p.add_argument("--supervised", action="store_true",
                   help="the launcher's supervisor restarts what died (its back-off and a budget "
                        "of --kills restarts per process), not the soak")
    a = p.parse_args()
    names = {"kill": signal.SIGKILL, "term": signal.SIGTERM, "stop": signal.SIGSTOP}
    signals = [s.strip() for s in a.signals.split(",") if s.strip()]
    if not signals or any(s not in names for s in signals):
        p.error(f"--signals {a.signals!r}: a comma-separated list of kill, term, stop")
    if "stop" in signals and not a.supervised:
        # A process frozen past its DDS lease exits by itself (status 3) to be
        # started afresh: only the supervisor restarts what exits by itself.
        p.error("--signals with stop needs --supervised")
    argv = ["--episodes", str(a.episodes), "--envs", str(a.envs), "--seed", str(a.seed),
            "--checkpoint-every", "1", "--profile", a.profile, "--agents", str(a.agents),
            "--set", f"uav.count={a.agents}", "--progress-every", str(a.progress_every)] + sum(
                (["--set", s] for s in a.set), []) + (
            ["--restart-budget", str(a.kills)] if a.supervised else [])
    if a.run_dir:
        if os.path.exists(os.path.join(a.run_dir, "metrics.csv")):
            sys.exit(f"fault_soak: {a.run_dir} already holds a run; give a new --run-dir")
        argv += ["--run-dir", a.run_dir]
    launcher = run_local.Launcher(run_local.parse_args(argv))
    # Terminated itself (a test's timeout, Ctrl-C): unwind through the
    # finally below, which stops every process it started.
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda signum, _frame: sys.exit(128 + signum))
    shm_before = run_local.shared_memory_files()
    uses_shm = re.search(r"<type>\s*SHM\s*</type>", open(a.profile).read()) is not None
    rng = random.Random(a.seed)
    kinds = {"actor": 0, "envsim": 0, "learner": 0}
    launcher.start_all()
    shm_in_use = 0
    t_end = time.time() + a.timeout
    forced = []
    kills = []  # (kind, signal name, time, episodes recorded then)
    # What the learner's next start must resume from (the newest checkpoint
    # at its last death; -1: none yet); a list, as the watcher sets it too.
    learner_resumes_at = [None]
    learner_deaths_seen = []  # the learner processes whose death was noted
    failure = None  # what stopped the soak early (a stall, a timeout, a budget spent)
    progress = []  # (time, episodes recorded), sampled every 0.1 s
    stop_watch = threading.Event()

    def watch():
        while not stop_watch.is_set():
            progress.append((time.time(), episodes_recorded(launcher.run_dir)))
            # A death the soak did not cause: a learner frozen past its lease
            # checkpoints and exits 3 (a SIGKILL's is noted by the soak too).
            learner = launcher.procs["learner"]
            if learner.poll() not in (None, 0) and learner not in learner_deaths_seen:
                learner_deaths_seen.append(learner)
                learner_resumes_at[0] = newest_checkpoint(launcher.run_dir)
            if a.supervised:
                launcher.supervise("learner")
            stop_watch.wait(0.1)
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    try:
        for i in range(a.kills):
            time.sleep(rng.uniform(a.min_gap, a.max_gap))
            wait_for_learner(launcher, t_end, a.stall, a.supervised,
                             episodes=a.episodes * (i + 1) // (a.kills + 1))
            shm_in_use = max(shm_in_use, len(run_local.shared_memory_files() - shm_before))
            if learner_done(launcher, a.supervised) is not None:
                print(f"[soak] the run finished before kill {i + 1}", flush=True)
                break
            if launcher.gave_up:
                raise RuntimeError(f"the supervisor gave up on {launcher.gave_up}")
            # Only a running process (the supervisor may be between restarts).
            running = [n for n in ["learner", "envsim0"] + [launcher.actor_name(k) for k in range(a.agents)]
                       if launcher.procs[n].poll() is None and n not in launcher.pending]
            victim = rng.choice(running)
            sig = names[rng.choice(signals)]
            proc = launcher.procs[victim]
            kills.append((victim.rstrip("0123456789"), signal.Signals(sig).name, time.time(),
                          episodes_recorded(launcher.run_dir)))
            proc.send_signal(sig)
            kinds[victim.rstrip("0123456789")] += 1
            if sig == signal.SIGSTOP:
                pause = rng.uniform(0.5, 3.0)
                time.sleep(pause)
                proc.send_signal(signal.SIGCONT)
                print(f"[soak] kill {i + 1}: SIGSTOP {victim} (pid {proc.pid}), SIGCONT after "
                      f"{pause:.1f} s", flush=True)
                continue
            proc.wait(timeout=30)
            if victim == "learner":  # what its next start must resume from
                learner_resumes_at[0] = newest_checkpoint(launcher.run_dir)
            by_soak = not a.supervised or proc.returncode == 0
            print(f"[soak] kill {i + 1}: {signal.Signals(sig).name} {victim} (pid {proc.pid}, exit "
                  f"{proc.returncode}); restarted by {'the soak' if by_soak else 'the supervisor'}",
                  flush=True)
            if by_soak:
                time.sleep(0.3)
                launcher.restart(victim)
        code = wait_for_learner(launcher, t_end, a.stall, a.supervised)
    except Exception as e:  # a timeout or a wedged process: report and fail
        print(f"[soak] FAILED: {e!r}", flush=True)
        code, failure = 1, repr(e)
    finally:
        stop_watch.set()
        watcher.join()
        # Died and waiting for the supervisor's restart when the run ended:
        # its exit status is that death's, not a crash on the way out.
        awaiting_restart = set(launcher.pending)
        forced = launcher.stop_processes()
    # Before any cleanup: what the processes left.
    domain_left = run_local.domain_processes(launcher.domain)
    shm_left_by_kills = len(run_local.shared_memory_files() - shm_before)
    run_local.clean_shared_memory(launcher.domain)
    shm_after_clean = run_local.shared_memory_files() - shm_before

    problems = []
    # Every process's own exit status: the learner's end, envsim's shutdown,
    # the actors' SIGTERM: all 0 (a crash on the way out is a problem too).
    bad_exits = {name: p.returncode for name, p in launcher.procs.items()
                 if p.returncode != 0 and name not in awaiting_restart}
    if bad_exits:
        problems.append(f"processes that did not exit 0: {bad_exits}")
        for name in bad_exits:  # how each ended, from its own log
            with open(os.path.join(launcher.logs, f"{name}.log"), errors="replace") as f:
                for line in f.readlines()[-5:]:
                    print(f"[soak] {name}.log: {line.rstrip()}", flush=True)
    # A learner killed during the soak must have come back by resuming from
    # the newest checkpoint its death left, not by starting over (its last
    # start's summary.json says where it began; -1: a fresh start).
    if learner_resumes_at[0] is not None:
        try:
            resumed = read_summary(launcher.summary_path("learner"))["resumed_at_episode"]
        except (OSError, KeyError, ValueError):
            resumed = None
        if resumed != learner_resumes_at[0]:
            problems.append(f"the learner was killed {kinds['learner']} time(s); its last start "
                            f"resumed at episode {resumed}, not at the newest checkpoint "
                            f"({learner_resumes_at[0]})")
    if failure:
        problems.append(failure)
    elif code != 0:
        problems.append(f"learner exit {code}")
    total = sum(kinds.values())
    if total != a.kills:
        problems.append(f"only {total} of {a.kills} kills happened before the run finished")
    if forced:
        problems.append(f"ignored SIGTERM and were SIGKILLed: {forced}")
    if domain_left:
        problems.append(f"processes of DDS domain {launcher.domain} left: pids {domain_left}")
    rows = read_rows(os.path.join(launcher.run_dir, "metrics.csv"))
    episodes = [int(r["episode"]) for r in rows]
    if episodes != list(range(a.episodes)):
        problems.append(f"metrics.csv episodes are not 0..{a.episodes - 1} once each "
                        f"({len(episodes)} rows)")
    bad = glob.glob(os.path.join(launcher.run_dir, "checkpoints", "*.bad"))
    if bad:
        problems.append(f"{len(bad)} unreadable checkpoint(s)")
    loaded, unloadable = load_each_checkpoint(launcher)
    if unloadable:
        problems.append(f"checkpoints that no learner resumes from: {unloadable}")
    if not loaded:
        problems.append("no checkpoint left to load")
    if uses_shm and shm_in_use == 0:
        problems.append("the shared-memory profile was given but no segment was ever in use")
    if shm_after_clean:
        problems.append(f"{len(shm_after_clean)} shared-memory files still held after the cleanup")
    print(f"[soak] every checkpoint left loads: {', '.join(loaded)}; shared memory: up to "
          f"{shm_in_use} segment files in use, {shm_left_by_kills} left by killed processes, "
          f"{len(shm_after_clean)} after the cleanup", flush=True)
    for line in recovery_table(kills, progress):
        print(line, flush=True)
    print(f"[soak] {launcher.restart_count()} restart(s) by "
          f"the supervisor, {launcher.replacements} wedged actor(s) replaced"
          + (f"; awaiting a restart at the end: {', '.join(sorted(awaiting_restart))}"
             if awaiting_restart else ""), flush=True)
    print(f"[soak] {total} kills survived (actor {kinds['actor']}, envsim {kinds['envsim']}, "
          f"learner {kinds['learner']}); {len(rows)} episodes; "
          + ("OK" if not problems else "PROBLEMS: " + "; ".join(problems)), flush=True)
    # The reason again on the last line: a CI log cut to its head and tail keeps it.
    print(f"{0 if problems else 1} passed, {1 if problems else 0} failed"
          + (": " + "; ".join(problems) if problems else ""))
    return 1 if problems else 0


def recovery_table(kills, progress):
    """Per kind of process and signal: how many, and the seconds from the
    signal to the first sample with more episodes recorded than then (p50,
    max; "never" if the run did not get past that point)."""
    times = {}
    for kind, sig, t, done in kills:
        after = next((pt - t for pt, n in progress if pt >= t and n > done), None)
        times.setdefault((kind, sig), []).append(after)
    lines = ["[soak] time to recover (signal -> more episodes recorded than then):"]
    for (kind, sig), ts in sorted(times.items()):
        ok = sorted(x for x in ts if x is not None)
        never = len(ts) - len(ok)
        p50 = f"{ok[len(ok) // 2]:.1f}" if ok else "-"
        top = f"{ok[-1]:.1f}" if ok else "-"
        lines.append(f"[soak]   {kind} {sig}: {len(ts)}, p50 {p50} s, max {top} s"
                     + (f", {never} never" if never else ""))
    return lines


def newest_checkpoint(run_dir):
    """The episodes of the newest checkpoint in the run folder, -1 if none."""
    found = [int(m.group(1)) for m in (re.search(r"ckpt-(\d+)\.pt$", f) for f in
             glob.glob(os.path.join(run_dir, "checkpoints", "ckpt-*.pt"))) if m]
    return max(found, default=-1)


def learner_done(launcher, supervised):
    """The learner's exit code if the run is over, else None.  Supervised, a
    learner that died is not over: the supervisor starts it again (unless it
    gave up, which raises)."""
    code = launcher.procs["learner"].poll()
    if not supervised or code == 0:
        return code
    if launcher.gave_up:
        raise RuntimeError(f"the supervisor gave up on {launcher.gave_up}")
    return None


def wait_for_learner(launcher, t_end, stall_s, supervised=False, episodes=None):
    """The learner's exit code once it finishes; given `episodes`, None as
    soon as the run has recorded that many before it finished.  Raises if
    no episode was recorded for `stall_s` seconds or the soak's time is up."""
    last, last_change = episodes_recorded(launcher.run_dir), time.time()
    while True:
        code = learner_done(launcher, supervised)
        if code is not None or (episodes is not None and last >= episodes):
            return code
        now = time.time()
        done = episodes_recorded(launcher.run_dir)
        if done != last:
            last, last_change = done, now
        if now - last_change > stall_s:
            raise RuntimeError(f"stalled: no episode finished for {stall_s:.0f} s (at episode {done})")
        if now > t_end:
            raise RuntimeError(f"the soak's time ran out at episode {done}")
        time.sleep(0.1 if episodes is not None else 0.5)


def load_each_checkpoint(launcher):
    """Resumes a learner from each checkpoint of the run, alone in a copy of
    the run folder, with as many episodes as it holds: its summary.json must
    say it resumed at episode N, and it must stop at once (no envsim is
    needed; one that does not load is set aside, and the learner starts
    afresh and waits).  Returns the names that loaded and those that did not."""
    cmd = list(launcher.cmds["learner"][0])
    checkpoints = sorted(glob.glob(os.path.join(launcher.run_dir, "checkpoints", "ckpt-*.pt")))
    loaded, unloadable = [], []
    for ckpt in checkpoints:
        episodes = int(re.search(r"ckpt-(\d+)\.pt$", ckpt).group(1))
        work = tempfile.mkdtemp(prefix="tag_soak_ckpt_")
        try:
            os.makedirs(os.path.join(work, "checkpoints"))
            for f in ("config.yaml", "metrics.csv", "train.csv"):
                shutil.copy(os.path.join(launcher.run_dir, f), work)
            shutil.copy(ckpt, os.path.join(work, "checkpoints"))
            run = cmd[:]
            run[run.index("--run-dir") + 1] = work
            run[run.index("--episodes") + 1] = str(episodes)
            summary = os.path.join(work, "learner.summary.json")
            run[run.index("--summary") + 1] = summary
            run += ["--shutdown-wait", "0"]  # no envsim here to hear the run's end
            try:
                done = subprocess.run(run, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                      timeout=30)
                ok = done.returncode == 0 and read_summary(summary)["resumed_at_episode"] == episodes
            except (subprocess.TimeoutExpired, FileNotFoundError):  # it started afresh and waits
                ok = False
            (loaded if ok else unloadable).append(os.path.basename(ckpt))
        finally:
            shutil.rmtree(work, ignore_errors=True)
    return loaded, unloadable


if __name__ == "__main__":
    sys.exit(main())
