#!/usr/bin/python3
"""The paper's study (section VI) as one command: training, resilience test,
figures and the claims table, from a plan.

    deploy/study/experiments.py run quick           # the quick plan (deploy/study/plans/quick.yaml)
    deploy/study/experiments.py run paper --jobs 2  # the paper's schedule, two runs at a time
    deploy/study/experiments.py run paper --scenarios urban   # one part of a long plan
    deploy/study/experiments.py run my_plan.yaml --mode distributed
    deploy/study/experiments.py status quick        # what is done, cut off, missing
    deploy/study/experiments.py figures quick       # only the figures (from the CSVs)
    deploy/study/experiments.py claims quick        # only the claims table

A plan (YAML; deploy/study/plans/*.yaml) names methods x scenarios x seeds and the
episodes. `arms` (optional) defines variants of a learned method for
ablations, each a name with its method and extra MAPPO settings, e.g.
    arms: {tag-in-range: {method: tag-mappo, ppo: [critic_neighbours=in_range]}}
and `methods` may then list arm names; an arm's runs go to folders named
after it. `run` trains every (method, scenario, seed) of the plan, then runs
the resilience test of every trained policy (and the geometric baselines),
then writes the figures and the claims table under <runs-root>/<plan>/:

    train/<method>-<scenario>-s<seed>/       a run folder (metrics.csv, ...)
    resilience/<method>-<scenario>-s<seed>/  trace.csv, users.csv, metrics.csv
    figures/*.png, claims.md

A run whose folder holds a `complete.json` for the same settings is skipped;
a learned run that was cut off is started again on its folder and resumes
from its newest checkpoint (episodes continue, none is repeated); an
unfinished baseline or resilience run is simply redone (they are
deterministic and short). A complete run made with other settings is never
overwritten: the runner stops and says so.

--mode inprocess (the default) trains with `tag_learn train`, the simulator
and learner in one process; --mode distributed trains every learned method
through the DDS deployment (deploy/run_local.py: learner, envsim, 4 actors),
the very same library code.
"""
import argparse
import concurrent.futures
import hashlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time

import yaml

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import evaluation, tuning  # noqa: E402
from tagtools import paths as tp  # noqa: E402
from tagtools.fleets import fleet_size, simulator_flags  # noqa: E402
from tagtools.methods import BASELINES, LEARNED, MAPPO, PHASES, SCENARIO_ORDER as SCENARIOS  # noqa: E402
from tagtools.runs import episodes_recorded, run_name  # noqa: E402

ROOT = tp.ROOT
PLAN_KEYS = {"name", "description", "methods", "scenarios", "seeds", "episodes", "envs",
             "checkpoint_every", "set", "ppo", "qmix", "resilience", "arms", "evaluation", "tune",
             "method_ppo", "config", "preset"}
ARM_KEYS = {"method", "ppo", "description"}
RESILIENCE_KEYS = {"methods", "runs", "slots", "fail_slot", "phase", "seed_offset", "user_slots",
                   "variants"}


class PlanError(Exception):
    pass


