#!/usr/bin/python3
"""The study pipeline: deploy/experiments.py (skip, resume, conflicts,
distributed mode), deploy/plots.py and deploy/claims.py.

    experiments_test.py BUILD_DIR SOURCE_DIR

Every process this test starts it stops by its own PID.
"""
import csv
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest

BUILD, SOURCE = (os.path.abspath(a) for a in sys.argv[1:3])
PY = "/usr/bin/python3"
RUNNER = os.path.join(SOURCE, "deploy", "experiments.py")
PLOTS = os.path.join(SOURCE, "deploy", "plots.py")
CLAIMS = os.path.join(SOURCE, "deploy", "claims.py")

TINY = """name: tiny
methods: [{methods}]
scenarios: [urban]
seeds: [1]
episodes: {episodes}
envs: {envs}
checkpoint_every: 1
set: [episode.slots=40, failure.earliest_slot=10, failure.latest_slot=30,
      phase.merging_from_episode=8, phase.evacuation_from_episode=12]
qmix: [warmup_episodes=4, gradient_steps=5]
resilience: {{runs: 2, slots: 40, fail_slot: 20}}
"""


def write_plan(folder, methods, episodes=16, envs=4):
    path = os.path.join(folder, "plan.yaml")
    with open(path, "w") as f:
        f.write(TINY.format(methods=", ".join(methods), episodes=episodes, envs=envs))
    return path


def run_runner(plan, root, *extra, timeout=600):
    return subprocess.run([PY, RUNNER, "run", plan, "--runs-root", root, "--bin-dir", BUILD, *extra],
                          capture_output=True, text=True, timeout=timeout)


def metrics_rows(folder):
    with open(os.path.join(folder, "metrics.csv")) as f:
        return list(csv.DictReader(f))


class RunnerTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="tag_experiments_")

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_runs_skips_complete_runs_and_refuses_conflicting_settings(self):
        plan = write_plan(self.tmp, ["tag-mappo", "qmix", "kmeans"])
        root = os.path.join(self.tmp, "runs")
        first = run_runner(plan, root)
        self.assertEqual(first.returncode, 0, first.stdout + first.stderr)
        study = os.path.join(root, "tiny")
        for stage, methods in (("train", ["tag-mappo", "qmix", "kmeans"]),
                               ("resilience", ["tag-mappo", "qmix", "kmeans"])):
            for m in methods:
                folder = os.path.join(study, stage, f"{m}-urban-s1")
                self.assertTrue(os.path.exists(os.path.join(folder, "complete.json")), folder)
                rows = metrics_rows(folder)
                self.assertEqual(len(rows), 16 if stage == "train" else 2)
                self.assertEqual({r["method"] for r in rows}, {m})
        trace = os.path.join(study, "resilience", "qmix-urban-s1", "trace.csv")
        with open(trace) as f:
            rows = list(csv.DictReader(f))
        self.assertEqual([int(r["alive_uavs"]) for r in rows if r["slot"] in ("19", "20")], [4, 3] * 2)
        for name in ("training_reward", "training_coverage", "training_handoffs",
                     "training_energy_efficiency", "resilience_urban", "resilience_map_urban"):
            with open(os.path.join(study, "figures", name + ".png"), "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", name)
        self.assertTrue(os.path.exists(os.path.join(study, "claims.md")))

        mtimes = {p: os.path.getmtime(p) for p in self._metrics_files(study)}
        second = run_runner(plan, root)
        self.assertEqual(second.returncode, 0, second.stderr)
        self.assertEqual(second.stdout.count(": skipped"), 6, second.stdout)
        self.assertEqual(mtimes, {p: os.path.getmtime(p) for p in self._metrics_files(study)})

        # Other settings on the same folders: refused, nothing touched.
        changed = write_plan(self.tmp, ["tag-mappo", "qmix", "kmeans"], episodes=24)
        third = run_runner(changed, root)
        self.assertEqual(third.returncode, 2)
        self.assertIn("other settings", third.stderr)
        self.assertEqual(mtimes, {p: os.path.getmtime(p) for p in self._metrics_files(study)})

    def _metrics_files(self, study):
        out = []
        for stage in ("train", "resilience"):
            for d in os.listdir(os.path.join(study, stage)):
                out.append(os.path.join(study, stage, d, "metrics.csv"))
        return sorted(out)

    def test_a_killed_run_resumes_where_it_was_cut_off(self):
        plan = write_plan(self.tmp, ["tag-mappo"], episodes=400, envs=2)
        root = os.path.join(self.tmp, "runs")
        folder = os.path.join(root, "tiny", "train", "tag-mappo-urban-s1")
        runner = subprocess.Popen([PY, RUNNER, "run", plan, "--runs-root", root, "--bin-dir", BUILD,
                                   "--stage", "train"], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        deadline = time.time() + 120
        while time.time() < deadline:
            ckpts = os.path.join(folder, "checkpoints")
            if os.path.isdir(ckpts) and any(f.startswith("ckpt-") for f in os.listdir(ckpts)) \
                    and os.path.exists(os.path.join(folder, "metrics.csv")) \
                    and len(metrics_rows(folder)) >= 20:
                break
            time.sleep(0.05)
        # SIGKILL the trainer (the runner's child, by its PID) and the runner.
        children = self._children(runner.pid)
        self.assertEqual(len(children), 1)
        os.kill(children[0], signal.SIGKILL)
        os.kill(runner.pid, signal.SIGKILL)
        runner.wait()
        self._wait_gone(children[0])
        cut_rows = metrics_rows(folder)
        self.assertLess(len(cut_rows), 400)
        self.assertFalse(os.path.exists(os.path.join(folder, "complete.json")))

        status = subprocess.run([PY, RUNNER, "status", plan, "--runs-root", root, "--bin-dir", BUILD],
                                capture_output=True, text=True)
        self.assertIn("cut off", status.stdout)
        again = run_runner(plan, root, "--stage", "train")
        self.assertEqual(again.returncode, 0, again.stdout + again.stderr)
        self.assertIn("resumed and finished", again.stdout)
        rows = metrics_rows(folder)
        self.assertEqual([int(r["episode"]) for r in rows], list(range(400)))
        # Episodes before the last checkpoint were kept, not redone.
        with open(os.path.join(folder, "train.csv")) as f:
            updates = [int(r["update"]) for r in csv.DictReader(f)]
        self.assertEqual(updates[-1], 200)
        self.assertEqual(rows[0]["wall_time_s"], cut_rows[0]["wall_time_s"])

    @staticmethod
    def _children(pid):
        out = []
        for p in os.listdir("/proc"):
            if not p.isdigit():
                continue
            try:
                with open(f"/proc/{p}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(p))
        return out

    @staticmethod
    def _wait_gone(pid):
        for _ in range(200):
            try:
                with open(f"/proc/{pid}/stat") as f:
                    if f.read().rsplit(")", 1)[1].split()[0] == "Z":
                        return
            except OSError:
                return
            time.sleep(0.05)

    def test_distributed_mode_trains_through_the_dds_deployment(self):
        plan = write_plan(self.tmp, ["tag-mappo", "qmix"], episodes=8, envs=2)
        root = os.path.join(self.tmp, "runs")
        res = run_runner(plan, root, "--mode", "distributed", "--stage", "train")
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        for method in ("tag-mappo", "qmix"):
            folder = os.path.join(root, "tiny", "train", f"{method}-urban-s1")
            logs = os.listdir(os.path.join(folder, "logs"))
            for proc in ("learner.log", "envsim0.log", "actor0.log", "actor3.log"):
                self.assertIn(proc, logs, method)
            self.assertEqual(len(metrics_rows(folder)), 8, method)
            with open(os.path.join(folder, "logs", "actor0.log")) as f:
                actor = f.read()
            # QMIX's actors act epsilon-greedy on the Q-network; MAPPO's sample.
            self.assertEqual("epsilon-greedy" in actor, method == "qmix", actor)

    def test_bad_plans_get_clear_errors(self):
        cases = {"methods: [tag-mappo, dqn]": "dqn",
                 "episodes: -3": "episodes",
                 "colour: red": "unknown key",
                 "resilience: {fail_slot: 500}": "fail_slot",
                 "[1, 2": "not valid YAML"}
        base = "name: bad\nmethods: [kmeans]\nscenarios: [urban]\nseeds: [1]\nepisodes: 4\n"
        for text, expect in cases.items():
            path = os.path.join(self.tmp, "bad.yaml")
            with open(path, "w") as f:
                f.write(text if text.startswith("[") else base + text + "\n")
            res = run_runner(path, os.path.join(self.tmp, "runs"))
            self.assertEqual(res.returncode, 2, text)
            self.assertIn(expect, res.stderr, text)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "runs")))


def write_csv(path, header, rows):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)


METRICS = ["episode", "method", "scenario", "phase", "seed", "reward", "coverage", "jain",
           "handoffs", "energy_efficiency_bps_per_w", "sum_rate_bps", "min_rate_bps",
           "alive_uavs_end", "policy_version", "wall_time_s"]


