"""Greedy evaluation apart from training: every method's policy (or built-in
controller) flown by `envsim run` on fixed evaluation seeds, in each
mobility phase, without and with a failure, at evaluation points through
training (the policies/policy-<episodes>.tagw a training run keeps) and at
its end.

The protocol (a plan's `evaluation:` settings, these defaults):
  episodes     4 per (point, phase, failure)
  slots        200 per episode
  seed_offset  100000: evaluation seed = training seed + offset, never a
               training seed of a plan (those are small)
  phases       standard, merging, evacuation
  failures     none: no failure; one: one random UAV fails at a random slot in
               the middle half of the episode ([50, 150] of 200 slots) in every
               episode (failure.mode=random, probability 1)
  failure_set  [] or simulator settings (key=value) added to the runs with
               failures after the plan's own, so that plans trained with other
               failure shares are flown on the same failures (the attribution
               study: [failure.share=0.5, failure.staggered=true])
  trace_failures  false, or true: the runs with failures keep their trace.csv
               (per slot: coverage, Jain's index, alive UAVs...), the source of
               the per-slot resilience data (deploy/study/attribution.py)
  points       all (every evaluation point) or final (the end of training)
  fleets       {} or {name: config}: the final policies flown zero-shot at
               other fleets as well (a simulator YAML of the repository, e.g.
               deploy/configs/fleets/k12.yaml, in place of the plan's
               config), as the scenario <scenario>@<name>; only what can fly
               another fleet size: the built-in controllers and MAPPO with
               the attention actor at any size, the others at the training
               fleet's uav.count only (an MLP actor's and QMIX's weights are
               sized for the training fleet: marked so in the tables)
Greedy means the most probable action for MAPPO and the argmax Q for QMIX
(epsilon = 0), as an actor in evaluation acts.
"""
import os
import re

from tagtools import runs
from tagtools.methods import BASELINES, LEARNED, MAPPO, PHASES
from tagtools.runs import parse_run_name, read_rows

DEFAULTS = {"episodes": 4, "slots": 200, "seed_offset": 100000, "phases": list(PHASES),
            "failures": ["none", "one"], "points": "all", "snapshots": 10, "fleets": {},
            "failure_set": [], "trace_failures": False}
FLEET_MARK = "@"  # <scenario>@<fleet>: a scenario flown at another fleet (zero-shot)
CANNOT_FLY = "cannot fly (weights sized for the training fleet)"
KEYS = set(DEFAULTS)
FAILURES = ("none", "one")


def flies_fleet(method, arch, trained_uavs, fleet_uavs):
    """Whether a method's policy trained on a fleet of `trained_uavs` UAVs
    (uav.count) flies one of `fleet_uavs`: the built-in controllers and MAPPO
    with the attention actor fly any size (one encoder for every neighbour,
    attention pooling any number of them); an MLP actor's first layer and
    QMIX's networks are as wide as the training fleet's observation, so they
    fly only a fleet of the same uav.count."""
    return (method in BASELINES or (method in MAPPO and arch == "attention")
            or trained_uavs == fleet_uavs)


def split_fleet(scenario):
    """(scenario, fleet or None) of a scenario label <scenario>[@<fleet>]."""
    base, mark, fleet = scenario.partition(FLEET_MARK)
    return base, (fleet if mark else None)


def failure_settings(failure, slots):
    """The simulator settings of a failure setting for episodes of `slots` slots."""
    if failure == "none":  # a plan's staggered failures need a window: none here
        return ["--set", "failure.mode=none", "--set", "failure.staggered=false"]
    return ["--set", "failure.mode=random", "--set", "failure.probability=1",
            "--set", f"failure.earliest_slot={slots // 4}",
            "--set", f"failure.latest_slot={3 * slots // 4}"]
# The per-episode numbers an evaluation reports (metrics.csv columns).
METRICS = ("reward", "coverage", "jain", "handoffs", "energy_efficiency_bps_per_w")