def load_plan(name_or_path):
    path = name_or_path
    if not os.path.exists(path):
        path = os.path.join(tp.PLANS, name_or_path + ".yaml")
    if not os.path.exists(path):
        raise PlanError(f"no plan '{name_or_path}' (neither a file nor deploy/study/plans/{name_or_path}.yaml)")
    try:
        with open(path) as f:
            plan = yaml.safe_load(f)
    except yaml.YAMLError as e:
        raise PlanError(f"{path}: not valid YAML: {e}")
    if not isinstance(plan, dict):
        raise PlanError(f"{path}: a plan is a mapping of keys")
    unknown = set(plan) - PLAN_KEYS
    if unknown:
        raise PlanError(f"{path}: unknown key(s) {sorted(unknown)}; known: {sorted(PLAN_KEYS)}")
    plan.setdefault("name", os.path.splitext(os.path.basename(path))[0])
    # The learners' settings preset under the plan's own (deploy/configs/learner/presets.yaml).
    plan.setdefault("preset", "tuned")
    if plan["preset"] not in tp.learner_presets():
        raise PlanError(f"{path}: preset {plan['preset']!r} is not one of "
                        f"{sorted(tp.learner_presets())} (deploy/configs/learner/presets.yaml)")
    plan.setdefault("envs", 8)
    plan.setdefault("checkpoint_every", 10)
    for key in ("set", "ppo", "qmix"):
        plan.setdefault(key, [])
        if not isinstance(plan[key], list) or not all(isinstance(x, str) and "=" in x for x in plan[key]):
            raise PlanError(f"{path}: '{key}' must be a list of key=value strings")
    method_ppo = plan.setdefault("method_ppo", {})
    if not isinstance(method_ppo, dict) or set(method_ppo) - set(MAPPO) or not all(
            isinstance(v, list) and all(isinstance(x, str) and "=" in x for x in v)
            for v in method_ppo.values()):
        raise PlanError(f"{path}: 'method_ppo' maps tag-mappo / mlp-mappo to lists of key=value strings")
    arms = plan.setdefault("arms", {})
    if not isinstance(arms, dict):
        raise PlanError(f"{path}: 'arms' must be a mapping of arm names")
    for name, arm in arms.items():
        if not isinstance(arm, dict) or set(arm) - ARM_KEYS:
            raise PlanError(f"{path}: arm '{name}' must be a mapping with keys {sorted(ARM_KEYS)}")
        if name in LEARNED + BASELINES or re.search(r"-s\d+$", name):
            raise PlanError(f"{path}: arm name '{name}' is taken by a method or ends like a seed")
        if arm.get("method") not in MAPPO:
            raise PlanError(f"{path}: arm '{name}': method must be tag-mappo or mlp-mappo")
        arm.setdefault("ppo", [])
        if not isinstance(arm["ppo"], list) or not all(isinstance(x, str) and "=" in x
                                                        for x in arm["ppo"]):
            raise PlanError(f"{path}: arm '{name}': 'ppo' must be a list of key=value strings")
    for key, allowed in (("methods", LEARNED + BASELINES + tuple(arms)),
                         ("scenarios", SCENARIOS)):
        vals = plan.get(key)
        if not isinstance(vals, list) or not vals:
            raise PlanError(f"{path}: '{key}' must be a non-empty list")
        bad = [v for v in vals if v not in allowed]
        if bad:
            raise PlanError(f"{path}: {key} {bad} not among {list(allowed)}")
    if "config" in plan:  # a simulator YAML for every run, relative to the repository
        if not isinstance(plan["config"], str) or not os.path.isfile(os.path.join(ROOT, plan["config"])):
            raise PlanError(f"{path}: 'config' {plan['config']!r} is not a file of the repository "
                            "(e.g. deploy/configs/fleets/k8.yaml)")
    seeds = plan.get("seeds")
    if not isinstance(seeds, list) or not seeds or not all(isinstance(s, int) and s >= 0 for s in seeds):
        raise PlanError(f"{path}: 'seeds' must be a non-empty list of non-negative integers")
    for key in ("episodes", "envs", "checkpoint_every"):
        if not isinstance(plan.get(key), int) or plan[key] < 1:
            raise PlanError(f"{path}: '{key}' must be a positive integer")
    res = plan.setdefault("resilience", {})
    if not isinstance(res, dict):
        raise PlanError(f"{path}: 'resilience' must be a mapping")
    unknown = set(res) - RESILIENCE_KEYS
    if unknown:
        raise PlanError(f"{path}: unknown resilience key(s) {sorted(unknown)}; known: {sorted(RESILIENCE_KEYS)}")
    res.setdefault("methods", [m for m in plan["methods"]
                               if m in LEARNED or m in arms or m == "kmeans"])
    res.setdefault("runs", 5)
    res.setdefault("slots", 200)
    res.setdefault("fail_slot", 100)
    res.setdefault("phase", "standard")
    res.setdefault("seed_offset", 1000)
    res.setdefault("user_slots", [0, res["fail_slot"] - 1, res["fail_slot"], res["slots"] - 1])
    bad = [m for m in res["methods"] if m not in plan["methods"]]
    if bad:
        raise PlanError(f"{path}: resilience methods {bad} are not trained or run by the plan")
    if not 0 < res["fail_slot"] < res["slots"]:
        raise PlanError(f"{path}: resilience fail_slot must lie inside the {res['slots']} slots")
    if res["phase"] not in PHASES:
        raise PlanError(f"{path}: resilience phase must be standard, merging or evacuation")
    # Variants: <phase>-greedy or <phase>-stochastic; the first goes to
    # resilience/, each other to resilience-<variant>/.
    res.setdefault("variants", [f"{res['phase']}-greedy"])
    for v in res["variants"]:
        phase, _, choice = str(v).partition("-")
        if phase not in PHASES or choice not in ("greedy", "stochastic"):
            raise PlanError(f"{path}: resilience variant '{v}' is not <phase>-greedy or "
                            f"<phase>-stochastic with a phase among {list(PHASES)}")
    if len(set(res["variants"])) != len(res["variants"]):
        raise PlanError(f"{path}: resilience variants repeat")
    if "evaluation" in plan or "tune" in plan:  # greedy evaluation apart from training
        try:
            plan["evaluation"] = evaluation.settings(plan.get("evaluation"))
            for fleet, config in plan["evaluation"]["fleets"].items():
                if not os.path.isfile(os.path.join(ROOT, config)):
                    raise ValueError(f"evaluation fleet '{fleet}': {config!r} is not a file of the "
                                     "repository (e.g. deploy/configs/fleets/k12.yaml)")
            if "tune" in plan:
                plan["tune"] = tuning.tune_settings(plan["tune"], LEARNED + tuple(arms))
        except ValueError as e:
            raise PlanError(f"{path}: {e}")
    return plan


