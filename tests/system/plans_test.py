#!/usr/bin/python3
"""Every committed study plan (deploy/study/plans/*.yaml) is one the tools
accept: it loads, its runs can be built, and for each of its scenarios the
simulator takes its config and every `set` override (envsim config resolves
them, and the resolved YAML holds each value).  A plan with a mistyped key
then fails here, not an hour into a study.

    plans_test.py BUILD_DIR SOURCE_DIR
"""
import glob
import os
import subprocess
import sys
import tempfile

import yaml

BUILD, SOURCE = sys.argv[1], sys.argv[2]
sys.path.insert(0, os.path.join(SOURCE, "deploy", "study"))
sys.path.insert(0, os.path.join(SOURCE, "deploy"))
import experiments  # noqa: E402

failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what)
    if not cond:
        failures.append(what)


def lookup(tree, dotted):
    for part in dotted.split("."):
        if not isinstance(tree, dict) or part not in tree:
            return None
        tree = tree[part]
    return tree


envsim = os.path.join(BUILD, "services", "envsim", "envsim")
plans = sorted(glob.glob(os.path.join(SOURCE, "deploy", "study", "plans", "*.yaml")))
check(len(plans) >= 10, f"{len(plans)} plans found")
with tempfile.TemporaryDirectory() as root:
    for path in plans:
        name = os.path.basename(path)
        try:
            plan = experiments.load_plan(path)
            runs = experiments.build_runs(plan, os.path.join(root, plan["name"]), BUILD, "inprocess")
        except experiments.PlanError as e:
            check(False, f"{name}: {e}")
            continue
        check(len(runs) > 0, f"{name}: loads, {len(runs)} runs")
        for scenario in plan["scenarios"]:
            # The simulator flags every run of the plan takes.
            out = subprocess.run([envsim, "config"] + experiments.scenario_sets(plan, scenario),
                                 capture_output=True, text=True)
            check(out.returncode == 0,
                  f"{name}, {scenario}: envsim takes its config and sets {out.stderr.strip()}")
            if out.returncode:
                continue
            resolved = yaml.safe_load(out.stdout)
            for s in plan["set"]:
                key, value = s.split("=", 1)
                got = lookup(resolved, key)
                check(got is not None and str(got).lower() == str(yaml.safe_load(value)).lower(),
                      f"{name}, {scenario}: {key} resolves to {value} (got {got})")

# A search's enqueued point is the setting it names: tune-k8 scores the K_U = 4
# tuning that the beyond-k8 plans fly (mappo_space on the point, at K_U = 8,
# gives their method_ppo word for word).
from tagtools import tuning  # noqa: E402
import optuna  # noqa: E402

tune_k8 = experiments.load_plan(os.path.join(SOURCE, "deploy", "study", "plans", "tune-k8.yaml"))
beyond_k8 = experiments.load_plan(os.path.join(SOURCE, "deploy", "study", "plans", "beyond-k8-f25.yaml"))
points = tune_k8["tune"]["enqueue_mappo"]
check(len(points) == 1, f"tune-k8.yaml: one point enqueued ({len(points)})")
for method in ("tag-mappo", "mlp-mappo"):
    got = tuning.mappo_space(optuna.trial.FixedTrial(points[0]), tune_k8["envs"], uavs=8)
    check(got == beyond_k8["method_ppo"][method],
          f"tune-k8.yaml: the enqueued point is beyond-k8-f25's {method} settings ({got})")
# tune-k16's point is beyond-k16-f25-ho's settings but for the minibatch
# (25 of the 200 x 16 x 8 agent-slots, the nearest the space holds to 712).
tune_k16 = experiments.load_plan(os.path.join(SOURCE, "deploy", "study", "plans", "tune-k16.yaml"))
beyond_k16 = experiments.load_plan(os.path.join(SOURCE, "deploy", "study", "plans", "beyond-k16-f25-ho.yaml"))
got = tuning.mappo_space(optuna.trial.FixedTrial(tune_k16["tune"]["enqueue_mappo"][0]),
                         tune_k16["envs"], uavs=16)
want = [s if s != "minibatch=712" else "minibatch=1024" for s in beyond_k16["method_ppo"]["tag-mappo"]]
check(got == want, f"tune-k16.yaml: the enqueued point is beyond-k16-f25-ho's settings, minibatch 1024 ({got})")
# A point that does not name the search's parameters, or holds a value outside
# its range, is refused by name.
for point, expect in (({**points[0], "lr": 1e-3}, "unknown ['lr']"),
                      ({k: v for k, v in points[0].items() if k != "epochs"}, "missing ['epochs']"),
                      ({**points[0], "entropy_schedule": "constant"}, "unknown ['entropy_end_share']"),
                      ({**points[0], "minibatches": 36}, "minibatches=36 is not an integer in [1, 25]"),
                      ({**points[0], "gae_lambda": "high"}, "gae_lambda='high' is not a number in [0.5, 1]")):
    try:
        tuning.tune_settings({"enqueue_mappo": [point]}, experiments.LEARNED)
        check(False, f"enqueue_mappo {sorted(point)} refused")
    except ValueError as e:
        check(f"enqueue_mappo[0]: {expect}" in str(e), f"enqueue_mappo refused: {e}")

print(f"{len(failures)} failure(s)")
sys.exit(1 if failures else 0)
