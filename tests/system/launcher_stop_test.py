#!/usr/bin/python3
"""deploy/run_local.py stops cleanly on SIGINT and on SIGTERM mid-run, and the
same command then resumes: the README's "clean stop on Ctrl-C".

    launcher_stop_test.py BUILD_DIR SOURCE_DIR

Each stop must end the launcher within 15 s with exit code 128 + signal,
leave no process of its DDS domain (checked before this test removes any),
and leave a newest checkpoint that the resumed learner loads ("resumed at
episode N"), with every episode 0..N-1 in metrics.csv once.  The launcher's
own rules, on a Launcher object: nothing starts once it is stopping (a
restart due as a run ends), and --progress-every thins the learner's lines.
A command the learner sends before an envsim has joined reaches it: the
launcher run again on a finished run folder, its envsim started only once
the resumed learner has sent its SHUTDOWN, ends with every process's exit 0
(before the fix the learner left at once, its latched SHUTDOWN with it, and
envsim waited for good: the launcher then named it as not stopped).
"""
import contextlib
import csv
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

BUILD, SOURCE = (os.path.abspath(a) for a in sys.argv[1:3])
LAUNCHER = os.path.join(SOURCE, "deploy", "run_local.py")
sys.path.insert(0, os.path.join(SOURCE, "deploy"))
from tagtools.launcher import Launcher, domain_processes, parse_args  # noqa: E402


class LauncherStopTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="tag_launcher_stop_")
        self.run_dir = os.path.join(self.tmp, "run")
        self.domain = os.getpid() % 150 + 60

    def tearDown(self):
        for pid in domain_processes(self.domain):  # only after the checks
            os.kill(pid, signal.SIGKILL)
        shutil.rmtree(self.tmp, ignore_errors=True)

    def launch(self):
        log = open(os.path.join(self.tmp, "launcher.log"), "a")
        return subprocess.Popen(
            [sys.executable, LAUNCHER, "--bin-dir", BUILD, "--episodes", "4000", "--envs", "2",
             "--set", "episode.slots=20", "--checkpoint-every", "1", "--run-dir", self.run_dir,
             "--domain", str(self.domain)],
            stdout=log, stderr=subprocess.STDOUT)

    def wait_for_progress(self, updates):
        """Waits until train.csv holds `updates` more rows than it did."""
        path = os.path.join(self.run_dir, "train.csv")
        start = self.rows(path)
        deadline = time.time() + 120
        while time.time() < deadline:
            if self.rows(path) >= start + updates:
                return
            time.sleep(0.2)
        self.fail(f"no progress in train.csv: {self.log()}")

    @staticmethod
    def rows(path):
        try:
            with open(path) as f:
                return max(0, sum(1 for _ in f) - 1)
        except OSError:
            return 0

    def log(self):
        with open(os.path.join(self.tmp, "launcher.log")) as f:
            return f.read()

    def stop_with(self, sig):
        proc = self.launch()
        self.wait_for_progress(3)
        proc.send_signal(sig)
        try:
            code = proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
            self.fail(f"the launcher did not stop within 15 s of signal {sig}: {self.log()}")
        self.assertEqual(code, 128 + sig, self.log())
        self.assertEqual(domain_processes(self.domain), [], "processes left behind")
        # Every child stopped on SIGTERM by itself: none had to be SIGKILLed
        # after the grace period (the control: the stop itself was logged).
        self.assertIn(f"[launcher] signal {sig}: stopping every process", self.log())
        self.assertNotIn("ignored SIGTERM", self.log())

    def test_sigint_then_sigterm_stop_cleanly_and_the_run_resumes(self):
        self.stop_with(signal.SIGINT)
        first = self.rows(os.path.join(self.run_dir, "metrics.csv"))
        self.stop_with(signal.SIGTERM)  # the same command resumed, then stopped again
        # It resumed, and from where the first stop's final checkpoint left it.
        with open(os.path.join(self.run_dir, "logs", "learner.summary.json")) as f:
            summary = json.load(f)
        self.assertEqual(summary["resumed_at_episode"], first)
        self.assertGreater(summary["episodes_done"], first)
        with open(os.path.join(self.run_dir, "metrics.csv")) as f:
            episodes = [int(r["episode"]) for r in csv.DictReader(f)]
        self.assertGreater(len(episodes), 0)
        self.assertEqual(episodes, list(range(len(episodes))))


