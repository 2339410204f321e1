#!/usr/bin/python3
"""The study's statistics and evaluation helpers against values worked by hand.

    study_stats_test.py SOURCE_DIR

- iqm: the mean of the middle half (1..8 -> mean of 3, 4, 5, 6 = 4.5);
- probability_of_improvement: X = {2, 3}, Y = {1, 3}: the pairs (2,1) 1,
  (2,3) 0, (3,1) 1, (3,3) 1/2 give 2.5 / 4 = 0.625; averaged over tasks;
- the stratified bootstrap resamples runs within each task (a task whose
  runs are all equal keeps its value in every resample);
- evaluation.points: a run of 5000 episodes at E = 8 keeps policies at the
  first update past each tenth (504, 1000, 1504, ..., 5000), as RunBook does;
- evaluation.settings refuses an unknown key or phase by name;
- evaluate.score_matrices: min-max per task over every method's runs
  (task A runs 0, 5, 10 -> 0, 0.5, 1), turned round for handoffs (fewer is
  better: 10 -> 0), and never sign-flipped where K-Means is below random;
- marl_eval_json: the layout environment -> task -> method -> run_<seed> ->
  step_k {step_count, metric lists} with absolute_metrics the last step's;
- regimes.py on a results folder made here: MLP-MAPPO covers 0.5 in every
  task and seed, TAG-MAPPO 0.6/0.7/0.8 (seeds 1-3) in standard, 0.6 in
  merging, 0.45 in evacuation; MLP-MAPPO 0.5 without a failure and 0.44
  with one. Without a failure the seeds' differences are 0.05, 0.0833,
  0.1167; a bootstrap mean of 3 seeds is the smallest (all three draws seed
  1) with probability 1/27 > 2.5 %, so the 95 % interval is [smallest,
  largest]: +0.083 [+0.050, +0.117]; with a failure 0.06 more: +0.143
  [+0.110, +0.177]; over all tasks +0.113 [+0.080, +0.147]. Every seed's
  difference has one sign, so of the 8 sign flips only the observed and
  its mirror reach its size: p = 0.25 (one regime: Holm changes nothing),
  not bold. Against MLP-MAPPO's 0.47 over both settings: standard +0.230
  [+0.130, +0.330]; merging +0.130 and evacuation -0.020 with no spread;
  each p 0.25, and their q by Benjamini-Hochberg over 3 tests: 0.25. P over seed pairs: every TAG-MAPPO seed above every MLP-MAPPO
  seed, 1.00 [1.00, 1.00]; an earlier point, a zero-shot fleet
  and a baseline in the file change nothing; PART:urban leaves out the
  file's other scenario, a missing one is named, and so is the line of a
  value that is no number; the attention column: over the last 20 % of
  updates, entropies over 4 nodes of ln 4 / 2 (seed 1) and 0.8 and 1.2 ln 4
  (seed 2) give (0.5 + 1) / 2 = 0.75 (n=2), an earlier update and the
  attention actor's run ignored, "-" without data;
- publish.scenario_view links, of a folder holding urban and rural runs,
  exactly the rural ones of each stage (rural@k12 too, ruralx and files
  not), and narrows the plan's scenarios to [rural].
"""
import csv
import gzip
import subprocess
import tempfile
import os
import sys
import unittest

import numpy as np

sys.path.insert(0, os.path.join(os.path.abspath(sys.argv[1]), "deploy"))
sys.path.insert(0, os.path.join(os.path.abspath(sys.argv[1]), "deploy", "study"))
import evaluate  # noqa: E402
import publish  # noqa: E402
from tagtools import evaluation  # noqa: E402
from tagtools import seed_stats  # noqa: E402
from tagtools.stats import (_resampled, iqm, iqm_interval, probability_of_improvement)  # noqa: E402


class StatsTest(unittest.TestCase):
    def test_iqm_is_the_mean_of_the_middle_half(self):
        self.assertAlmostEqual(iqm([8, 1, 7, 2, 6, 3, 5, 4]), 4.5)
        self.assertAlmostEqual(iqm([[1, 2], [3, 100]]), 2.5)  # 1 and 100 trimmed

    def test_probability_of_improvement_by_hand(self):
        x, y = np.array([[2.0], [3.0]]), np.array([[1.0], [3.0]])
        self.assertAlmostEqual(probability_of_improvement(x, y), 0.625)
        self.assertAlmostEqual(probability_of_improvement(y, x), 0.375)
        # Two tasks: 0.625 and 1 (X always ahead) -> 0.8125.
        x2 = np.array([[2.0, 5.0], [3.0, 6.0]])
        y2 = np.array([[1.0, 0.0], [3.0, 1.0]])
        self.assertAlmostEqual(probability_of_improvement(x2, y2), 0.8125)

    def test_the_bootstrap_resamples_within_each_task(self):
        m = np.array([[1.0, 7.0], [2.0, 7.0], [3.0, 7.0]])
        rng = np.random.default_rng(1)
        for _ in range(20):
            r = _resampled(m, rng)
            self.assertTrue(np.all(r[:, 1] == 7.0))
            self.assertTrue(set(r[:, 0]) <= {1.0, 2.0, 3.0})
        value, lo, hi = iqm_interval(np.full((4, 3), 2.0), reps=50)
        self.assertEqual((value, lo, hi), (2.0, 2.0, 2.0))


