#!/usr/bin/python3
"""The attribution study's steps (deploy/study/attribution.py) on a tiny
plan trained here, checked against the run folders themselves:

    attribution_test.py BUILD_DIR SOURCE_DIR

- collect takes a run only when its training and every one of its
  evaluation runs are complete: with one evaluation folder's complete.json
  removed, that run is left out and the others are taken; run again after
  the marker is back, it takes that run alone;
- the collected evaluation rows are the evaluation folders' metrics.csv
  rows, and the slot windows are the trace's rows from 10 slots before the
  episode's first failure (the first slot with fewer UAVs alive than its
  first slot) to 30 after, read here from trace.csv independently;
- report's final coverage of a method is the mean of its seeds' mean
  coverage over the last point's evaluation episodes, computed here from
  the metrics.csv files; its recovery column follows the protocol's rule on
  a hand-made window;
- select-plan takes, of each learner's search, the two best trials ranked
  by the highest rung reached, then by the value there (a better value
  pruned at the first rung comes after those that reached the last), as
  arms with the trial's settings and the learner's own.
"""
import csv
import gzip
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

BUILD = os.path.abspath(sys.argv[1])
SRC = os.path.abspath(sys.argv[2])
sys.path.insert(0, os.path.join(SRC, "deploy"))
sys.path.insert(0, os.path.join(SRC, "deploy", "study"))
import attribution  # noqa: E402

PLAN = """name: attribution-k16-f50
methods: [tag-mappo, mlp-mappo, greedy]
scenarios: [urban]
seeds: [1, 2]
episodes: 16
envs: 8
checkpoint_every: 1
set: [episode.slots=20, failure.share=0.5, failure.staggered=true, failure.earliest_slot=5,
      failure.latest_slot=15]
ppo: [epochs=1, minibatch=160]
resilience: {methods: []}
evaluation:
  episodes: 2
  slots: 40
  snapshots: 2
  failure_set: [failure.share=0.5, failure.staggered=true]
  trace_failures: true
"""


def rows(path):
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt", newline="") as f:
        return list(csv.DictReader(f))


def script(*args):
    return subprocess.run([sys.executable, os.path.join(SRC, "deploy", "study", "attribution.py"),
                           *args], capture_output=True, text=True)


class AttributionTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.mkdtemp(prefix="tag_attribution_")
        cls.plan = os.path.join(cls.tmp, "attribution-k16-f50.yaml")
        with open(cls.plan, "w") as f:
            f.write(PLAN)
        cls.runs = os.path.join(cls.tmp, "runs")
        done = subprocess.run([sys.executable, os.path.join(SRC, "deploy", "study", "experiments.py"),
                               "run", cls.plan, "--jobs", "2", "--bin-dir", BUILD,
                               "--runs-root", cls.runs], capture_output=True, text=True)
        assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
        cls.root = os.path.join(cls.runs, "attribution-k16-f50")
        cls.out = os.path.join(cls.tmp, "results", "attribution-k16-f50")

    @classmethod
    def tearDownClass(cls):
        shutil.rmtree(cls.tmp)

    def test_1_collect_takes_only_finished_runs_and_the_right_rows(self):
        held = os.path.join(self.root, "evaluation", "mlp-mappo-urban-s2", "ep16-merging-one",
                            "complete.json")
        os.rename(held, held + ".held")
        done = script("collect", self.plan, "--runs-root", self.runs, "--out", self.out)
        self.assertEqual(done.returncode, 0, done.stderr)
        taken = sorted(os.listdir(os.path.join(self.out, "runs")))
        self.assertNotIn("mlp-mappo-urban-s2.evaluation.csv.gz", taken)
        self.assertIn("mlp-mappo-urban-s1.evaluation.csv.gz", taken)
        self.assertIn("greedy-urban-s2.evaluation.csv.gz", taken)
        self.assertIn("5 run(s) newly collected", done.stdout)
        os.rename(held + ".held", held)
        again = script("collect", self.plan, "--runs-root", self.runs, "--out", self.out)
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertIn("collected mlp-mappo-urban-s2\n1 run(s) newly collected", again.stdout)

        # The rows: every evaluation folder's episodes, with its point, phase and failure.
        got = rows(os.path.join(self.out, "runs", "tag-mappo-urban-s1.evaluation.csv.gz"))
        base = os.path.join(self.root, "evaluation", "tag-mappo-urban-s1")
        want = []
        for point in sorted(os.listdir(base)):
            trained, phase, failure = point[2:].split("-")
            for r in rows(os.path.join(base, point, "metrics.csv")):
                want.append((trained, phase, failure, r["episode"], r["coverage"]))
        self.assertEqual(sorted((r["trained"], r["phase"], r["failure"], r["episode"], r["coverage"])
                                for r in got), sorted(want))
        self.assertEqual({r["trained"] for r in got}, {"8", "16"})  # the 2 points

        # The windows, from the last point's traces read here.
        windows = rows(os.path.join(self.out, "runs", "tag-mappo-urban-s1.slots.csv.gz"))
        expected = []
        for phase in ("standard", "merging", "evacuation"):
            trace = rows(os.path.join(base, f"ep16-{phase}-one", "trace.csv"))
            for ep in sorted({int(r["episode"]) for r in trace}):
                ep_rows = sorted((r for r in trace if int(r["episode"]) == ep), key=lambda r: int(r["slot"]))
                first = int(ep_rows[0]["alive_uavs"])
                f = next(int(r["slot"]) for r in ep_rows if int(r["alive_uavs"]) < first)
                for r in ep_rows:
                    if -10 <= int(r["slot"]) - f <= 30:
                        expected.append((phase, str(ep), str(int(r["slot"]) - f), r["coverage"]))
        self.assertTrue(expected)
        self.assertEqual(sorted((r["phase"], r["episode"], r["offset"], r["coverage"]) for r in windows),
                         sorted(expected))

    def test_2_report_reads_the_collected_files(self):
        done = script("report", os.path.dirname(self.out), "--out", os.path.join(self.tmp, "r.md"))
        self.assertEqual(done.returncode, 0, done.stderr)
        text = open(os.path.join(self.tmp, "r.md")).read()
        finals = []
        for seed in (1, 2):
            base = os.path.join(self.root, "evaluation", f"tag-mappo-urban-s{seed}")
            cov = [float(r["coverage"]) for p in os.listdir(base) if p.startswith("ep16-")
                   for r in rows(os.path.join(base, p, "metrics.csv"))]
            finals.append(sum(cov) / len(cov))
        line = next(x for x in text.splitlines() if x.startswith("| tag-mappo |"))
        self.assertEqual(line.split("|")[3].strip(), f"{sum(finals) / 2:.3f}")
        self.assertIn("| C1-f50 | tag-mappo − mlp-mappo", text)

    def test_recovery_by_hand(self):
        # Before the failure coverage 0.8 (p = 0.8, 0.9 p = 0.72); it drops to
        # 0.5, is 0.7 at offsets 1-4, 0.75 from 5 on: recovered at 5, within 15.
        window = [{"phase": "standard", "episode": "0", "offset": str(o),
                   "coverage": str(0.8 if o < 0 else 0.5 if o == 0 else 0.7 if o < 5 else 0.75)}
                  for o in range(-10, 31)]
        share, to90, restored = attribution.recovery(window)
        self.assertEqual((share, to90), (1.0, 5.0))
        self.assertAlmostEqual(restored, 0.75 / 0.8)
        # Never back to 0.9 p: not recovered, censored at 30 slots.
        for r in window:
            if int(r["offset"]) >= 0:
                r["coverage"] = "0.6"
        self.assertEqual(attribution.recovery(window)[:2], (0.0, 30.0))

    def test_select_plan_takes_the_two_best_at_the_last_rung(self):
        import optuna
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        tune_root = os.path.join(self.tmp, "tune")
        os.makedirs(tune_root)
        storage = f"sqlite:///{os.path.join(tune_root, 'optuna.db')}"
        tune_plan = os.path.join(SRC, "deploy", "study", "plans", "attribution-tune-k16.yaml")
        for learner in ("tag-mappo", "mlp-mappo", "tag-mappo-mean", "mlp-mappo-as",
                        "mlp-mappo-as-narrow"):
            study = optuna.create_study(study_name=learner, storage=storage, direction="maximize")
            # trial: (value at 320, value at 960 or None: pruned).  For
            # tag-mappo-mean one trial alone reaches 960: the second is the
            # best of those pruned at 320.
            trials = ([(10, 50), (99, None), (20, None)] if learner == "tag-mappo-mean"
                      else [(10, 50), (99, None), (20, 70), (30, 60)])
            for i, (v320, v960) in enumerate(trials):
                t = study.ask()
                t.set_user_attr("settings", [f"actor_lr=0.00{i + 1}"])
                t.report(v320, 320)
                if v960 is None:
                    study.tell(t, state=optuna.trial.TrialState.PRUNED)
                else:
                    t.report(v960, 960)
                    study.tell(t, v960)
        out = os.path.join(self.tmp, "select.yaml")
        done = script("select-plan", tune_root, "--tune-plan", tune_plan, "--out", out)
        self.assertEqual(done.returncode, 0, done.stderr)
        import yaml
        with open(out) as f:
            plan = yaml.safe_load(f)
        self.assertEqual(plan["methods"][:2], ["tag-mappo-t2", "tag-mappo-t3"])  # 70, 60; not 99
        self.assertEqual(plan["arms"]["mlp-mappo-as-t2"]["ppo"],
                         ["actor_lr=0.003", "critic_state=agent_specific", "critic_input_norm=true"])
        self.assertEqual([m for m in plan["methods"] if m.startswith("tag-mappo-mean-")],
                         ["tag-mappo-mean-t0", "tag-mappo-mean-t1"])
        self.assertEqual(plan["arms"]["tag-mappo-mean-t1"]["ppo"],
                         ["actor_lr=0.002", "critic_pool=mean"])
        self.assertEqual(plan["arms"]["tag-mappo-mean-t1"]["method"], "tag-mappo")
        self.assertEqual(plan["seeds"], [201, 202])

        # final-plans: each learner's candidate of the higher mean final
        # coverage over both selection seeds, from collected files made here.
        sel = os.path.join(self.tmp, "select-part")
        os.makedirs(os.path.join(sel, "runs"))
        coverage = {"tag-mappo-t2": (0.5, 0.7), "tag-mappo-t3": (0.65, 0.6),  # 0.6 against 0.625
                    "tag-mappo-mean-t0": (0.4, 0.4), "tag-mappo-mean-t1": (0.41, 0.41)}
        for arm in plan["methods"]:
            for seed, cov in zip((201, 202), coverage.get(arm, (0.3, 0.3))):
                attribution.write_csv_gz(
                    os.path.join(sel, "runs", f"{arm}-urban-s{seed}.evaluation.csv.gz"),
                    attribution.EVAL_COLUMNS,
                    [[arm, "urban", seed, 5000, "standard", "none", 0, 1, cov, 0.5, 3, 1e5],
                     [arm, "urban", seed, 4000, "standard", "none", 0, 1, 0.0, 0.5, 3, 1e5]])
        plans = os.path.join(self.tmp, "plans")
        os.makedirs(plans)
        done = script("final-plans", sel, "--select-plan", out, "--tune-plan", tune_plan,
                      "--out-dir", plans)
        self.assertEqual(done.returncode, 0, done.stderr)
        import experiments
        f50 = experiments.load_plan(os.path.join(plans, "attribution-k16-f50.yaml"))
        f0 = experiments.load_plan(os.path.join(plans, "attribution-k16-f0.yaml"))
        self.assertEqual(f50["method_ppo"]["tag-mappo"], ["actor_lr=0.004"])  # t3: 0.625
        self.assertEqual(f50["arms"]["tag-mappo-mean"]["ppo"], ["actor_lr=0.002", "critic_pool=mean"])
        self.assertEqual(f50["arms"]["tag-mappo-frozen-critic"]["ppo"], ["actor_lr=0.004", "critic_lr=0"])
        self.assertNotIn("tag-mappo-frozen-critic", f0["methods"])
        self.assertIn("failure.mode=none", f0["set"])
        self.assertEqual(f50["seeds"], list(range(1001, 1011)))
        # A candidate short of a selection seed: no pick, said so.
        os.remove(os.path.join(sel, "runs", "tag-mappo-t2-urban-s202.evaluation.csv.gz"))
        done = script("final-plans", sel, "--select-plan", out, "--tune-plan", tune_plan,
                      "--out-dir", plans)
        self.assertEqual(done.returncode, 2)
        self.assertIn("candidate tag-mappo-t2 has seeds [201], not [201, 202]", done.stderr)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