class LateEnvsim(Launcher):
    """A launcher whose envsims start only after the learner's "resumed"
    line and a second more: the SHUTDOWN of a finished run was sent by then."""

    def __init__(self, args):
        super().__init__(args)
        self.resumed = False

    def on_learner_line(self, line):
        if "learner: resumed at episode" in line:
            self.resumed = True
        return super().on_learner_line(line)

    def start(self, name, cmd, on_line=None):
        if name.startswith("envsim"):
            deadline = time.time() + 60
            while not self.resumed and time.time() < deadline:
                time.sleep(0.05)
            time.sleep(1.0)
        return super().start(name, cmd, on_line)


class LateJoinerTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="tag_late_joiner_")
        self.domain = os.getpid() % 150 + 60

    def tearDown(self):
        for pid in domain_processes(self.domain):  # only after the checks
            os.kill(pid, signal.SIGKILL)
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_a_shutdown_sent_before_envsim_joined_reaches_it(self):
        flags = ["--bin-dir", BUILD, "--episodes", "4", "--envs", "2", "--set", "episode.slots=20",
                 "--run-dir", os.path.join(self.tmp, "run"), "--domain", str(self.domain)]
        first = subprocess.run([sys.executable, LAUNCHER] + flags, capture_output=True, text=True,
                               timeout=180)
        self.assertEqual(first.returncode, 0, first.stdout + first.stderr)
        launcher = LateEnvsim(parse_args(flags))
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            try:
                code = launcher.run()
            finally:
                launcher.stop_all()
        self.assertTrue(launcher.resumed, out.getvalue())  # the control: it did resume, at the end
        self.assertEqual(code, 0, out.getvalue())
        self.assertEqual(launcher.lingering, [], out.getvalue())
        self.assertEqual(launcher.procs["envsim0"].returncode, 0, out.getvalue())
        with open(os.path.join(launcher.logs, "envsim0.log")) as f:
            self.assertIn("envsim 0: shutdown by the learner", f.read())


class LauncherRulesTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="tag_launcher_rules_")
        self.addCleanup(shutil.rmtree, self.tmp, True)

    def launcher(self, *flags):
        return Launcher(parse_args(["--run-dir", os.path.join(self.tmp, "run"),
                                    "--domain", str(os.getpid() % 150 + 60)] + list(flags)))

    def test_nothing_starts_once_the_launcher_is_stopping(self):
        launcher = self.launcher()
        # "--summary" given: the launcher adds none (sleep would refuse it).
        sleeper = ["bash", "-c", "exec sleep 30", "--summary", "unused"]
        before = launcher.start("before", sleeper)
        self.addCleanup(before.kill)
        self.assertIsNone(before.poll())  # the control: a start before the stop runs
        self.assertEqual(launcher.stop_processes(), [])
        self.assertEqual(before.returncode, -signal.SIGTERM)
        # A restart due now (a supervisor's timer, envsim's restart of a
        # killed actor) starts nothing that would outlive the run.
        self.assertIsNone(launcher.start("after", sleeper))
        self.assertEqual(sorted(launcher.procs), ["before"])
        self.assertFalse(os.path.exists(os.path.join(launcher.logs, "after.log")))

    def learner_lines(self, launcher, total):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            for done in range(2, total + 1, 2):  # an iteration of 2 episodes a line
                launcher.on_learner_line(f"episode {done:6d}/{total}  reward 1.00  coverage 0.100\n")
            launcher.on_learner_line("learner: done; dropped 0 malformed rollout steps\n")
            launcher.on_learner_line("envsim0 says nothing of interest\n")
        return out.getvalue().splitlines()

    def test_progress_every_prints_the_first_line_of_each_span_and_the_last(self):
        lines = self.learner_lines(self.launcher("--progress-every", "100"), 250)
        # Spans of 100 episodes: 2 opens [0, 100), 100 [100, 200), 200 [200, 300);
        # 250 is the last.
        self.assertEqual([line.split()[1] for line in lines[:-1]],
                         ["2/250", "100/250", "200/250", "250/250"])
        self.assertEqual(lines[-1], "learner: done; dropped 0 malformed rollout steps")
        # The default: every progress line.
        self.assertEqual(len(self.learner_lines(self.launcher(), 250)), 125 + 1)

    def test_a_negative_progress_every_is_refused_by_name(self):
        err = io.StringIO()
        with contextlib.redirect_stderr(err), self.assertRaises(SystemExit) as stop:
            parse_args(["--progress-every", "-1"])
        self.assertEqual(stop.exception.code, 2)
        self.assertIn("--progress-every -1: a number of episodes, 0 or more", err.getvalue())


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