class Run:
    """One unit of work: a command that fills a run folder."""

    def __init__(self, paths, stage, method, scenario, seed, folder, cmd, expected_rows, resumable,
                 label=None):
        self.stage, self.method, self.scenario, self.seed = stage, method, scenario, seed
        self.label = label  # an evaluation run's point, phase and failure
        self.folder, self.cmd, self.expected_rows = folder, cmd, expected_rows
        self.resumable = resumable
        self.settings = {"stage": stage, "method": method, "scenario": scenario, "seed": seed,
                         "cmd": [os.path.basename(cmd[0])] + cmd[1:]}
        # The settings minus the paths (runs root, binaries, source checkout),
        # which may move without changing what a run computes.
        flat = json.dumps(self.settings["cmd"], sort_keys=True)
        for path, name in paths:
            flat = flat.replace(path, name)
        self.key = hashlib.sha256(flat.encode()).hexdigest()[:16]

    @property
    def name(self):
        name = f"{self.stage}/{run_name(self.method, self.scenario, self.seed)}"
        return f"{name}/{self.label}" if self.label else name

    def rows_done(self):
        return episodes_recorded(self.folder)

    def state(self):
        marker = os.path.join(self.folder, "complete.json")
        if os.path.exists(marker):
            try:
                with open(marker) as f:
                    done = json.load(f)
            except (OSError, ValueError):
                return "cut off"  # an unreadable marker: redo or resume
            if done.get("key") != self.key:
                return "conflict"
            return "complete"
        if os.path.exists(os.path.join(self.folder, "metrics.csv")):
            return "cut off"
        return "missing"


def base_method(plan, name):
    """The method behind a plan entry (an arm's, or the entry itself)."""
    return plan["arms"][name]["method"] if name in plan["arms"] else name


