#!/usr/bin/python3
"""A trained policy flown over DDS without the learner (deploy/run_local.py
--policy): envsim and 4 actor processes that load the weights from a file.

    evaluation_test.py BUILD_DIR SOURCE_DIR

- Without failures, the service's greedy evaluation writes the same metrics
  and per-slot trace as the in-process `envsim run --policy` with the same
  seed (rows sorted: the service steps its environments in lockstep); so
  does a sampled one (--sample on both: one choice rule,
  common/action_choice.h), whose trace differs from the greedy one.
- With --kill-actor 1:2:20, the actor process of UAV 1 dies at episode 2,
  slot 20: from that slot on UAV 1 is down in that iteration's episodes (2
  and 3, one actor serves both), and up in episodes 0 and 1.
- An actor given a corrupted policy file exits 1, naming the file and why.
"""
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

BUILD, SOURCE = (os.path.abspath(a) for a in sys.argv[1:3])
LAUNCHER = os.path.join(SOURCE, "deploy", "run_local.py")
SIM = ["--set", "episode.slots=40"]


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


class EvaluationTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="tag_evaluation_")
        cls.policy = os.path.join(cls.tmp, "train", "policy.tagw")
        subprocess.run([os.path.join(BUILD, "services", "learner", "tag_learn"), "train",
                        "--episodes", "8", "--envs", "4", "--run-dir", os.path.join(cls.tmp, "train"),
                        "--quiet"] + SIM, check=True, capture_output=True)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp, ignore_errors=True)

    def evaluate(self, name, *extra):
        run = os.path.join(self.tmp, name)
        res = subprocess.run([sys.executable, LAUNCHER, "--bin-dir", BUILD, "--policy", self.policy,
                              "--episodes", "4", "--envs", "2", "--seed", "5", "--run-dir", run,
                              "--domain", str(os.getpid() % 150 + 60)] + SIM + list(extra),
                             capture_output=True, text=True, timeout=300)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        return run

    def expect_the_service_equals_envsim_run(self, name, *choice):
        """The service's evaluation and `envsim run --policy` with the same
        seed and choice: the same metrics.csv and trace.csv; returns the trace."""
        service = self.evaluate(name, "--set", "failure.mode=none", *choice)
        local = os.path.join(self.tmp, name + "-local")
        subprocess.run([os.path.join(BUILD, "services", "envsim", "envsim"), "run", "--policy",
                        self.policy, "--method", "tag-mappo", "--episodes", "4", "--seed", "5",
                        "--phase", "standard", "--run-dir", local, "--quiet", "--set",
                        "failure.mode=none"] + SIM + list(choice), check=True, capture_output=True)
        timings = {"wall_time_s", "policy_version"}
        strip = lambda r: {k: v for k, v in r.items() if k not in timings}  # noqa: E731
        served, alone = rows(os.path.join(service, "metrics.csv")), rows(os.path.join(local, "metrics.csv"))
        self.assertEqual(len(served), 4)
        self.assertEqual([strip(r) for r in served], [strip(r) for r in alone])
        # The weights that acted: the file's (2 updates of 4 episodes).
        self.assertEqual({r["policy_version"] for r in served}, {"2"})
        key = lambda r: (int(r["episode"]), int(r["slot"]))  # noqa: E731
        served_trace = sorted(rows(os.path.join(service, "trace.csv")), key=key)
        self.assertEqual(len(served_trace), 4 * 40)
        self.assertEqual(served_trace, sorted(rows(os.path.join(local, "trace.csv")), key=key))
        return served_trace

    def test_greedy_evaluation_over_the_service_equals_the_in_process_one(self):
        self.expect_the_service_equals_envsim_run("greedy")

    def test_sampled_evaluation_over_the_service_equals_the_in_process_one(self):
        sampled = self.expect_the_service_equals_envsim_run("sampled", "--sample")
        # The control: sampling chose other actions than the argmax somewhere.
        greedy = self.expect_the_service_equals_envsim_run("greedy-control")
        moved = lambda t: [(r["uav0_x"], r["uav0_y"]) for r in t]  # noqa: E731
        self.assertNotEqual(moved(sampled), moved(greedy))

    def test_a_killed_actor_is_a_real_failure_in_its_episodes(self):
        run = self.evaluate("killed", "--set", "failure.mode=none", "--kill-actor", "1:2:20")
        alive = {(int(r["episode"]), int(r["slot"])): (int(r["alive_uavs"]), r["uav1_alive"])
                 for r in rows(os.path.join(run, "trace.csv"))}
        for episode in (2, 3):
            self.assertEqual(alive[(episode, 19)], (4, "1"), episode)
            self.assertEqual(alive[(episode, 20)], (3, "0"), episode)
            self.assertEqual(alive[(episode, 39)], (3, "0"), episode)
        for episode in (0, 1):
            self.assertEqual(alive[(episode, 39)], (4, "1"), episode)
        self.assertEqual([r["alive_uavs_end"] for r in rows(os.path.join(run, "metrics.csv"))],
                         ["4", "4", "3", "3"])

    def test_a_kill_inside_an_iteration_lands_there_and_one_past_the_run_is_refused(self):
        # Episode 3 is the second of the iteration holding episodes 2 and 3
        # (E = 2): the kill lands at its slot 20, in both of its episodes.
        run = os.path.join(self.tmp, "mid-iteration")
        res = subprocess.run([sys.executable, LAUNCHER, "--bin-dir", BUILD, "--policy", self.policy,
                              "--episodes", "4", "--envs", "2", "--seed", "5", "--run-dir", run,
                              "--domain", str(os.getpid() % 150 + 60), "--set", "failure.mode=none",
                              "--kill-actor", "1:3:20"] + SIM,
                             capture_output=True, text=True, timeout=300)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        self.assertIn("1 actor kill(s)", res.stdout)
        self.assertEqual([r["alive_uavs_end"] for r in rows(os.path.join(run, "metrics.csv"))],
                         ["4", "4", "3", "3"])
        alive = {(int(r["episode"]), int(r["slot"])): r["uav1_alive"]
                 for r in rows(os.path.join(run, "trace.csv"))}
        self.assertEqual([alive[(3, 19)], alive[(3, 20)], alive[(2, 20)]], ["1", "0", "0"])
        # envsim's summary.json: 2 iterations of 40 slots, the one fault
        # announced and seen as one lost liveliness, no action missed.
        with open(os.path.join(run, "logs", "envsim0.summary.json")) as f:
            summary = json.load(f)
        self.assertEqual((summary["slots"], summary["faults_announced"],
                          summary["liveliness_failures"], summary["missed_actions"]), (80, 1, 1, 0))
        # Every topic envsim reads (none dropped anything).
        self.assertEqual(set(summary["drops"]),
                         {"tag/v1/actor/action", "tag/v1/learner/control"}
                         | {f"tag/v1/actor/alive/{k}" for k in range(4)})
        # Episode 9 of a 4-episode run: refused at start, nothing made.
        refused = os.path.join(self.tmp, "refused")
        bad = subprocess.run([sys.executable, LAUNCHER, "--bin-dir", BUILD, "--policy", self.policy,
                              "--episodes", "4", "--run-dir", refused, "--kill-actor", "1:9:20"]
                             + SIM, capture_output=True, text=True, timeout=60)
        self.assertEqual(bad.returncode, 2)
        self.assertIn("--kill-actor '1:9:20': episode 9 is not one of the run's 4 episodes (0..3)",
                      bad.stderr)
        self.assertFalse(os.path.exists(refused))

    def test_an_actor_refuses_a_corrupted_policy_file_by_name(self):
        bad = os.path.join(self.tmp, "bad.tagw")
        with open(self.policy, "rb") as f:
            blob = bytearray(f.read())
        blob[100] ^= 0x40
        with open(bad, "wb") as f:
            f.write(blob)
        res = subprocess.run([os.path.join(BUILD, "services", "actor", "actor"), "--agent", "0",
                              "--policy", bad, "--profile",
                              os.path.join(SOURCE, "deploy", "qos", "local.xml"), "--domain",
                              str(os.getpid() % 150 + 60)], capture_output=True, text=True, timeout=60)
        self.assertEqual(res.returncode, 1, res.stdout + res.stderr)
        self.assertIn(f"policy file '{bad}': policy blob: checksum mismatch", res.stdout + res.stderr)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