def settings(plan_value):
    """The evaluation settings of a plan (its `evaluation:` mapping over the
    defaults); raises ValueError naming a bad key or value."""
    ev = dict(DEFAULTS)
    if plan_value is None:
        return ev
    if not isinstance(plan_value, dict):
        raise ValueError("'evaluation' must be a mapping")
    unknown = set(plan_value) - KEYS
    if unknown:
        raise ValueError(f"unknown evaluation key(s) {sorted(unknown)}; known: {sorted(KEYS)}")
    ev.update(plan_value)
    for key in ("episodes", "slots", "snapshots"):
        if not isinstance(ev[key], int) or ev[key] < (0 if key == "snapshots" else 1):
            raise ValueError(f"evaluation {key} must be a positive integer")
    if not isinstance(ev["seed_offset"], int) or ev["seed_offset"] < 0:
        raise ValueError("evaluation seed_offset must be a non-negative integer")
    bad = [p for p in ev["phases"] if p not in PHASES]
    if bad or not ev["phases"]:
        raise ValueError(f"evaluation phases {bad or '[]'} not among {list(PHASES)}")
    bad = [f for f in ev["failures"] if f not in FAILURES]
    if bad or not ev["failures"]:
        raise ValueError(f"evaluation failures {bad or '[]'} not among {list(FAILURES)}")
    if not isinstance(ev["failure_set"], list) or not all(
            isinstance(x, str) and re.fullmatch(r"[a-z_]+\.[a-z_]+=\S+", x) for x in ev["failure_set"]):
        raise ValueError("evaluation failure_set must be a list of simulator settings key=value, "
                         "e.g. [failure.share=0.5, failure.staggered=true]")
    if not isinstance(ev["trace_failures"], bool):
        raise ValueError("evaluation trace_failures must be true or false")
    if ev["points"] not in ("all", "final"):
        raise ValueError("evaluation points must be 'all' or 'final'")
    if not isinstance(ev["fleets"], dict) or not all(
            isinstance(k, str) and re.fullmatch(r"[a-z0-9_]+", k) and isinstance(v, str)
            for k, v in ev["fleets"].items()):
        raise ValueError("evaluation fleets must map names of lower-case letters, digits and _ "
                         "to simulator YAML files, e.g. {k12: deploy/configs/fleets/k12.yaml}")
    return ev


