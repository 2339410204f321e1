#!/usr/bin/python3
"""The study pipeline: deploy/study/experiments.py (skip, resume, conflicts,
distributed mode), deploy/study/plots.py and deploy/study/claims.py.

    experiments_test.py BUILD_DIR SOURCE_DIR

Every process this test starts it stops by its own PID.
"""
import csv
import gzip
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
PY = "/usr/bin/python3"
RUNNER = os.path.join(SOURCE, "deploy", "study", "experiments.py")
PLOTS = os.path.join(SOURCE, "deploy", "study", "plots.py")
CLAIMS = os.path.join(SOURCE, "deploy", "study", "claims.py")
PUBLISH = os.path.join(SOURCE, "deploy", "study", "publish.py")
EVALUATE = os.path.join(SOURCE, "deploy", "study", "evaluate.py")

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


def write_plan(folder, methods, episodes=16, envs=4, extra=""):
    """The tiny plan, with `extra` (YAML lines) appended."""
    path = os.path.join(folder, "plan.yaml")
    with open(path, "w") as f:
        f.write(TINY.format(methods=", ".join(methods), episodes=episodes, envs=envs) + extra)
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

    def test_the_evaluation_stage_flies_every_point_phase_and_failure_greedily(self):
        path = write_plan(self.tmp, ["tag-mappo", "qmix", "kmeans"])
        with open(path, "a") as f:
            f.write("evaluation: {episodes: 2, slots: 40, snapshots: 2}\n")
        root = os.path.join(self.tmp, "runs")
        res = run_runner(path, root)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        study = os.path.join(root, "tiny")
        # 16 episodes at E = 4, two points: policies at 8 and 16 episodes.
        self.assertEqual(sorted(os.listdir(os.path.join(study, "train", "tag-mappo-urban-s1",
                                                        "policies"))),
                         ["policy-16.tagw", "policy-8.tagw"])
        points = {"tag-mappo": ["ep16", "ep8"], "qmix": ["ep16", "ep8"], "kmeans": ["ep0"]}
        for method, eps in points.items():
            got = sorted(os.listdir(os.path.join(study, "evaluation", f"{method}-urban-s1")))
            want = sorted(f"{e}-{p}-{f}" for e in eps for p in ("standard", "merging", "evacuation")
                          for f in ("none", "one"))
            self.assertEqual(got, want, method)
        one = metrics_rows(os.path.join(study, "evaluation", "kmeans-urban-s1", "ep0-merging-one"))
        none = metrics_rows(os.path.join(study, "evaluation", "kmeans-urban-s1", "ep0-merging-none"))
        self.assertEqual([r["alive_uavs_end"] for r in one], ["3", "3"])
        self.assertEqual([r["alive_uavs_end"] for r in none], ["4", "4"])
        self.assertEqual({r["phase"] for r in one}, {"merging"})
        with gzip.open(os.path.join(study, "evaluation.csv.gz"), "rt") as f:
            rows = list(csv.DictReader(f))
        self.assertEqual(len(rows), (2 + 2 + 1) * 3 * 2 * 2)  # points x phases x failures x episodes
        with open(os.path.join(study, "marl_eval.json")) as f:
            j = json.load(f)
        run = j["tag-uav-network"]["urban-merging-failure_one"]["tag-mappo"]["run_1"]
        self.assertEqual([run["step_0"]["step_count"], run["step_1"]["step_count"]], [8, 16])
        self.assertEqual(len(run["absolute_metrics"]["coverage"]), 2)
        self.assertIn("## Probability that TAG-MAPPO improves on each method",
                      open(os.path.join(study, "evaluation.md")).read())

        # publish.py: the part's results folder, from this study.
        dest = os.path.join(self.tmp, "docs", "part")
        pub = subprocess.run([PY, PUBLISH, study, dest], capture_output=True, text=True)
        self.assertEqual(pub.returncode, 0, pub.stdout + pub.stderr)
        figures = sorted(f for f in os.listdir(os.path.join(study, "figures")) if f.endswith(".png"))
        self.assertTrue(figures)
        self.assertEqual(sorted(os.listdir(dest)), sorted(
            ["ablations.md", "claims.md", "data", "evaluation-coverage.md",
             "evaluation-handoffs.md", "evaluation.csv.gz", "evaluation.md", "marl_eval.json.gz",
             "plan.yaml"] + figures))
        with gzip.open(os.path.join(dest, "marl_eval.json.gz"), "rt") as f:
            self.assertEqual(json.load(f), j)
        with open(os.path.join(dest, "evaluation-coverage.md")) as f:
            self.assertIn("coverage", f.read())
        self.assertEqual(sorted(os.listdir(os.path.join(dest, "data"))), sorted(
            [f"{m}-urban-s1.episodes.csv.gz" for m in ("tag-mappo", "qmix", "kmeans")] +
            [f"{m}-urban-s1.updates.csv.gz" for m in ("tag-mappo", "qmix")]))
        self.assertIn("README.md is still to write", pub.stdout)
        # --reference: every report against another learned method.
        other = os.path.join(self.tmp, "docs", "against-qmix")
        pub = subprocess.run([PY, PUBLISH, study, other, "--reference", "qmix"],
                             capture_output=True, text=True)
        self.assertEqual(pub.returncode, 0, pub.stdout + pub.stderr)
        for report in ("evaluation.md", "evaluation-coverage.md"):
            with open(os.path.join(other, report)) as f:
                text = f.read()
            self.assertIn("## Probability that QMIX (masked) improves on each method", text)
            self.assertNotIn("Probability that TAG-MAPPO improves", text)
        with open(os.path.join(other, "ablations.md")) as f:
            self.assertIn("QMIX (masked) itself:", f.read())
        # A reference without a training run: refused by name, nothing written.
        absent = os.path.join(self.tmp, "docs", "against-nobody")
        pub = subprocess.run([PY, PUBLISH, study, absent, "--reference", "mlp-mappo"],
                             capture_output=True, text=True)
        self.assertEqual(pub.returncode, 2, pub.stdout + pub.stderr)
        self.assertIn("--reference mlp-mappo: no training run of it in", pub.stderr)
        self.assertIn("trained: kmeans, qmix, tag-mappo", pub.stderr)
        self.assertFalse(os.path.exists(absent))
        no_eval = subprocess.run([PY, PUBLISH, os.path.join(self.tmp, "nothing"), dest],
                                 capture_output=True, text=True)
        self.assertEqual(no_eval.returncode, 2)
        self.assertIn("has no evaluation/", no_eval.stderr)

    def test_publish_scenario_makes_a_part_of_one_scenario_of_a_shared_study_folder(self):
        # One study folder holding two scenarios, as a plan run one scenario
        # at a time into the same runs root leaves it.
        path = write_plan(self.tmp, ["tag-mappo", "kmeans"])
        with open(path) as f:
            text = f.read().replace("scenarios: [urban]", "scenarios: [urban, rural]")
        with open(path, "w") as f:
            f.write(text + "evaluation: {episodes: 2, slots: 40, snapshots: 2}\n")
        root = os.path.join(self.tmp, "runs")
        res = run_runner(path, root)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        study = os.path.join(root, "tiny")
        dest = os.path.join(self.tmp, "docs", "rural")
        # What an earlier publication of both scenarios left there: replaced,
        # but the part's README is kept.
        os.makedirs(os.path.join(dest, "data"))
        with open(os.path.join(dest, "data", "tag-mappo-urban-s1.episodes.csv.gz"), "w") as f:
            f.write("stale\n")
        with open(os.path.join(dest, "README.md"), "w") as f:
            f.write("# the rural part\n")
        for name in ("resilience_urban.png", "sketch.png"):  # plots.py's, and one by hand
            with open(os.path.join(dest, name), "w") as f:
                f.write("stale\n")
        pub = subprocess.run([PY, PUBLISH, study, dest, "--scenario", "rural"],
                             capture_output=True, text=True)
        self.assertEqual(pub.returncode, 0, pub.stdout + pub.stderr)
        self.assertIn("publish: rural: 6 runs of", pub.stdout)  # train, evaluation, resilience x 2
        with gzip.open(os.path.join(dest, "evaluation.csv.gz"), "rt") as f:
            rows = list(csv.DictReader(f))
        # (2 TAG-MAPPO points + 1 K-Means) x 3 phases x 2 failure settings x 2 episodes
        self.assertEqual(len(rows), 3 * 3 * 2 * 2)
        self.assertEqual({r["scenario"] for r in rows}, {"rural"})
        with gzip.open(os.path.join(study, "evaluation.csv.gz"), "rt") as f:
            rural_of_study = [r for r in csv.DictReader(f) if r["scenario"] == "rural"]
        self.assertEqual(rows, rural_of_study)
        pngs = sorted(f for f in os.listdir(dest) if f.endswith(".png"))
        self.assertEqual(pngs, ["resilience_map_rural.png", "resilience_rural.png", "sketch.png",
                                "training_coverage.png", "training_energy_efficiency.png",
                                "training_handoffs.png", "training_reward.png"])
        self.assertEqual(sorted(os.listdir(os.path.join(dest, "data"))), sorted(
            ["kmeans-rural-s1.episodes.csv.gz", "tag-mappo-rural-s1.episodes.csv.gz",
             "tag-mappo-rural-s1.updates.csv.gz"]))
        with open(os.path.join(dest, "README.md")) as f:
            self.assertEqual(f.read(), "# the rural part\n")
        self.assertNotIn("README.md is still to write", pub.stdout)
        with open(os.path.join(dest, "evaluation-coverage.md")) as f:
            report = f.read()
        self.assertIn(f"on the rural runs of `{study}`", report)
        self.assertNotIn("| urban |", report)
        self.assertIn("| rural | standard | none |", report)
        with open(os.path.join(dest, "claims.md")) as f:
            self.assertIn(f"on the rural runs of `{study}`", f.read())
        with open(os.path.join(dest, "plan.yaml")) as f:
            self.assertIn("scenarios:\n- rural\n", f.read())
        # The study folder itself is left as it was: no view, no report of one scenario.
        self.assertEqual(sorted(os.listdir(os.path.join(study, "evaluation"))),
                         sorted(f"{m}-{s}-s1" for m in ("tag-mappo", "kmeans")
                                for s in ("urban", "rural")))
        with open(os.path.join(study, "evaluation.md")) as f:
            self.assertIn("| urban |", f.read())
        none = subprocess.run([PY, PUBLISH, study, os.path.join(self.tmp, "x"), "--scenario",
                               "suburban"], capture_output=True, text=True)
        self.assertEqual(none.returncode, 2)
        self.assertIn("has no evaluation run of scenario 'suburban'", none.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "x")))
        # The reference is looked for among the scenario's runs.
        none = subprocess.run([PY, PUBLISH, study, os.path.join(self.tmp, "x"), "--scenario",
                               "rural", "--reference", "qmix"], capture_output=True, text=True)
        self.assertEqual(none.returncode, 2)
        self.assertIn("--reference qmix: no training run of it in", none.stderr)
        self.assertIn("(scenario rural); trained: kmeans, tag-mappo", none.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "x")))
        # A method trained in urban alone is no reference for rural.
        os.makedirs(os.path.join(study, "train", "mlp-mappo-urban-s1"))
        none = subprocess.run([PY, PUBLISH, study, os.path.join(self.tmp, "x"), "--scenario",
                               "rural", "--reference", "mlp-mappo"], capture_output=True, text=True)
        self.assertEqual(none.returncode, 2, none.stderr)
        self.assertIn("--reference mlp-mappo: no training run of it in", none.stderr)
        self.assertIn("(scenario rural); trained: kmeans, tag-mappo", none.stderr)
        self.assertFalse(os.path.exists(os.path.join(self.tmp, "x")))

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

    def test_methods_runs_only_the_named_methods_of_the_plan(self):
        plan = write_plan(self.tmp, ["tag-mappo", "kmeans", "hover"], episodes=8)
        root = os.path.join(self.tmp, "runs")
        bad = run_runner(plan, root, "--methods", "kmeans,k-means")
        self.assertEqual(bad.returncode, 2)
        self.assertIn("--methods ['k-means'] are not in the plan's", bad.stderr)
        self.assertFalse(os.path.exists(os.path.join(root, "tiny")))
        res = run_runner(plan, root, "--methods", "kmeans,hover")
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        self.assertIn("2 training runs (2 methods x 1 scenario(s) x 1 seeds", res.stdout)
        study = os.path.join(root, "tiny")
        self.assertEqual(sorted(os.listdir(os.path.join(study, "train"))),
                         ["hover-urban-s1", "kmeans-urban-s1"])
        # (The resilience test flies the learned methods and K-Means, not hover.)
        self.assertEqual(os.listdir(os.path.join(study, "resilience")), ["kmeans-urban-s1"])
        # The rest of the plan is still to do, and a later run does it alone.
        rest = run_runner(plan, root, "--methods", "tag-mappo")
        self.assertEqual(rest.returncode, 0, rest.stdout + rest.stderr)
        self.assertEqual(rest.stdout.count(": skipped"), 0, rest.stdout)
        self.assertEqual(sorted(os.listdir(os.path.join(study, "train"))),
                         ["hover-urban-s1", "kmeans-urban-s1", "tag-mappo-urban-s1"])

    def test_arms_and_resilience_variants(self):
        # An arm trains its method with its own settings, into a folder of its
        # name; a stochastic variant samples the MAPPO policies only.
        path = os.path.join(self.tmp, "arms.yaml")
        with open(path, "w") as f:
            f.write(TINY.format(methods="tag-mappo, tag-no-skip, kmeans", episodes=8, envs=4)
                    .replace("resilience: {runs: 2, slots: 40, fail_slot: 20}",
                             "arms: {tag-no-skip: {method: tag-mappo, ppo: [ego_skip=false]}}\n"
                             "resilience: {runs: 2, slots: 40, fail_slot: 20,\n"
                             "             variants: [standard-greedy, evacuation-stochastic]}"))
        root = os.path.join(self.tmp, "runs")
        res = run_runner(path, root)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        study = os.path.join(root, "tiny")
        with open(os.path.join(study, "train", "tag-no-skip-urban-s1", "config.yaml")) as f:
            self.assertIn("\n  ego_skip: false  #", f.read())
        with open(os.path.join(study, "train", "tag-mappo-urban-s1", "config.yaml")) as f:
            self.assertIn("\n  ego_skip: true  #", f.read())
        self.assertEqual({r["method"] for r in metrics_rows(os.path.join(study, "train",
                                                                          "tag-no-skip-urban-s1"))},
                         {"tag-mappo"})
        self.assertEqual(sorted(os.listdir(os.path.join(study, "resilience"))),
                         ["kmeans-urban-s1", "tag-mappo-urban-s1", "tag-no-skip-urban-s1"])
        stochastic = os.path.join(study, "resilience-evacuation-stochastic")
        self.assertEqual(sorted(os.listdir(stochastic)), ["tag-mappo-urban-s1", "tag-no-skip-urban-s1"])
        rows = metrics_rows(os.path.join(stochastic, "tag-mappo-urban-s1"))
        self.assertEqual([r["phase"] for r in rows], ["evacuation"] * 2)
        with open(os.path.join(stochastic, "tag-mappo-urban-s1", "logs", "experiments.log")) as f:
            self.assertIn(" --sample", f.read())
        with open(os.path.join(study, "ablations.md")) as f:
            self.assertIn("| tag-no-skip | ", f.read())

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

    def test_a_plan_config_reaches_every_run(self):
        path = os.path.join(self.tmp, "fleet.yaml")
        with open(path, "w") as f:
            f.write("name: fleet\nmethods: [kmeans]\nscenarios: [rural]\nseeds: [1]\nepisodes: 2\n"
                    "config: deploy/configs/fleets/k8.yaml\nset: [episode.slots=20]\n"
                    "resilience: {methods: [], runs: 1}\n")
        res = run_runner(path, os.path.join(self.tmp, "runs"))
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        run = os.path.join(self.tmp, "runs", "fleet", "train", "kmeans-rural-s1")
        with open(os.path.join(run, "config.yaml")) as f:
            config = f.read()
        self.assertIn("count: 8  #", config)        # the fleet's size
        self.assertIn("size_m: 1342  #", config)
        self.assertIn("scenario: rural", config)   # over the plan's scenario
        self.assertEqual(len(metrics_rows(run)), 2)

    def test_a_plan_with_staggered_failures_is_evaluated_with_none_and_with_its_failures(self):
        # The evaluation without a failure overrides the plan's staggered
        # schedule (it once kept failure.staggered with failure.mode none,
        # which envsim refuses: half the evaluation runs of `beyond` failed),
        # and its episode length is its own.
        path = os.path.join(self.tmp, "staggered.yaml")
        with open(path, "w") as f:
            f.write("name: staggered\nmethods: [kmeans]\nscenarios: [urban]\nseeds: [1]\n"
                    "episodes: 2\nconfig: deploy/configs/fleets/k8.yaml\n"
                    "set: [episode.slots=20, failure.share=0.25, failure.staggered=true]\n"
                    "resilience: {methods: [], runs: 1}\n"
                    "evaluation: {episodes: 1, slots: 40, phases: [standard], failures: [none, one]}\n")
        res = run_runner(path, os.path.join(self.tmp, "runs"))
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        ev = os.path.join(self.tmp, "runs", "staggered", "evaluation", "kmeans-urban-s1")
        rows = {f: metrics_rows(os.path.join(ev, f"ep0-standard-{f}")) for f in ("none", "one")}
        # The evaluation's 40 slots, not the plan's 20 (which once won and cut
        # the second failure, drawn in [10, 30], out of the episode).
        self.assertEqual([r["slots"] for r in rows["none"] + rows["one"]], ["40", "40"])
        alive = {f: [r["alive_uavs_end"] for r in rows[f]] for f in rows}
        self.assertEqual(alive, {"none": ["8"], "one": ["6"]})  # 25 % of 8 fail, in the window

    def test_final_policies_fly_another_fleet_zero_shot_where_they_can(self):
        path = write_plan(self.tmp, ["tag-mappo", "tag-att", "kmeans"])
        with open(path, "a") as f:
            f.write("arms: {tag-att: {method: tag-mappo, ppo: [actor=attention]}}\n"
                    "evaluation: {episodes: 1, slots: 40, snapshots: 1, phases: [standard], "
                    "failures: [none], fleets: {k8: deploy/configs/fleets/k8.yaml, "
                    "k4: deploy/configs/fleets/k4.yaml}}\n")
        root = os.path.join(self.tmp, "runs")
        res = run_runner(path, root)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        ev = os.path.join(root, "tiny", "evaluation")
        self.assertEqual(sorted(os.listdir(ev)),
                         ["kmeans-urban-s1", "kmeans-urban@k4-s1", "kmeans-urban@k8-s1",
                          "tag-att-urban-s1", "tag-att-urban@k4-s1", "tag-att-urban@k8-s1",
                          "tag-mappo-urban-s1", "tag-mappo-urban@k4-s1"])  # an MLP actor: 4 only
        for run, point, uavs in (("tag-att-urban@k8-s1", "ep16-standard-none", "8"),
                                 ("kmeans-urban@k8-s1", "ep0-standard-none", "8"),
                                 ("tag-mappo-urban@k4-s1", "ep16-standard-none", "4")):
            rows = metrics_rows(os.path.join(ev, run, point))
            self.assertEqual(len(rows), 1)
            self.assertEqual(rows[0]["alive_uavs_end"], uavs)  # the fleet's size, no failure
        # The same evaluation against another reference, into a file of its own:
        # the default report (TAG-MAPPO's) stays as it was.
        default = os.path.join(root, "tiny", "evaluation.md")
        before = open(default).read()
        out = os.path.join(self.tmp, "against-kmeans.md")
        done = subprocess.run([PY, EVALUATE, os.path.join(root, "tiny"), "--reference", "kmeans",
                               "--out", out],
                              capture_output=True, text=True)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertIn("## Probability that K-Means improves on each method", open(out).read())
        self.assertIn("## Probability that TAG-MAPPO improves on each method", before)
        self.assertEqual(open(default).read(), before)
        # The paper's fleet written out is the scenario's own: the same episode.
        untimed = lambda rows: [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]  # noqa: E731
        self.assertEqual(
            untimed(metrics_rows(os.path.join(ev, "tag-mappo-urban@k4-s1", "ep16-standard-none"))),
            untimed(metrics_rows(os.path.join(ev, "tag-mappo-urban-s1", "ep16-standard-none"))))
        with open(os.path.join(root, "tiny", "evaluation.md")) as f:
            md = f.read()
        zero = md.split("## The final policies at the fleet `k8`", 1)
        self.assertEqual(len(zero), 2, md)
        self.assertIn("TAG-MAPPO cannot fly this fleet: the reference here is tag-att.", zero[1])
        table = [l for l in zero[1].splitlines() if l.startswith("| urban@k8 | standard | none |")]
        self.assertEqual(len(table), 1, zero[1])
        self.assertTrue(table[0].endswith("| cannot fly (weights sized for the training fleet) |"),
                        table[0])
        self.assertNotIn("urban@k8", zero[0])  # the training fleet's tables hold only its own tasks
        self.assertIn("| urban@k4 | standard | none |", zero[0])  # k4 comes first
        for fleets, expect in (("{k8: deploy/configs/fleets/k9.yaml}",
                                "evaluation fleet 'k8': 'deploy/configs/fleets/k9.yaml' is not a file"),
                               ("{K-8: deploy/configs/fleets/k8.yaml}",
                                "evaluation fleets must map names of lower-case letters")):
            bad = os.path.join(self.tmp, "bad.yaml")
            with open(bad, "w") as f:
                f.write(TINY.format(methods="kmeans", episodes=4, envs=4) +
                        f"evaluation: {{fleets: {fleets}}}\n")
            res = run_runner(bad, os.path.join(self.tmp, "bad-runs"))
            self.assertEqual(res.returncode, 2, fleets)
            self.assertIn(expect, res.stderr, fleets)

    def test_a_fleet_size_is_read_from_its_config_and_the_plan_settings(self):
        import importlib.util
        spec = importlib.util.spec_from_file_location("experiments", RUNNER)
        runner = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(runner)
        self.assertEqual(runner.fleet_size(None, []), 4)  # the scenarios' own
        self.assertEqual(runner.fleet_size("deploy/configs/fleets/k12.yaml", []), 12)
        self.assertEqual(runner.fleet_size("deploy/configs/fleets/k4-8.yaml", []), 8)  # uav.count
        self.assertEqual(runner.fleet_size("deploy/configs/fleets/k8.yaml",
                                           ["uav.count=5", "failure.share=0.25", "uav.count=6"]), 6)

    def test_a_search_is_extended_along_one_parameter_from_its_best_trial(self):
        path = write_plan(self.tmp, ["tag-mappo"])
        with open(path, "a") as f:
            f.write("evaluation: {episodes: 1, slots: 40}\n"
                    "tune: {seeds: [101], episodes: 16, min_episodes: 8, reduction_factor: 2, "
                    "trials: 2, methods: [tag-mappo]}\n")
        root = os.path.join(self.tmp, "runs")

        def tune(*extra):
            return subprocess.run([PY, RUNNER, "tune", path, "--runs-root", root, "--bin-dir", BUILD,
                                   *extra], capture_output=True, text=True, timeout=600)
        res = tune()
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        import optuna  # Debian's python3-optuna, as the runner's
        storage = f"sqlite:///{os.path.join(root, 'tiny', 'optuna.db')}"

        def trials():
            return optuna.load_study(study_name="tag-mappo", storage=storage).trials
        first = trials()
        self.assertEqual(len(first), 2)  # Table II and quick, enqueued
        done = [t for t in first if t.state == optuna.trial.TrialState.COMPLETE]
        best = max(done, key=lambda t: t.value)
        res = tune("--trials", "3", "--methods", "tag-mappo", "--probe", "gae_lambda=0.6")
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        now = trials()
        self.assertEqual(len(now), 3)
        self.assertEqual(now[2].params, dict(best.params, gae_lambda=0.6))
        self.assertIn("gae_lambda=0.6", now[2].user_attrs["settings"])
        self.assertEqual(sorted(now[2].intermediate_values)[0], 8)  # it trained to the first rung
        with open(os.path.join(root, "tiny", "trials.csv")) as f:
            self.assertEqual(len(list(csv.DictReader(f))), 3)
        # Again: the probe is not enqueued twice and nothing more is run.
        res = tune("--trials", "3", "--methods", "tag-mappo", "--probe", "gae_lambda=0.6")
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        self.assertEqual(len(trials()), 3)
        for extra, expect in ((["--probe", "lambda"], "--probe 'lambda' is not KEY=NUMBER"),
                              (["--trials", "4", "--probe", "nope=1"],
                               "--probe key 'nope' is not a parameter of its best trial"),
                              (["--methods", "qmix"], "--methods ['qmix']: the plan tunes ['tag-mappo']")):
            res = tune(*extra)
            self.assertEqual(res.returncode, 2, extra)
            self.assertIn(expect, res.stderr, extra)
        self.assertEqual(len(trials()), 3)  # the refused commands added nothing

    # A point of the MAPPO search (tuning.mappo_space), enqueued by a plan.
    POINT = {"actor_lr": 0.0005, "critic_lr": 0.001, "anneal_lr": False,
             "entropy_schedule": "annealed", "entropy_start": 0.02, "entropy_end_share": 0.5,
             "epochs": 3, "minibatches": 7, "gae_lambda": 0.7, "huber_delta": 4.0}

    def test_a_search_trains_and_evaluates_on_the_plans_fleet(self):
        path = write_plan(self.tmp, ["tag-mappo"], episodes=8, extra=(
            "config: deploy/configs/fleets/k8.yaml\n"
            "evaluation: {episodes: 1, slots: 40}\n"
            "tune: {seeds: [101], episodes: 8, min_episodes: 8, reduction_factor: 2, "
            "trials: 3, methods: [tag-mappo], enqueue_mappo: [" + json.dumps(self.POINT) + "]}\n"))
        root = os.path.join(self.tmp, "runs")
        res = subprocess.run([PY, RUNNER, "tune", path, "--runs-root", root, "--bin-dir", BUILD],
                             capture_output=True, text=True, timeout=600)
        self.assertEqual(res.returncode, 0, res.stdout + res.stderr)
        import optuna
        import yaml
        trials = optuna.load_study(study_name="tag-mappo",
                                   storage=f"sqlite:///{os.path.join(root, 'tiny', 'optuna.db')}").trials
        self.assertEqual(len(trials), 3)
        self.assertEqual(trials[2].params, self.POINT)  # after Table II and quick
        self.assertEqual(trials[2].user_attrs["settings"],
                         ["actor_lr=0.0005", "critic_lr=0.001", "anneal_lr=false",
                          "entropy_start=0.02", "entropy_end=0.01", "epochs=3",
                          "minibatch=915", "gae_lambda=0.7", "huber_delta=4"])
        for t in trials:
            run = os.path.join(root, "tiny", "trials", "tag-mappo", f"trial{t.number:03d}",
                               "tag-mappo-urban-s101")
            configs = [os.path.join(run, "config.yaml")] + [
                os.path.join(run, "evaluation", e, "config.yaml")
                for e in sorted(os.listdir(os.path.join(run, "evaluation")))]
            self.assertEqual(len(configs), 7)  # the run and its 6 evaluation runs
            for c in configs:
                with open(c) as f:
                    self.assertEqual(yaml.safe_load(f)["uav"]["count"], 8, c)
            # T x K_U x E agent-slots an update, split in the trial's number of minibatches.
            self.assertIn(f"minibatch={-(-200 * 8 * 4 // t.params['minibatches'])}",
                          t.user_attrs["settings"])

    def test_bad_plans_get_clear_errors(self):
        cases = {"methods: [tag-mappo, dqn]": "dqn",
                 "episodes: -3": "episodes",
                 "colour: red": "unknown key",
                 "resilience: {fail_slot: 500}": "fail_slot",
                 "config: deploy/configs/nowhere.yaml": "'config' 'deploy/configs/nowhere.yaml' is not a file",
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

    # Per seed (1, 2, 3): constant handoffs and EE per episode; coverage
    # 0.5 + episode / 250 plus a per-seed offset.  The expected intervals in
    # the tests are worked by hand from these (t quantiles 4.3027 for n = 3,
    # 2.5706 for n = 6), away from rounding ties.
    HANDOFFS = {"tag-mappo": {1: 40, 2: 50, 3: 60}, "mlp-mappo": 100, "qmix": 80, "kmeans": 120}
    EE = {"tag-mappo": {1: 5.0e6, 2: 5.2e6, 3: 4.8e6}, "mlp-mappo": 4.0e6, "qmix": 4.5e6,
          "kmeans": 3.4e6}
    COVERAGE_OFFSET = {"tag-mappo": {1: 0, 2: 0, 3: 0}, "mlp-mappo": {1: 0, 2: 0, 3: 0},
                       "qmix": {1: 0.10, 2: 0.11, 3: 0.12},
                       "kmeans": {1: -0.06, 2: -0.07, 3: -0.08}}

    @classmethod
    def setUpClass(cls):
        cls.study = tempfile.mkdtemp(prefix="tag_fixture_")
        per_seed = lambda v, seed: v[seed] if isinstance(v, dict) else v  # noqa: E731
        for method in cls.HANDOFFS:
            for seed in (1, 2, 3):
                rows = []
                for ep in range(50):
                    phase = "standard" if ep < 16 else ("merging" if ep < 33 else "evacuation")
                    rows.append([ep, method, "urban", phase, seed, 100 + ep,
                                 0.5 + ep / 250 + cls.COVERAGE_OFFSET[method][seed], 0.6,
                                 per_seed(cls.HANDOFFS[method], seed), per_seed(cls.EE[method], seed),
                                 1e8, 1e5, 4, ep, ep * 0.1])
                write_csv(os.path.join(cls.study, "train", f"{method}-urban-s{seed}", "metrics.csv"),
                          METRICS, rows)
        header = ["episode", "slot", "method", "scenario", "seed", "coverage", "jain", "handoffs",
                  "energy_efficiency_bps_per_w", "sum_rate_bps", "min_rate_bps", "alive_uavs",
                  "reward"] + [f"uav{k}_{c}" for k in range(4) for c in ("x", "y", "z", "alive")]
        for method in ("tag-mappo", "mlp-mappo", "kmeans"):
            for seed in (1, 2, 3):
                rows, users = [], []
                for ep in range(2):
                    for t in range(200):
                        failed = t >= 100
                        # Coverage 0.8, 0.6 for 10 slots after the failure at t = 100,
                        # then 0.8 - 0.02 seed; Jain 0.6 before, 0.7 + 0.01 seed after.
                        cov = 0.8 if t < 100 else (0.6 if t < 110 else 0.8 - 0.02 * seed)
                        jain = 0.6 if t < 100 else 0.7 + 0.01 * seed
                        uavs = []
                        for k in range(4):
                            uavs += [100 * k + t, 200 + t, 100, 0 if (failed and k == 2) else 1]
                        rows.append([ep, t, method, "urban", seed, cov, jain, 2, 1e6, 1e8, 1e5,
                                     3 if failed else 4, 1.0] + uavs)
                    for t in (0, 99, 100, 199):
                        for u in range(10):
                            users.append([ep, t, u, 10 * u, 20 * u, u % 4])
                folder = os.path.join(cls.study, "resilience", f"{method}-urban-s{seed}")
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
        # Handoffs TAG - MLP per seed -60, -50, -40: mean -50, sd 10, half 4.3027 * 10 / sqrt 3
        # = 24.84; the interval lies below 0: fewer, as claimed.
        self.assertIn("TAG 50, MLP 100; TAG - MLP -50 [-75, -25] (n=3); 50 % fewer | agrees", table)
        # EE TAG - K-Means 1.6, 1.8, 1.4 Mbit/J: half 4.3027 * 0.2 / sqrt 3 = 0.497; 5 / 3.4 = 1.47.
        self.assertIn("TAG 5.000, K-Means 3.400; TAG - K-Means +1.600 [+1.103, +2.097] (n=3); "
                      "1.47x | agrees", table)
        # Coverage: QMIX ahead by 0.10..0.12 (the interval excludes 0 on the wrong side),
        # MLP equal (a zero-width interval at 0 decides nothing), K-Means behind.
        self.assertIn("vs QMIX (masked) | TAG-MAPPO outperforms QMIX (masked) | TAG 0.678, QMIX (masked) "
                      "0.788; TAG - QMIX (masked) -0.110 [-0.135, -0.085] (n=3) | **disagrees**", table)
        self.assertIn("TAG - MLP-MAPPO +0.000 [+0.000, +0.000] (n=3) | inconclusive", table)
        self.assertIn("TAG - K-Means +0.070 [+0.045, +0.095] (n=3) | agrees", table)
        # Restored share 0.975, 0.95, 0.925 per seed (two episodes each): minus 90 %,
        # over seeds +5.0 +- 6.2 (inconclusive), over the 6 episodes +5.0 +- 2.3.
        self.assertIn("restored 95.0 %; minus 90 %: over seeds +5.0 % [-1.2, +11.2] (n=3), "
                      "over episodes +5.0 % [+2.7, +7.3] (n=6); slots to 90 %: median 9 | inconclusive",
                      table)
        # Jain 0.6 -> 0.71, 0.72, 0.73: the rise 0.12, half 0.025 over seeds, 0.009 over episodes.
        self.assertIn("before 0.600, after 0.720; after - before over seeds +0.120 [+0.095, +0.145] "
                      "(n=3), over episodes +0.120 [+0.111, +0.129] (n=6) | agrees", table)
        # Greedy handoffs are 400 per episode for both: equal, so inconclusive.
        self.assertIn("TAG 400, MLP 400; TAG - MLP +0 [+0, +0] (n=6); 0 % fewer | inconclusive", table)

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