def ppo_settings(plan, name):
    """The plan's MAPPO settings, then its method's own (`method_ppo`, e.g.
    each method's tuned settings), then the arm's (later ones win)."""
    return (plan["ppo"] + plan["method_ppo"].get(base_method(plan, name), []) +
            (plan["arms"][name]["ppo"] if name in plan["arms"] else []))


def policy_arch(plan, name):
    """The actor architecture an entry trains (the last actor= setting)."""
    return next((s.split("=", 1)[1] for s in reversed(ppo_settings(plan, name))
                 if s.startswith("actor=")), "mlp")


def scenario_sets(plan, scenario):
    return ["--scenario", scenario] + simulator_flags(plan)


def build_runs(plan, root, bin_dir, mode):
    runs = []
    paths = [(root, "<root>"), (bin_dir, "<bin>"), (ROOT, "<src>")]  # most specific first
    learn = tp.binary(bin_dir, "tag_learn")
    envsim = tp.binary(bin_dir, "envsim")
    for scenario in plan["scenarios"]:
        for name in plan["methods"]:
            method = base_method(plan, name)
            for seed in plan["seeds"]:
                folder = os.path.join(root, "train", run_name(name, scenario, seed))
                common = scenario_sets(plan, scenario) + ["--episodes", str(plan["episodes"]),
                                                          "--seed", str(seed), "--run-dir", folder]
                if method in BASELINES:
                    cmd = [envsim, "run", "--controller", method, "--quiet"] + common
                    resumable = False
                    # The trace of thousands of training episodes is not needed.
                    cmd += ["--no-trace"]
                elif mode == "distributed":
                    opts = plan["qmix"] if method == "qmix" else ppo_settings(plan, name)
                    flag = "--qmix" if method == "qmix" else "--ppo"
                    cmd = [sys.executable, tp.RUN_LOCAL,
                           "--method", method, "--preset", plan["preset"], "--envs", str(plan["envs"]),
                           "--checkpoint-every", str(plan["checkpoint_every"]),
                           "--bin-dir", bin_dir] + common + sum(([flag, o] for o in opts), [])
                    resumable = True
                else:
                    cmd = [learn, "train", "--method", method, "--preset", plan["preset"],
                           "--envs", str(plan["envs"]),
                           "--checkpoint-every", str(plan["checkpoint_every"]), "--quiet"] + common
                    if "evaluation" in plan:
                        cmd += ["--snapshots", str(plan["evaluation"]["snapshots"])]
                    opts = plan["qmix"] if method == "qmix" else ppo_settings(plan, name)
                    cmd += sum((["--qmix" if method == "qmix" else "--ppo", o] for o in opts), [])
                    resumable = True
                runs.append(Run(paths, "train", name, scenario, seed, folder, cmd, plan["episodes"],
                                resumable))
    res = plan["resilience"]
    for v_index, variant in enumerate(res["variants"]):
        phase, _, choice = variant.partition("-")
        stage = "resilience" if v_index == 0 else f"resilience-{variant}"
        runs += resilience_runs(plan, root, paths, envsim, stage, phase, choice)
    if "evaluation" in plan:
        runs += evaluation_runs(plan, root, paths, envsim)
    return runs


def evaluation_runs(plan, root, paths, envsim):
    """Every method greedily on the evaluation seeds, per phase and failure,
    at each evaluation point of its training (tagtools/evaluation.py)."""
    ev = plan["evaluation"]
    pts = evaluation.points(plan["episodes"], plan["envs"], ev["snapshots"])
    if ev["points"] == "final":
        pts = pts[-1:]
    runs = []
    for scenario in plan["scenarios"]:
        for name in plan["methods"]:
            for seed in plan["seeds"]:
                runs += policy_evaluation_runs(plan, root, paths, envsim, name, scenario, seed,
                                               scenario_sets(plan, scenario), pts)
    return runs + zero_shot_runs(plan, root, paths, envsim)