class FixtureTest(unittest.TestCase):
    """plots.py and claims.py on a small fixture whose answers are known."""

    @classmethod
    def setUpClass(cls):
        cls.study = tempfile.mkdtemp(prefix="tag_fixture_")
        handoffs = {"tag-mappo": 50, "mlp-mappo": 100, "qmix": 80, "kmeans": 120}
        ee = {"tag-mappo": 5.0e6, "mlp-mappo": 4.0e6, "qmix": 4.5e6, "kmeans": 3.4e6}
        for method in handoffs:
            for seed in (1, 2):
                rows = []
                for ep in range(50):
                    phase = "standard" if ep < 16 else ("merging" if ep < 33 else "evacuation")
                    rows.append([ep, method, "urban", phase, seed, 100 + ep, 0.5 + ep / 200, 0.6,
                                 handoffs[method], ee[method], 1e8, 1e5, 4, ep, ep * 0.1])
                write_csv(os.path.join(cls.study, "train", f"{method}-urban-s{seed}", "metrics.csv"),
                          METRICS, rows)
        header = ["episode", "slot", "method", "scenario", "seed", "coverage", "jain", "handoffs",
                  "energy_efficiency_bps_per_w", "sum_rate_bps", "min_rate_bps", "alive_uavs",
                  "reward"] + [f"uav{k}_{c}" for k in range(4) for c in ("x", "y", "z", "alive")]
        for method in ("tag-mappo", "mlp-mappo", "kmeans"):
            rows, users = [], []
            for ep in range(2):
                for t in range(200):
                    failed = t >= 100
                    # Coverage 0.8, dips to 0.6 at the failure and is back by t = 110;
                    # Jain 0.6 before the failure, 0.7 after.
                    cov = 0.8 if t < 100 or t >= 110 else 0.6
                    jain = 0.6 if t < 100 else 0.7
                    uavs = []
                    for k in range(4):
                        uavs += [100 * k + t, 200 + t, 100, 0 if (failed and k == 2) else 1]
                    rows.append([ep, t, method, "urban", 1, cov, jain, 2, 1e6, 1e8, 1e5,
                                 3 if failed else 4, 1.0] + uavs)
                for t in (0, 99, 100, 199):
                    for u in range(10):
                        users.append([ep, t, u, 10 * u, 20 * u, u % 4])
            folder = os.path.join(cls.study, "resilience", f"{method}-urban-s1")
            write_csv(os.path.join(folder, "trace.csv"), header, rows)
            write_csv(os.path.join(folder, "users.csv"),
                      ["episode", "slot", "user", "x_m", "y_m", "serving_node"], users)

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.study, ignore_errors=True)

    def test_every_figure_is_written(self):
        out = os.path.join(self.study, "figs")
        res = subprocess.run([PY, PLOTS, self.study, "--out", out], capture_output=True, text=True)
        self.assertEqual(res.returncode, 0, res.stderr)
        expected = {"training_reward.png", "training_coverage.png", "training_handoffs.png",
                    "training_energy_efficiency.png", "resilience_urban.png",
                    "resilience_map_urban.png"}
        self.assertEqual(set(os.listdir(out)), expected)
        for name in expected:
            with open(os.path.join(out, name), "rb") as f:
                self.assertEqual(f.read(8), b"\x89PNG\r\n\x1a\n", name)
            self.assertGreater(os.path.getsize(os.path.join(out, name)), 10000, name)

    def test_claims_are_computed_from_the_csvs(self):
        out = os.path.join(self.study, "claims.md")
        res = subprocess.run([PY, CLAIMS, self.study, "--out", out], capture_output=True, text=True)
        self.assertEqual(res.returncode, 0, res.stderr)
        with open(out) as f:
            table = f.read()
        # 50 vs 100 handoffs: 50 % fewer; 5 vs 3.4 Mbit/J: 1.47x; Jain 0.6 -> 0.7;
        # coverage back to 100 % (0.8 / 0.8); the 5-slot mean reaches 90 % from slot 109.
        self.assertIn("TAG 50 ± 0 (n=2), MLP 100 ± 0 (n=2): 50 % fewer | agrees", table)
        self.assertIn("TAG 5.000 ± 0.000 (n=2), K-Means 3.400 ± 0.000 (n=2): 1.47x | agrees", table)
        self.assertIn("before 0.600 ± 0.000 (n=2), after 0.700 ± 0.000 (n=2); rose in 100 %", table)
        self.assertIn("restored 100.0 ± 0.0 % (n=2); slots to 90 %: median 9 (max 9)", table)
        # TAG's coverage equals the others' here, so "outperforms" is refused.
        self.assertIn("TAG-MAPPO outperforms MLP-MAPPO and QMIX | TAG 0.722", table)
        self.assertIn("**disagrees**", table)

    def test_a_study_folder_without_runs_is_an_error(self):
        empty = tempfile.mkdtemp(prefix="tag_empty_")
        try:
            for tool in (PLOTS, CLAIMS):
                res = subprocess.run([PY, tool, empty], capture_output=True, text=True)
                self.assertEqual(res.returncode, 2)
                self.assertIn("error", res.stderr)
        finally:
            shutil.rmtree(empty)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