class SeedStatsTest(unittest.TestCase):
    """The attribution study's tests (tagtools/seed_stats.py) by hand."""

    def test_holm_by_hand(self):
        # p 0.01, 0.04, 0.03, 0.005 sorted: 0.005 x 4 = 0.02, 0.01 x 3 = 0.03,
        # 0.03 x 2 = 0.06, 0.04 x 1 = 0.04 -> 0.06 (never below the one before).
        self.assertEqual([round(x, 6) for x in seed_stats.holm([0.01, 0.04, 0.03, 0.005])],
                         [0.03, 0.06, 0.06, 0.02])

    def test_benjamini_hochberg_by_hand(self):
        # sorted 0.005 x 4/1 = 0.02, 0.01 x 4/2 = 0.02, 0.03 x 4/3 = 0.04,
        # 0.04 x 4/4 = 0.04; each the least of itself and those above it.
        self.assertEqual([round(x, 6) for x in seed_stats.benjamini_hochberg([0.01, 0.04, 0.03, 0.005])],
                         [0.02, 0.04, 0.04, 0.02])

    def test_benjamini_hochberg_keeps_the_order(self):
        # 0.01 x 3/1 = 0.03 is above 0.011 x 3/2 = 0.0165: it takes 0.0165.
        self.assertEqual([round(x, 6) for x in seed_stats.benjamini_hochberg([0.01, 0.011, 0.04])],
                         [0.0165, 0.0165, 0.04])

    def test_the_paired_bootstrap_resamples_seeds_together(self):
        # a - b = 1, 2, 3 on seeds 1-3 (seed 4 only in a: left out).  The
        # resampled means lie in [1, 3]; each end has probability 1/27 > 2.5 %.
        # Of the 8 sign flips only +++ and --- reach |mean| 2: p = 2 / 8.
        d = seed_stats.paired({1: 11, 2: 12, 3: 13, 4: 99}, {1: 10, 2: 10, 3: 10})
        self.assertEqual(d.n, 3)
        self.assertAlmostEqual(d.mean, 2.0)
        self.assertEqual(d.interval(), (1.0, 3.0))
        self.assertEqual(d.p, 0.25)
        # Paired: a seed's two values move together.  a = b + 1 on every seed
        # gives exactly 1 in every resample (resampled apart, they would not).
        self.assertEqual(seed_stats.paired({1: 11, 2: 12, 3: 13}, {1: 10, 2: 11, 3: 12}).interval(),
                         (1.0, 1.0))
        # Differences -1, +1: the flips give means -1, 0, 0, +1; |mean| >= 0 always.
        self.assertEqual(seed_stats.paired({1: 0, 2: 2}, {1: 1, 2: 1}).p, 1.0)
        # 5 seeds of one sign: 2 / 32, the least 5 seeds can give.
        self.assertEqual(seed_stats.paired({s: 1.0 + s for s in range(5)}, {s: 0.0 for s in range(5)}).p,
                         0.0625)

    def test_an_independent_difference_resamples_each_side(self):
        # x = {1, 1}, y = {0, 0, 0}: every resample gives 1.  Of the C(5, 2) = 10
        # splits of the pool {1, 1, 0, 0, 0} only the observed one puts both
        # ones on x's side (|difference| 1; the others give 1/2 - 1/3 or -2/3... ):
        # splits: {1,1}: 1 - 0 = 1; {1,0} (6 of them): 0.5 - 1/3 = 0.167;
        # {0,0} (3): 0 - 2/3 = -0.667.  Only 1 of 10 reaches 1: p = 0.1.
        d = seed_stats.independent({1: 1.0, 2: 1.0}, {5: 0.0, 6: 0.0, 7: 0.0})
        self.assertEqual((d.mean, d.interval()), (1.0, (1.0, 1.0)))
        self.assertAlmostEqual(d.p, 0.1)
        # Two arms' paired differences: {1: 0.5, 2: 0.5} against {3: 0, 4: 0}.
        arm1 = seed_stats.differences({1: 1.0, 2: 1.5}, {1: 0.5, 2: 1.0})
        self.assertEqual(arm1, {1: 0.5, 2: 0.5})
        dd = seed_stats.independent(arm1, {3: 0.0, 4: 0.0})
        self.assertEqual((dd.mean, dd.interval()), (0.5, (0.5, 0.5)))
        # C(4, 2) = 6 splits; |difference| 0.5 for the observed and its mirror: 2 / 6.
        self.assertAlmostEqual(dd.p, 1 / 3)

    def test_the_verdict_rule(self):
        self.assertEqual(seed_stats.verdict(0.1, 0.01, (0.05, 0.15)), "supported")
        self.assertEqual(seed_stats.verdict(-0.1, 0.01, (-0.15, -0.05)), "contradicted")
        self.assertEqual(seed_stats.verdict(0.01, 0.3, (-0.02, 0.029)), "no effect that matters")
        self.assertEqual(seed_stats.verdict(0.01, 0.3, (-0.02, 0.031)), "inconclusive")

    def test_probability_of_improvement_over_seed_pairs(self):
        # X = {2, 3}, Y = {1, 3}: (2,1) 1, (2,3) 0, (3,1) 1, (3,3) 1/2 -> 0.625.
        self.assertEqual(seed_stats.probability_of_improvement({1: 2, 2: 3}, {1: 1, 2: 3})[0], 0.625)