def policy_evaluation_runs(plan, root, paths, envsim, name, scenario, seed, sets, pts, fleet=None):
    """The evaluation runs of one entry's training run (its policies at the
    points `pts`; a built-in controller once) under the simulator settings
    `sets`; with `fleet`, in the folder and label of that evaluation fleet."""
    ev = plan["evaluation"]
    method = base_method(plan, name)
    at = scenario + evaluation.FLEET_MARK + fleet if fleet else scenario
    suffix = evaluation.FLEET_MARK + fleet if fleet else ""
    base = os.path.join(root, "evaluation", run_name(name, at, seed))
    if method in BASELINES:
        todo = evaluation.runs_of_one_policy(ev, envsim, sets, seed, method)
    else:
        todo = []
        for pt in pts:
            policy = os.path.join(root, "train", run_name(name, scenario, seed), "policies",
                                  f"policy-{pt}.tagw")
            todo += evaluation.runs_of_one_policy(ev, envsim, sets, seed, method, policy,
                                                  policy_arch(plan, name), pt)
    runs = []
    for point, cmd in todo:
        cmd += ["--run-dir", os.path.join(base, point)]
        runs.append(Run(paths, "evaluation", name, scenario, seed, os.path.join(base, point), cmd,
                        ev["episodes"], False, label=point + suffix))
    return runs


def zero_shot_runs(plan, root, paths, envsim):
    """The final policies (and the built-in controllers) at each of the
    evaluation's other fleets, in place of the plan's config: what can fly
    that fleet (evaluation.flies_fleet); the rest is marked in the tables,
    not run."""
    ev = plan["evaluation"]
    runs = []
    final = evaluation.points(plan["episodes"], plan["envs"], ev["snapshots"])[-1:]
    trained_uavs = fleet_size(plan.get("config"), plan["set"])
    for fleet, config in ev["fleets"].items():
        fleet_uavs = fleet_size(config, plan["set"])
        for scenario in plan["scenarios"]:
            sets = ["--scenario", scenario, "--config", os.path.join(ROOT, config)] + \
                sum((["--set", s] for s in plan["set"]), [])
            for name in plan["methods"]:
                if not evaluation.flies_fleet(base_method(plan, name), policy_arch(plan, name),
                                              trained_uavs, fleet_uavs):
                    continue
                for seed in plan["seeds"]:
                    runs += policy_evaluation_runs(plan, root, paths, envsim, name, scenario, seed,
                                                   sets, final, fleet)
    return runs


def resilience_runs(plan, root, paths, envsim, stage, phase, choice):
    """The resilience test in one phase, greedy or stochastic (sampled like
    training: the MAPPO methods only; QMIX and the baselines act as they
    always do, so they run in the greedy variants)."""
    res = plan["resilience"]
    runs = []
    for scenario in plan["scenarios"]:
        for name in res["methods"]:
            method = base_method(plan, name)
            if choice == "stochastic" and method not in MAPPO:
                continue
            for seed in plan["seeds"]:
                folder = os.path.join(root, stage, run_name(name, scenario, seed))
                cmd = [envsim, "run", "--quiet", "--episodes", str(res["runs"]),
                       "--seed", str(seed + res["seed_offset"]), "--phase", phase,
                       "--run-dir", folder] + scenario_sets(plan, scenario)
                cmd += ["--set", f"episode.slots={res['slots']}", "--set", "failure.mode=scheduled",
                        "--set", "failure.uav=-1", "--set", f"failure.slot={res['fail_slot']}",
                        "--user-slots", ",".join(str(s) for s in res["user_slots"])]
                if "failure.staggered=true" in plan["set"]:
                    # the plan's failures (failure.share, failure.count) all at fail_slot
                    cmd += ["--set", "failure.staggered=false"]
                if method in LEARNED:
                    policy = os.path.join(root, "train", run_name(name, scenario, seed), "policy.tagw")
                    cmd += ["--policy", policy, "--method", method]
                    if policy_arch(plan, name) != "mlp":
                        cmd += ["--policy-arch", policy_arch(plan, name)]
                    if choice == "stochastic":
                        cmd += ["--sample"]
                else:
                    cmd += ["--controller", method]
                runs.append(Run(paths, stage, name, scenario, seed, folder, cmd, res["runs"], False))
    return runs


