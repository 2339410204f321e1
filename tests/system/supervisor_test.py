#!/usr/bin/python3
"""The launcher's supervisor: a process of the service that dies is started
again and the run completes unattended, the same numbers as a run with no
death; past its restart budget the run ends with an error naming it.

    supervisor_test.py BUILD_DIR SOURCE_DIR

- The learner SIGKILLed after its third update: the supervisor restarts it
  (one line naming the cause), it resumes from its checkpoint (its
  summary.json: resumed at episode 24, 48 done), restarts.json counts it,
  and the finished synchronous run equals `tag_learn train` of the same
  settings byte for byte (metrics.csv and train.csv but timings, policy.tagw).
- The envsim SIGKILLed mid-run: the same, the envsim restarted.
- With --restart-budget 0 a SIGKILLed envsim ends the run: exit status 1,
  a line naming envsim0 and its signal, and the episodes written before the
  kill are still in metrics.csv.
- A process frozen (SIGSTOP, SIGCONT 1.5 s later) past its participant's
  lease (1 s) has been dropped by the others, a drop Fast DDS does not mend:
  it finds that out itself, exits with status 3, and is restarted; an envsim
  or learner so frozen gives the run without a death, an actor is a UAV
  failed and back.  The control: frozen 0.3 s, nobody is restarted.
The victims are found among the launcher's own children by their command
line (the test's DDS domain) and killed by PID.
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import unittest
import shutil

BUILD, SOURCE = (os.path.abspath(a) for a in sys.argv[1:3])
sys.path.insert(0, os.path.join(SOURCE, "deploy"))
from tagtools.launcher import domain_processes  # noqa: E402
from tagtools.runs import episodes_recorded  # noqa: E402

LAUNCHER = os.path.join(SOURCE, "deploy", "run_local.py")
COMPARE = os.path.join(SOURCE, "deploy", "study", "compare_runs.py")
SETTINGS = ["--episodes", "48", "--envs", "8", "--seed", "3", "--set", "episode.slots=40",
            "--checkpoint-every", "1"]


def newest_checkpoint(run):
    """The episode of the run's newest checkpoint (ckpt-<episode>.pt), -1 if none."""
    ckpts = [int(m.group(1)) for m in (re.fullmatch(r"ckpt-(\d+)\.pt", c) for c in
             os.listdir(os.path.join(run, "checkpoints"))) if m]
    return max(ckpts, default=-1)


def cmdline(pid):
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as f:
            return f.read().split(b"\0")
    except OSError:
        return []


class SupervisorTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="tag_supervisor_")
        cls.twin = os.path.join(cls.tmp, "twin")
        subprocess.run([os.path.join(BUILD, "services", "learner", "tag_learn"), "train",
                        "--run-dir", cls.twin, "--quiet"] + SETTINGS, check=True,
                       capture_output=True)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def run_and_kill(self, name, binary, *extra, envsim_id=None, after_episodes=16,
                     on_kill=None, freeze_s=None, freezes=1, agent=None):
        """Starts the launcher, SIGKILLs its `binary` process (with
        `envsim_id`: the envsim of that --id, with `agent` the actor of that
        --agent; never a standby learner; with
        `freeze_s`: SIGSTOP, then SIGCONT that many seconds later, `freezes`
        times 0.1 s apart) once
        `after_episodes` episodes are recorded, calls on_kill(run folder)
        right after the kill, and returns (exit status, output, run folder)."""
        run = os.path.join(self.tmp, name)
        domain = os.getpid() % 150 + 60
        launcher = subprocess.Popen([sys.executable, LAUNCHER, "--bin-dir", BUILD, "--run-dir", run,
                                     "--domain", str(domain), "--restart-backoff", "0.5"]
                                    + SETTINGS + list(extra),
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        try:
            until = time.time() + 120
            while episodes_recorded(run) < after_episodes and time.time() < until and \
                    launcher.poll() is None:
                time.sleep(0.05)
            self.assertGreaterEqual(episodes_recorded(run), after_episodes, "the run never got going")
            victims = [p for p in domain_processes(domain)
                       if os.path.basename(cmdline(p)[0]) == binary.encode()
                       and b"--standby" not in cmdline(p)]
            for flag, value in (("--id", envsim_id), ("--agent", agent)):
                if value is not None:
                    victims = [p for p in victims if cmdline(p)[cmdline(p).index(flag.encode()) + 1]
                               == str(value).encode()]
            self.assertEqual(len(victims), 1, victims)
            if freeze_s is None:
                os.kill(victims[0], signal.SIGKILL)
            else:
                for i in range(freezes):
                    time.sleep(0.1 if i else 0)
                    os.kill(victims[0], signal.SIGSTOP)
                    time.sleep(freeze_s)
                    os.kill(victims[0], signal.SIGCONT)
            if on_kill:
                on_kill(run)
            out, _ = launcher.communicate(timeout=240)
        finally:
            if launcher.poll() is None:  # a failed check: the launcher stops what it started
                launcher.terminate()
                try:
                    launcher.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    launcher.kill()
                    launcher.wait()
            for pid in domain_processes(domain):  # and what it could not, by PID
                os.kill(pid, signal.SIGKILL)
        return launcher.returncode, out, run

    def expect_the_twin(self, run):
        res = subprocess.run([sys.executable, COMPARE, run, self.twin], capture_output=True,
                             text=True)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)

    def test_a_killed_learner_is_restarted_and_the_run_equals_one_without_a_death(self):
        # Killed once 16 episodes are recorded: after update 2's rollout,
        # before or after its checkpoint (the update takes longer on a busy
        # machine); the restart resumes at the newest checkpoint the kill left.
        seen = {}

        def on_kill(run):
            seen["newest"] = newest_checkpoint(run)

        code, out, run = self.run_and_kill("learner-killed", "learner", on_kill=on_kill)
        self.assertEqual(code, 0, out)
        self.assertIn("[launcher] learner died (signal SIGKILL); restart 1 of 5 in 0.5 s", out)
        self.assertIn("0 actor kill(s), 1 restart(s)", out)
        with open(os.path.join(run, "restarts.json")) as f:
            self.assertEqual([r["cause"] for r in json.load(f)["learner"]], ["signal SIGKILL"])
        with open(os.path.join(run, "logs", "learner.summary.json")) as f:
            summary = json.load(f)
        self.assertEqual(summary["episodes_done"], 48)
        self.assertIn(seen["newest"], (8, 16))  # update 1's checkpoint precedes episodes 9-16
        self.assertEqual(summary["resumed_at_episode"], seen["newest"])  # not from scratch
        self.expect_the_twin(run)

    def test_a_killed_learner_is_taken_over_by_the_standby_and_the_run_equals_one_without_a_death(self):
        # Checkpoints every 3 updates (24 episodes), the kill after update 4:
        # the standby resumes at the checkpoint of update 3 while the actors
        # run version 4 or 5 - they must take its older weights (a new
        # learner instance), or the run is not the uninterrupted one.
        seen = {}

        def on_kill(run):
            t_kill = time.time()
            seen["newest"] = newest_checkpoint(run)  # nothing writes them now
            log = os.path.join(run, "logs", "learner-standby.log")
            until = t_kill + 60
            while time.time() < until:
                with open(log) as f:
                    if "standby took over" in f.read():
                        break
                time.sleep(0.02)
            seen["takeover_s"] = time.time() - t_kill

        code, out, run = self.run_and_kill("standby", "learner", "--standby-learner",
                                           "--checkpoint-every", "3", after_episodes=32,
                                           on_kill=on_kill)
        self.assertEqual(code, 0, out)
        self.assertIn("[launcher] the standby learner took over (signal SIGKILL)", out)
        self.assertNotIn("[launcher] learner died", out)  # not restarted: taken over
        self.assertIn("0 actor kill(s), 1 restart(s), 1 standby takeover(s)", out)
        with open(os.path.join(run, "restarts.json")) as f:
            self.assertEqual([r["cause"] for r in json.load(f)["learner"]],
                             ["signal SIGKILL; the standby took over"])
        with open(os.path.join(run, "logs", "learner-standby-2.summary.json")) as f:
            summary = json.load(f)  # the standby started second, strength 2
        self.assertEqual(summary["took_over"], True)
        self.assertEqual(summary["episodes_done"], 48)
        self.assertEqual(seen["newest"], 24)  # the kill came after update 4, before update 6
        self.assertEqual(summary["resumed_at_episode"], seen["newest"])
        print(f"kill -> the standby's first weights: {seen['takeover_s']:.2f} s")
        self.expect_the_twin(run)

    def test_a_killed_envsim_is_restarted_and_the_run_equals_one_without_a_death(self):
        code, out, run = self.run_and_kill("envsim-killed", "envsim_node")
        self.assertEqual(code, 0, out)
        self.assertIn("[launcher] envsim0 died (signal SIGKILL); restart 1 of 5", out)
        self.expect_the_twin(run)

    def test_one_of_two_envsims_killed_loses_nothing_of_the_other(self):
        # Two envsims of 4 environments each are the in-process run's 8, byte
        # for byte; envsim 1 SIGKILLed mid-run is restarted, envsim 0's
        # environments go on, and the run is still the in-process one.
        code, out, run = self.run_and_kill("two-envsims", "envsim_node", "--envs", "4",
                                           "--envsims", "2", envsim_id=1)
        self.assertEqual(code, 0, out)
        self.assertIn("[launcher] envsim1 died (signal SIGKILL); restart 1 of 5", out)
        self.assertNotIn("envsim0 died", out)
        self.expect_the_twin(run)

    def assert_restarted_frozen(self, out, run, name, log):
        self.assertIn(f"[launcher] {name} died (exit status 3); restart 1 of 5", out)
        with open(os.path.join(run, "restarts.json")) as f:
            restarts = json.load(f)
        self.assertEqual({n: [r["cause"] for r in rs] for n, rs in restarts.items()},
                         {name: ["exit status 3"]})
        with open(os.path.join(run, "logs", log)) as f:
            self.assertRegex(f.read(), r"this process was frozen for 1[5-9]\d\d ms, longer than "
                                       r"the 900 ms the other participants wait")

    def test_a_frozen_envsim_restarts_itself_and_the_run_equals_one_without_a_death(self):
        code, out, run = self.run_and_kill("envsim-frozen", "envsim_node", freeze_s=1.5)
        self.assertEqual(code, 0, out)
        self.assert_restarted_frozen(out, run, "envsim0", "envsim0.log")
        self.expect_the_twin(run)

    def test_a_frozen_learner_restarts_itself_resumes_and_the_run_equals_one_without_a_death(self):
        code, out, run = self.run_and_kill("learner-frozen", "learner", freeze_s=1.5)
        self.assertEqual(code, 0, out)
        self.assert_restarted_frozen(out, run, "learner", "learner.log")
        with open(os.path.join(run, "logs", "learner.summary.json")) as f:
            summary = json.load(f)
        self.assertEqual(summary["episodes_done"], 48)
        self.assertGreaterEqual(summary["resumed_at_episode"], 16)
        self.expect_the_twin(run)

    def test_a_frozen_actor_restarts_itself_and_its_uav_comes_back(self):
        # Long enough for the restarted actor to serve again (6 ms an episode here).
        code, out, run = self.run_and_kill("actor-frozen", "actor", "--episodes", "1200",
                                           freeze_s=1.5, agent=2)
        self.assertEqual(code, 0, out)
        self.assert_restarted_frozen(out, run, "actor2", "actor2.log")
        with open(os.path.join(run, "logs", "envsim0.log")) as f:
            log = f.read()
        lost, back = log.find("actor 2 lost liveliness"), log.find("actor 2 is back")
        self.assertTrue(0 <= lost < back, log)  # failed, then served again

    def test_a_process_frozen_shorter_than_the_lease_is_not_restarted(self):
        # Each stop outlasts the 0.25 s the deadline of a slot's answers was
        # once: envsim must not take the answers waiting in the transport for missed.
        code, out, run = self.run_and_kill("envsim-paused", "envsim_node", freeze_s=0.3,
                                           freezes=3, after_episodes=8)
        self.assertEqual(code, 0, out)
        self.assertIn("0 actor kill(s), 0 restart(s)", out)  # positive control: the line is there
        self.assertNotIn("died", out)
        self.assertFalse(os.path.exists(os.path.join(run, "restarts.json")))
        self.expect_the_twin(run)

    def test_past_its_budget_a_dying_process_ends_the_run_naming_it(self):
        code, out, run = self.run_and_kill("no-budget", "envsim_node", "--restart-budget", "0")
        self.assertEqual(code, 1, out)
        self.assertIn("[launcher] error: envsim0 died (signal SIGKILL) past its restart budget", out)
        self.assertGreaterEqual(episodes_recorded(run), 16)  # nothing written is lost


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