class ScoreTest(unittest.TestCase):
    # final[(method, scenario, phase, failure)] = {seed: score}
    FINAL = {("kmeans", "urban", "merging", "none"): {1: 0.0},
             ("random", "urban", "merging", "none"): {1: 5.0},
             ("tag-mappo", "urban", "merging", "none"): {1: 10.0},
             ("kmeans", "urban", "standard", "none"): {1: 4.0},
             ("random", "urban", "standard", "none"): {1: 2.0},
             ("tag-mappo", "urban", "standard", "none"): {1: 3.0}}
    METHODS = ["tag-mappo", "kmeans", "random"]

    def test_min_max_per_task(self):
        tasks, mats = evaluate.score_matrices(self.FINAL, self.METHODS, "coverage")
        self.assertEqual(tasks, [("urban", "merging", "none"), ("urban", "standard", "none")])
        np.testing.assert_allclose(mats["tag-mappo"], [[1.0, 0.5]])
        np.testing.assert_allclose(mats["kmeans"], [[0.0, 1.0]])   # below random in merging: 0, not > 1
        np.testing.assert_allclose(mats["random"], [[0.5, 0.0]])

    def test_fewer_handoffs_score_higher(self):
        _, mats = evaluate.score_matrices(self.FINAL, self.METHODS, "handoffs")
        np.testing.assert_allclose(mats["tag-mappo"], [[0.0, 0.5]])
        np.testing.assert_allclose(mats["kmeans"], [[1.0, 0.0]])


class EvaluationTest(unittest.TestCase):
    def test_points_follow_the_run_book(self):
        self.assertEqual(evaluation.points(5000, 8, 10),
                         [504, 1000, 1504, 2000, 2504, 3000, 3504, 4000, 4504, 5000])
        self.assertEqual(evaluation.points(24, 8, 2), [16, 24])

    def test_bad_settings_are_refused_by_name(self):
        with self.assertRaisesRegex(ValueError, "unknown evaluation key.*'phasess'"):
            evaluation.settings({"phasess": ["standard"]})
        with self.assertRaisesRegex(ValueError, r"phases \['lunar'\]"):
            evaluation.settings({"phases": ["lunar"]})

    def test_marl_eval_layout(self):
        rows = []
        for trained in (8, 16):
            for ep in (0, 1):
                row = {"method": "tag-mappo", "scenario": "urban", "seed": 3, "trained": trained,
                       "phase": "standard", "failure": "none", "episode": ep}
                row.update({m: float(trained + ep) for m in evaluation.METRICS})
                rows.append(row)
        j = evaluation.marl_eval_json(rows)
        run = j["tag-uav-network"]["urban-standard-failure_none"]["tag-mappo"]["run_3"]
        self.assertEqual(run["step_0"]["step_count"], 8)
        self.assertEqual(run["step_1"]["step_count"], 16)
        self.assertEqual(run["step_0"]["coverage"], [8.0, 9.0])
        self.assertEqual(run["absolute_metrics"]["reward"], [16.0, 17.0])