def points(episodes, envs, snapshots):
    """The episodes at which a run of `episodes` (E = `envs` a update) keeps a
    policy: the first update's end at or past ceil(j * episodes / snapshots),
    j = 1..snapshots (services/learner/run/run_book.cc), the last the end."""
    out = []
    for j in range(1, snapshots + 1):
        point = -(-j * episodes // snapshots)
        done = -(-point // envs) * envs
        done = min(done, -(-episodes // envs) * envs)
        if done not in out:
            out.append(done)
    return out


def runs_of_one_policy(ev, envsim, scenario_sets, seed, method, policy=None, policy_arch="mlp",
                       trained=0):
    """(name, cmd) of each evaluation run of one policy file (or of built-in
    controller `method` when `policy` is None): every phase x failure."""
    out = []
    for phase in ev["phases"]:
        for failure in ev["failures"]:
            name = f"ep{trained}-{phase}-{failure}"
            # The evaluation's episode length after the plan's settings: a
            # plan's own episode.slots must not cut its evaluation episodes.
            trace = failure != "none" and ev.get("trace_failures", False)
            cmd = [envsim, "run", "--quiet"] + ([] if trace else ["--no-trace"]) + [
                   "--episodes", str(ev["episodes"]),
                   "--seed", str(seed + ev["seed_offset"]), "--phase", phase] + scenario_sets + \
                ["--set", f"episode.slots={ev['slots']}"] + failure_settings(failure, ev["slots"])
            if failure != "none":
                cmd += sum((["--set", x] for x in ev.get("failure_set", [])), [])
            if policy:
                cmd += ["--policy", policy, "--method", method]
                if policy_arch != "mlp":
                    cmd += ["--policy-arch", policy_arch]
            else:
                cmd += ["--controller", method]
            out.append((name, cmd))
    return out


def parse_point(name):
    """(trained episodes, phase, failure) of an evaluation folder's name."""
    head, phase, failure = name.rsplit("-", 2)
    return int(head[2:]), phase, failure


def collect(study_root):
    """Every evaluation episode of a study: rows of dicts with method,
    scenario, seed, trained (episodes of training behind the policy; 0 for a
    built-in controller), phase, failure, episode and METRICS."""
    rows = []
    base = os.path.join(study_root, "evaluation")
    for run in sorted(os.listdir(base)) if os.path.isdir(base) else []:
        method, scenario, seed = parse_run_name(run)
        for point in sorted(os.listdir(os.path.join(base, run))):
            trained, phase, failure = parse_point(point)
            for r in read_rows(os.path.join(base, run, point, "metrics.csv")):
                row = {"method": method, "scenario": scenario, "seed": seed, "trained": trained,
                       "phase": phase, "failure": failure, "episode": int(r["episode"])}
                row.update({m: float(r[m]) for m in METRICS})
                rows.append(row)
    return rows


def read_csv_gz(path):
    """evaluate.py's evaluation.csv.gz (a results folder's) as collect()'s rows."""
    ints = ("seed", "trained", "episode")
    rows = runs.read_csv_gz(path)
    if not rows or any(c not in rows[0] for c in METRICS + ints):
        raise ValueError(f"{path}: not an evaluation.csv.gz of evaluate.py (columns "
                         f"{sorted(rows[0]) if rows else 'none'})")
    for line, r in enumerate(rows, start=2):
        try:
            for c in ints:
                r[c] = int(r[c])
            for m in METRICS:
                r[m] = float(r[m])
        except (TypeError, ValueError):
            raise ValueError(f"{path}: line {line}: not a number where one belongs") from None
    return rows


def final_scores(rows, metric="reward"):
    """{(method, scenario, phase, failure): {seed: mean metric over the
    evaluation episodes of the last point}}."""
    last = {}
    for r in rows:
        key = (r["method"], r["scenario"], r["seed"])
        last[key] = max(last.get(key, 0), r["trained"])
    acc = {}
    for r in rows:
        if r["trained"] != last[(r["method"], r["scenario"], r["seed"])]:
            continue
        k = (r["method"], r["scenario"], r["phase"], r["failure"])
        acc.setdefault(k, {}).setdefault(r["seed"], []).append(r[metric])
    return {k: {s: sum(v) / len(v) for s, v in by_seed.items()} for k, by_seed in acc.items()}


def phase_by_seed(final, method, scenario, phase):
    """{seed: a final_scores() metric averaged over both failure settings}
    of one method and phase (the seeds every setting has): what the paired
    per-phase differences pair."""
    per = [final.get((method, scenario, phase, f), {}) for f in DEFAULTS["failures"]]
    per = [d for d in per if d]
    seeds = set.intersection(*(set(d) for d in per)) if per else set()
    return {s: sum(d[s] for d in per) / len(per) for s in seeds}


def marl_eval_json(rows, environment="tag-uav-network"):
    """The evaluations in marl-eval's raw-data layout (instadeepai/marl-eval:
    environment -> task -> algorithm -> run -> step_k {step_count, metric:
    [per evaluation episode]} and absolute_metrics): a task is
    <scenario>-<phase>-<failure>, a run a training seed, step_k the k-th
    evaluation point, step_count its training episodes; absolute_metrics are
    the last point's (a built-in controller has one point)."""
    out = {environment: {}}
    groups = {}
    for r in rows:
        task = f"{r['scenario']}-{r['phase']}-failure_{r['failure']}"
        groups.setdefault((task, r["method"], r["seed"], r["trained"]), []).append(r)
    for (task, method, seed, trained), episodes in sorted(groups.items()):
        run = out[environment].setdefault(task, {}).setdefault(method, {}).setdefault(
            f"run_{seed}", {})
        steps = sorted({t for (t2, m2, s2, t) in groups if (t2, m2, s2) == (task, method, seed)})
        k = steps.index(trained)
        episodes = sorted(episodes, key=lambda e: e["episode"])
        step = {"step_count": trained}
        step.update({m: [e[m] for e in episodes] for m in METRICS})
        run[f"step_{k}"] = step
        if k == len(steps) - 1:
            run["absolute_metrics"] = {m: [e[m] for e in episodes] for m in METRICS}
    return out


def is_learned(method, plan):
    """Whether a plan entry flies a trained policy (a learned method or an arm)."""
    return method in LEARNED or method in plan.get("arms", {})