class Runner:
    def __init__(self, runs, jobs):
        self.runs, self.jobs = runs, jobs
        self.children = set()
        self.lock = threading.Lock()
        self.stopping = False

    def execute(self, run):
        if self.stopping:
            return run, None
        state = run.state()
        if state == "complete":
            return run, "skipped"
        if state == "cut off" and not run.resumable:
            # Deterministic and short: start it anew (the run folder is rewritten).
            for f in ("metrics.csv", "trace.csv", "users.csv"):
                try:
                    os.remove(os.path.join(run.folder, f))
                except OSError:
                    pass
        os.makedirs(os.path.join(run.folder, "logs"), exist_ok=True)
        log_path = os.path.join(run.folder, "logs", "experiments.log")
        start = time.time()
        with open(log_path, "a") as log:
            log.write(f"# {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())} {' '.join(run.cmd)}\n")
            log.flush()
            proc = subprocess.Popen(run.cmd, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True)
            with self.lock:
                self.children.add(proc)
            code = proc.wait()
            with self.lock:
                self.children.discard(proc)
        if code != 0:
            return run, f"FAILED (exit {code}; see {log_path})"
        rows = run.rows_done()
        if rows != run.expected_rows:
            return run, f"FAILED ({rows} of {run.expected_rows} episodes in metrics.csv)"
        with open(os.path.join(run.folder, "complete.json.tmp"), "w") as f:
            json.dump({"key": run.key, "settings": run.settings, "episodes": rows,
                       "seconds": round(time.time() - start, 1),
                       "finished": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}, f, indent=1)
        os.replace(os.path.join(run.folder, "complete.json.tmp"),
                   os.path.join(run.folder, "complete.json"))
        verb = "resumed and finished" if state == "cut off" and run.resumable else "finished"
        return run, f"{verb} in {time.time() - start:.1f} s"

    def stop(self, signum, _frame):
        self.stopping = True
        print(f"[experiments] signal {signum}: stopping the running runs (they resume next time)",
              flush=True)
        with self.lock:
            for p in self.children:
                try:
                    os.killpg(p.pid, signal.SIGTERM)
                except ProcessLookupError:
                    pass

    def run_stage(self, stage_runs):
        failed = 0
        start = time.time()
        done = 0
        with concurrent.futures.ThreadPoolExecutor(max_workers=self.jobs) as pool:
            futures = [pool.submit(self.execute, r) for r in stage_runs]
            for fut in concurrent.futures.as_completed(futures):
                run, outcome = fut.result()
                done += 1
                if outcome is None:
                    continue
                if outcome.startswith("FAILED"):
                    failed += 1
                print(f"[{done}/{len(stage_runs)}] {run.name}: {outcome}  "
                      f"[{time.time() - start:.0f} s]", flush=True)
        return failed


def check_conflicts(runs):
    bad = [r for r in runs if r.state() == "conflict"]
    if bad:
        names = ", ".join(r.folder for r in bad[:5])
        raise PlanError(f"{len(bad)} complete run(s) were made with other settings than the plan now "
                        f"asks ({names}{' ...' if len(bad) > 5 else ''}); nothing was changed. "
                        f"Use another --runs-root, or remove those folders to redo them.")


def cmd_status(runs):
    counts = {}
    for r in runs:
        s = r.state()
        counts[s] = counts.get(s, 0) + 1
        extra = f" ({r.rows_done()}/{r.expected_rows} episodes)" if s == "cut off" else ""
        print(f"{s:9s} {r.name}{extra}")
    print("; ".join(f"{n} {s}" for s, n in sorted(counts.items())))