class CsvGzTest(unittest.TestCase):
    def test_no_time_stamp_so_the_same_rows_give_the_same_bytes(self):
        from tagtools.runs import write_csv_gz
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "a.csv.gz")
            write_csv_gz(path, ["x", "y"], [[1, 0.5], [2, 0.25]])
            with open(path, "rb") as f:
                head = f.read(8)
            self.assertEqual(head[:2], b"\x1f\x8b")  # RFC 1952: ID1 ID2
            self.assertEqual(head[4:8], b"\0\0\0\0")  # MTIME: 0, none
            with gzip.open(path, "rb") as f:  # the csv module's line ends, as before
                self.assertEqual(f.read(), b"x,y\r\n1,0.5\r\n2,0.25\r\n")


class RegimesTest(unittest.TestCase):
    REGIMES = os.path.join(os.path.abspath(sys.argv[1]), "deploy", "study", "regimes.py")

    def setUp(self):
        self.tmp = tempfile.mkdtemp(prefix="tag_regimes_")
        self.part = os.path.join(self.tmp, "k8-f50-urban")
        os.makedirs(self.part)
        with open(os.path.join(self.part, "plan.yaml"), "w") as f:
            f.write("name: beyond-k8-f50\nepisodes: 2000\nconfig: deploy/configs/fleets/k8.yaml\n"
                    "set: [failure.share=0.5, failure.staggered=true, "
                    "reward.handoff_weight=0.0294118]\n")
        tag = {"standard": {1: 0.6, 2: 0.7, 3: 0.8}, "merging": {1: 0.6, 2: 0.6, 3: 0.6},
               "evacuation": {1: 0.45, 2: 0.45, 3: 0.45}}
        rows = []

        def add(method, scenario, seed, trained, phase, coverage, with_failure=None):
            for failure in ("none", "one"):
                c = with_failure if failure == "one" and with_failure is not None else coverage
                for episode in (0, 1):
                    rows.append([method, scenario, seed, trained, phase, failure, episode,
                                 100 * c, c, 0.5, 10, 1e4])
        for phase, by_seed in tag.items():
            for seed, coverage in by_seed.items():
                add("tag-mappo", "urban", seed, 2000, phase, coverage)
                add("mlp-mappo", "urban", seed, 2000, phase, 0.5, with_failure=0.44)
                add("tag-mappo", "urban", seed, 1000, phase, 0.0)  # an earlier point
                add("mlp-mappo", "urban@k12", seed, 2000, phase, 0.9)  # another fleet
                add("kmeans", "urban", seed, 0, phase, 0.99)
                for method in ("tag-mappo", "mlp-mappo"):  # a second scenario, level
                    add(method, "rural", seed, 2000, phase, 0.3)
        with gzip.open(os.path.join(self.part, "evaluation.csv.gz"), "wt", newline="") as f:
            w = csv.writer(f)
            w.writerow(evaluate.COLUMNS)
            w.writerows(rows)
        # The critic's attention over the last 20 % of updates (80 and 100
        # of 100): seed 1 half the largest entropy over 4 nodes, seed 2 0.8
        # and 1.2 of it, 1 on average; update 50 and the attention actor's
        # run do not count.
        os.makedirs(os.path.join(self.part, "data"))
        ln4 = float(np.log(4))
        for name, tail in (("tag-mappo-urban-s1", (ln4 / 2, ln4 / 2)),
                           ("tag-mappo-urban-s2", (0.8 * ln4, 1.2 * ln4)),
                           ("tag-mappo-attention-urban-s1", (0.0, 0.0))):
            with gzip.open(os.path.join(self.part, "data", name + ".updates.csv.gz"), "wt",
                           newline="") as f:
                w = csv.writer(f)
                w.writerow(["update", "attention_entropy", "present_neighbours"])
                w.writerows([[50, 0.1, 2], [80, tail[0], 4], [100, tail[1], 4]])

    def tearDown(self):
        import shutil
        shutil.rmtree(self.tmp, ignore_errors=True)

    def run_regimes(self, *parts):
        out = os.path.join(self.tmp, "regimes.md")
        done = subprocess.run([sys.executable, self.REGIMES, *parts, "--out", out],
                              capture_output=True, text=True)
        lines = open(out).read().splitlines() if done.returncode == 0 else []
        return done, lines

    def test_the_row_by_hand(self):
        done, lines = self.run_regimes(self.part)
        self.assertEqual(done.returncode, 0, done.stderr)
        self.assertEqual([line.split("|")[4].strip() for line in lines if line.startswith("| 8 ")],
                         ["rural", "urban"])  # a row a scenario
        done, lines = self.run_regimes(self.part + ":urban")
        self.assertEqual(done.returncode, 0, done.stderr)
        rows = [line for line in lines if line.startswith("| 8 ")]
        self.assertEqual(len(rows), 1, lines)
        cells = [c.strip() for c in rows[0].strip("|").split("|")]
        self.assertEqual(cells[:6], ["8", "50%, staggered", "0.0294", "urban", "2000", "3"])
        self.assertEqual(cells[6], "+0.113 [+0.080, +0.147] (0.25)")
        self.assertEqual(cells[7], "+0.083 [+0.050, +0.117]")  # without a failure
        self.assertEqual(cells[8], "+0.143 [+0.110, +0.177]")  # with one
        self.assertEqual(cells[9], "+0.230 [+0.130, +0.330] (0.25)")
        self.assertEqual(cells[10], "+0.130 [+0.130, +0.130] (0.25)")
        self.assertEqual(cells[11], "-0.020 [-0.020, -0.020] (0.25)")
        self.assertEqual(cells[12], "1.00 [1.00, 1.00]")
        self.assertEqual(cells[13], "0.75 (n=2)")  # (0.5 + 1) / 2
        done, lines = self.run_regimes(self.part + ":rural")
        rural = [c.strip() for c in [x for x in lines if x.startswith("| 8 ")][0].strip("|").split("|")]
        self.assertEqual(rural[13], "-")  # no data of the scenario

    def test_a_value_that_is_no_number_is_named_by_line(self):
        path = os.path.join(self.part, "evaluation.csv.gz")
        with gzip.open(path, "rt", newline="") as f:
            lines = f.read().splitlines()
        cells = lines[3].split(",")
        cells[evaluate.COLUMNS.index("coverage")] = "x"
        lines[3] = ",".join(cells)
        with gzip.open(path, "wt", newline="") as f:
            f.write("\n".join(lines) + "\n")
        done, _ = self.run_regimes(self.part)
        self.assertEqual(done.returncode, 2)
        self.assertIn(f"{path}: line 4: not a number where one belongs", done.stderr)

    def test_a_missing_scenario_is_named(self):
        done, _ = self.run_regimes(self.part + ":suburban")
        self.assertEqual(done.returncode, 2)
        self.assertIn("no tag-mappo and mlp-mappo runs in scenario 'suburban' (it has rural, urban)",
                      done.stderr)


class ScenarioViewTest(unittest.TestCase):
    def test_only_the_scenarios_runs_are_linked(self):
        with tempfile.TemporaryDirectory() as tmp:
            study = os.path.join(tmp, "study")
            names = {"train": ["tag-mappo-urban-s1", "tag-mappo-rural-s1", "kmeans-rural-s2",
                               "kmeans-ruralx-s1"],
                     "evaluation": ["tag-mappo-rural-s1", "tag-mappo-attention-rural@k12-s1",
                                    "tag-mappo-urban@k12-s1"],
                     "resilience-evacuation-greedy": ["kmeans-rural-s1", "kmeans-urban-s1"],
                     "figures": ["hover-rural-s1"]}  # not a stage folder
            for stage, runs in names.items():
                for run in runs:
                    os.makedirs(os.path.join(study, stage, run))
            with open(os.path.join(study, "train", "notes.txt"), "w") as f:
                f.write("not a run\n")
            with open(os.path.join(study, "plan.yaml"), "w") as f:
                f.write("name: p\nscenarios: [urban, rural]\nseeds: [1, 2]\n")
            out = os.path.join(tmp, "view")
            os.makedirs(out)
            view, linked, plan = publish.scenario_view(study, "rural", out)
            self.assertEqual(view, os.path.join(out, "study"))
            got = {stage: sorted(os.listdir(os.path.join(view, stage)))
                   for stage in sorted(os.listdir(view)) if stage != "plan.yaml"}
            self.assertEqual(got, {
                "evaluation": ["tag-mappo-attention-rural@k12-s1", "tag-mappo-rural-s1"],
                "resilience-evacuation-greedy": ["kmeans-rural-s1"],
                "train": ["kmeans-rural-s2", "tag-mappo-rural-s1"]})
            self.assertEqual(linked, 5)
            self.assertEqual(os.readlink(os.path.join(view, "train", "kmeans-rural-s2")),
                             os.path.join(study, "train", "kmeans-rural-s2"))
            self.assertEqual(plan, {"name": "p", "scenarios": ["rural"], "seeds": [1, 2]})
            with open(os.path.join(view, "plan.yaml")) as f:
                self.assertEqual(f.read(), "name: p\nscenarios:\n- rural\nseeds:\n- 1\n- 2\n")


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