def post_process(root, plan, what):
    ok = True
    if what in ("figures", "all"):
        code = subprocess.call([sys.executable, tp.PLOTS, root])
        ok &= code == 0
    if what in ("claims", "all"):
        code = subprocess.call([sys.executable, tp.CLAIMS, root,
                                "--plan-name", plan["name"]])
        ok &= code == 0
        if plan["arms"]:  # an ablation plan: every arm against TAG-MAPPO, seed by seed
            code = subprocess.call([sys.executable, tp.ABLATIONS, root])
            ok &= code == 0
    if what in ("claims", "all") and "evaluation" in plan:
        code = subprocess.call([sys.executable, tp.EVALUATE, root])
        ok &= code == 0
    return ok


def cmd_tune(plan, root, bin_dir, trials, methods=None, probes=None):
    """Runs (or resumes, or extends) each method's search of a tune plan, then
    writes the trial table, the tuned settings and the figures into `root`.
    A trial trains its tuning seeds at once (one process each).  `methods`
    (comma-separated) extends only these of the plan's methods (the table
    still covers all of them); `probes` (KEY=VALUE) enqueues each extended
    method's best trial with that parameter changed."""
    def error(text):
        print(f"experiments: error: {text}", file=sys.stderr)
        return 2
    if "tune" not in plan:
        return error(f"plan '{plan['name']}' has no 'tune' section")
    tune = plan["tune"]
    extend = tune["methods"]
    if methods:
        extend = [m.strip() for m in methods.split(",") if m.strip()]
        bad = [m for m in extend if m not in tune["methods"]]
        if bad or not extend:
            return error(f"--methods {bad or methods!r}: the plan tunes {tune['methods']}")
    try:
        parsed = tuning.parse_probes(probes)
    except ValueError as e:
        return error(str(e))
    if parsed and "qmix" in extend:
        return error("--probe names MAPPO parameters: give --methods without qmix")
    studies = {}
    for method in tune["methods"]:
        wanted = trials or tune["trials"]
        if method not in extend:
            wanted = 0  # no new trial: its finished ones are only read for the tables
        else:
            print(f"[tune] {method}: {wanted} trials, rungs "
                  f"{tuning.rungs(tune)} episodes, the {len(tune['seeds'])} tuning seeds of a trial "
                  f"at once -> {root}/optuna.db", flush=True)
        try:
            studies[method] = tuning.run_search(plan, root, bin_dir, method, wanted,
                                                parsed if method in extend else ())
        except ValueError as e:
            return error(str(e))
    tuning.write_results(root, plan, studies)
    return 0


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("command", choices=["run", "status", "figures", "claims", "tune"])
    p.add_argument("plan", help="a plan name in deploy/study/plans/ (quick, paper) or a YAML file")
    p.add_argument("--runs-root", default=os.path.join(ROOT, "runs"),
                   help="where <plan>/ goes (default: runs/)")
    p.add_argument("--mode", choices=["inprocess", "distributed"], default="inprocess")
    p.add_argument("--jobs", type=int, default=1, help="runs at a time (default 1)")
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--stage", choices=["train", "evaluation", "resilience", "all"], default="all",
                   help="run only this stage (default: each, then figures and claims)")
    p.add_argument("--seeds", help="comma-separated: only these of the plan's seeds (a long plan "
                   "in parts; figures and claims cover what is complete)")
    p.add_argument("--trials", type=int,
                   help="tune: finished trials a method should have (default: the plan's)")
    p.add_argument("--methods", help="comma-separated: run (or tune: extend) only these of the "
                   "plan's methods and arms (the comparison that matters first, the rest later)")
    p.add_argument("--probe", action="append",
                   help="tune: KEY=VALUE, enqueue each extended method's best trial with this "
                        "parameter changed (repeatable; e.g. gae_lambda=0.6 past a range's edge)")
    p.add_argument("--scenarios", help="comma-separated: only these of the plan's scenarios "
                   "(a long plan one part at a time; figures and claims cover what is complete)")
    args = p.parse_args()
    if args.jobs < 1:
        p.error("--jobs must be at least 1")
    try:
        plan = load_plan(args.plan)
    except PlanError as e:
        print(f"experiments: error: {e}", file=sys.stderr)
        return 2
    root = os.path.abspath(os.path.join(args.runs_root, plan["name"]))
    if args.command == "tune":
        return cmd_tune(plan, root, os.path.abspath(args.bin_dir), args.trials, args.methods,
                        args.probe)
    runs = build_runs(plan, root, os.path.abspath(args.bin_dir), args.mode)
    for flag, text, allowed, key, parse in (("--scenarios", args.scenarios, plan["scenarios"],
                                             "scenario", str),
                                            ("--seeds", args.seeds, plan["seeds"], "seed", int),
                                            ("--methods", args.methods, plan["methods"], "method",
                                             str)):
        if not text:
            continue
        try:
            wanted = [parse(s) for s in text.split(",")]
        except ValueError:
            print(f"experiments: error: {flag} '{text}' is not a comma-separated list of "
                  f"{'integers' if parse is int else 'names'}",
                  file=sys.stderr)
            return 2
        bad = [s for s in wanted if s not in allowed]
        if bad:
            print(f"experiments: error: {flag} {bad} are not in the plan's {allowed}",
                  file=sys.stderr)
            return 2
        runs = [r for r in runs if getattr(r, key) in wanted]
    if args.command == "status":
        cmd_status(runs)
        return 0
    if args.command in ("figures", "claims"):
        return 0 if post_process(root, plan, args.command) else 1
    try:
        check_conflicts(runs)
    except PlanError as e:
        print(f"experiments: error: {e}", file=sys.stderr)
        return 2
    os.makedirs(root, exist_ok=True)
    with open(os.path.join(root, "plan.yaml"), "w") as f:
        yaml.safe_dump(plan, f, sort_keys=False)
    runner = Runner(runs, args.jobs)
    signal.signal(signal.SIGINT, runner.stop)
    signal.signal(signal.SIGTERM, runner.stop)
    n_train = sum(r.stage == "train" for r in runs)
    scenarios = sorted({r.scenario for r in runs})
    print(f"[experiments] plan '{plan['name']}': {n_train} training runs "
          f"({len({r.method for r in runs if r.stage == 'train'})} methods x {len(scenarios)} scenario(s) x "
          f"{len({r.seed for r in runs if r.stage == 'train'})} seeds, {plan['episodes']} episodes), "
          f"{sum(r.stage == 'evaluation' for r in runs)} evaluation runs, "
          f"{sum(r.stage.startswith('resilience') for r in runs)} resilience runs, mode {args.mode}, "
          f"{args.jobs} at a time -> {root}",
          flush=True)
    failed = 0
    for stage in ("train", "evaluation", "resilience"):
        stage_runs = [r for r in runs if r.stage.split("-")[0] == stage]
        if args.stage not in (stage, "all") or runner.stopping or not stage_runs:
            continue
        print(f"[experiments] stage {stage}", flush=True)
        failed += runner.run_stage(stage_runs)
        if failed:
            break  # evaluation and resilience need every trained policy
    if runner.stopping:
        return 130
    if failed:
        print(f"[experiments] {failed} run(s) failed; the others are kept (run again to retry)",
              file=sys.stderr)
        return 1
    if args.stage != "all":
        return 0
    if not post_process(root, plan, "all"):
        print("[experiments] the runs are complete, but the figures or claims failed", file=sys.stderr)
        return 1
    print(f"[experiments] done: figures in {root}/figures, claims in {root}/claims.md", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
