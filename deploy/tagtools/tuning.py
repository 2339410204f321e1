"""Hyperparameter search on equal budgets (deploy/study/experiments.py tune PLAN).

For each learning method of a tune plan, an Optuna study in one SQLite file
(<runs>/<plan>/optuna.db, so a killed search resumes and a second command
adds trials), with the same budget in episodes for every method:
successive halving (Optuna's SuccessiveHalvingPruner) over rungs at
min_episodes x reduction_factor^i up to `episodes`.  A trial trains one run
per tuning seed on the schedule of `episodes` (tag_learn train --stop-at
<rung>: a promoted trial goes on from its checkpoint exactly), and at each
rung its policy is evaluated greedily on the evaluation seeds
(tagtools/evaluation.py), in every phase, without and with a failure.

The objective is the mean greedy evaluation reward over the three phases and
both failure settings (and the tuning seeds): the reward is what training
maximises, and averaging the phases keeps a setting that only fits the
phase trained last from winning.

The two MAPPO variants share one search space, and so does an arm of the
plan (a MAPPO method with fixed settings of its own, its critic's variant
say: they follow the searched ones on the command line); QMIX has its own.  Table II
(the defaults) and the `quick` plan's settings are enqueued as the first
trials of the MAPPO searches (then a plan's enqueue_mappo points), QMIX's
defaults first in its own.
"""
import math
import os
import subprocess

from tagtools import evaluation
from tagtools.fleets import fleet_size, simulator_flags
from tagtools.runs import read_rows, run_name

EPISODE_SLOTS = 200  # T of the paper's scenarios


# GAE lambda's range: [0.8, 1] in the first search (2026-12-17), whose best
# (0.82) lay at its lower edge; widened to [0.5, 1] for the trials after it
# (Optuna takes a parameter's range per trial, so one study holds both).
GAE_LAMBDA_RANGE = (0.5, 1.0)


def mappo_space(trial, envs, uavs=4):
    """The MAPPO search space for updates of `envs` episodes of `uavs` agents;
    returns --ppo key=value settings (a number of minibatches becomes a
    minibatch size: T x uavs x envs agent-slots an update, split in that many)."""
    minibatches = trial.suggest_int("minibatches", 1, 25)
    schedule = trial.suggest_categorical("entropy_schedule", ["constant", "annealed"])
    start = trial.suggest_float("entropy_start", 0.0, 0.1)
    end = start if schedule == "constant" else start * trial.suggest_float("entropy_end_share", 0.0, 1.0)
    return [f"actor_lr={trial.suggest_float('actor_lr', 1e-5, 3e-3, log=True):.6g}",
            f"critic_lr={trial.suggest_float('critic_lr', 1e-5, 3e-3, log=True):.6g}",
            f"anneal_lr={'true' if trial.suggest_categorical('anneal_lr', [True, False]) else 'false'}",
            f"entropy_start={start:.6g}", f"entropy_end={end:.6g}",
            f"epochs={trial.suggest_int('epochs', 1, 15)}",
            f"minibatch={math.ceil(EPISODE_SLOTS * uavs * envs / minibatches)}",
            f"gae_lambda={trial.suggest_float('gae_lambda', *GAE_LAMBDA_RANGE):.6g}",
            f"huber_delta={trial.suggest_float('huber_delta', 0.5, 10.0, log=True):.6g}"]


def qmix_space(trial):
    """QMIX's search space; returns --qmix key=value settings (it has no
    learning-rate annealing to search)."""
    return [f"lr={trial.suggest_float('lr', 1e-5, 3e-3, log=True):.6g}",
            f"epsilon_start={trial.suggest_float('epsilon_start', 0.2, 1.0):.6g}",
            f"epsilon_end={trial.suggest_float('epsilon_end', 0.0, 0.1):.6g}",
            f"epsilon_anneal_share={trial.suggest_float('epsilon_anneal_share', 0.05, 0.8):.6g}",
            f"target_tau={trial.suggest_float('target_tau', 1e-3, 0.1, log=True):.6g}",
            f"replay_episodes={trial.suggest_int('replay_episodes', 16, 512, log=True)}",
            f"gradient_steps={trial.suggest_int('gradient_steps', 8, 200, log=True)}"]


# Trials enqueued first: the paper's Table II (the defaults) and `quick`; a
# plan's `tune: {enqueue_mappo: [...]}` adds points after them (the settings
# tuned at another fleet size, say, to score them on this search's budget).
MAPPO_ENQUEUED = [
    {"actor_lr": 1e-4, "critic_lr": 5e-4, "anneal_lr": True, "entropy_schedule": "annealed",
     "entropy_start": 0.1, "entropy_end_share": 0.1, "epochs": 10, "minibatches": 25,
     "gae_lambda": 0.95, "huber_delta": 2.0},
    {"actor_lr": 1e-3, "critic_lr": 5e-4, "anneal_lr": True, "entropy_schedule": "annealed",
     "entropy_start": 0.01, "entropy_end_share": 0.1, "epochs": 10, "minibatches": 25,
     "gae_lambda": 0.95, "huber_delta": 2.0},
]


# QMIX's defaults (services/learner/qmix/qmix_config.h).
QMIX_ENQUEUED = {"lr": 5e-4, "epsilon_start": 1.0, "epsilon_end": 0.05, "epsilon_anneal_share": 0.4,
                 "target_tau": 0.01, "replay_episodes": 64, "gradient_steps": 100}


def rungs(tune):
    """The episodes of each rung: min x factor^i, the last the full budget."""
    out, r = [], tune["min_episodes"]
    while r < tune["episodes"]:
        out.append(r)
        r *= tune["reduction_factor"]
    return out + [tune["episodes"]]


class Trainer:
    """Runs and evaluates the trials of one method of a tune plan."""

    def __init__(self, plan, root, bin_dir, method):
        self.plan, self.root, self.bin_dir, self.method = plan, root, bin_dir, method
        self.tune = plan["tune"]
        self.ev = plan["evaluation"]
        arm = plan.get("arms", {}).get(method)
        # An arm trains its method with its own settings after the searched ones.
        self.base = arm["method"] if arm else method
        self.fixed = list(arm["ppo"]) if arm else []

    def folder(self, trial_number, seed):
        return os.path.join(self.root, "trials", self.method, f"trial{trial_number:03d}",
                            run_name(self.method, self.tune["scenario"], seed))

    def settings(self, trial):
        if self.base == "qmix":
            return qmix_space(trial)
        return mappo_space(trial, self.plan["envs"], fleet_size(self.plan.get("config"), self.plan["set"]))

    def train_command(self, folder, seed, settings, stop_at):
        flag = "--qmix" if self.base == "qmix" else "--ppo"
        cmd = [os.path.join(self.bin_dir, "services", "learner", "tag_learn"), "train",
               "--method", self.base, "--preset", self.plan.get("preset", "tuned"),
               "--scenario", self.tune["scenario"],
               "--episodes", str(self.tune["episodes"]), "--stop-at", str(stop_at),
               "--envs", str(self.plan["envs"]), "--seed", str(seed), "--run-dir", folder,
               "--snapshots", "0", "--quiet"]
        return cmd + simulator_flags(self.plan) + sum(([flag, s] for s in settings + self.fixed), [])

    def train_all_seeds(self, trial_number, settings, stop_at, log):
        """Trains the trial's run of every tuning seed up to `stop_at`, the
        seeds at once (one process each: the search itself runs one trial at
        a time, so its storage sees no concurrent trials)."""
        procs = []
        for seed in self.tune["seeds"]:
            folder = self.folder(trial_number, seed)
            os.makedirs(folder, exist_ok=True)
            procs.append(subprocess.Popen(self.train_command(folder, seed, settings, stop_at),
                                          stdout=log, stderr=subprocess.STDOUT))
        codes = [p.wait() for p in procs]
        for seed, code in zip(self.tune["seeds"], codes):
            if code != 0:
                raise subprocess.CalledProcessError(code, f"tag_learn train (seed {seed})")

    def evaluate(self, folder, seed, trained, log):
        """Mean greedy evaluation reward (and coverage) of the run's policy now."""
        envsim = os.path.join(self.bin_dir, "services", "envsim", "envsim")
        sets = ["--scenario", self.tune["scenario"]] + simulator_flags(self.plan)
        rewards, coverages = [], []
        for name, cmd in evaluation.runs_of_one_policy(
                self.ev, envsim, sets, seed, self.base, os.path.join(folder, "policy.tagw"),
                trained=trained):
            out = os.path.join(folder, "evaluation", name)
            subprocess.run(cmd + ["--run-dir", out], check=True, stdout=log, stderr=subprocess.STDOUT)
            rows = read_rows(os.path.join(out, "metrics.csv"))
            rewards.append(sum(float(r["reward"]) for r in rows) / len(rows))
            coverages.append(sum(float(r["coverage"]) for r in rows) / len(rows))
        return sum(rewards) / len(rewards), sum(coverages) / len(coverages)

    def objective(self, trial):
        import optuna
        settings = self.settings(trial)
        trial.set_user_attr("settings", settings)
        value = None
        log_path = os.path.join(self.root, "trials", self.method, f"trial{trial.number:03d}",
                                "trial.log")
        os.makedirs(os.path.dirname(log_path), exist_ok=True)
        for rung in rungs(self.tune):
            with open(log_path, "a") as log:
                self.train_all_seeds(trial.number, settings, rung, log)
                results = [self.evaluate(self.folder(trial.number, seed), seed, rung, log)
                           for seed in self.tune["seeds"]]
            value = sum(r[0] for r in results) / len(results)
            trial.set_user_attr(f"coverage_{rung}", sum(r[1] for r in results) / len(results))
            trial.report(value, rung)
            if rung != self.tune["episodes"] and trial.should_prune():
                raise optuna.TrialPruned()
        return value


def parse_probes(probes):
    """--probe KEY=VALUE strings as (key, number) pairs; raises ValueError
    naming a malformed one."""
    out = []
    for p in probes or []:
        key, eq, value = p.partition("=")
        try:
            if not eq or not key:
                raise ValueError
            out.append((key, float(value)))
        except ValueError:
            raise ValueError(f"--probe '{p}' is not KEY=NUMBER (a parameter of the search, "
                             "e.g. gae_lambda=0.6)") from None
    return out


def enqueue_probes(study, probes):
    """Enqueues the study's best completed trial again with each probe's
    parameter changed (KEY, value): a look along one parameter from the best
    point, e.g. past the edge of the range the best was found at.  Once each
    (a resumed command does not enqueue them again); raises ValueError when
    the study has no completed trial or the key is not one of its parameters."""
    import optuna
    done = [t for t in study.trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not done:
        raise ValueError(f"{study.study_name}: no completed trial to probe from")
    best = max(done, key=lambda t: t.value)
    for key, value in probes:
        if key not in best.params:
            raise ValueError(f"{study.study_name}: --probe key '{key}' is not a parameter of "
                             f"its best trial ({', '.join(sorted(best.params))})")
        study.enqueue_trial(dict(best.params, **{key: value}), skip_if_exists=True)


def run_search(plan, root, bin_dir, method, trials, probes=()):
    """Runs the method's search (creating it the first time) until it holds
    `trials` trials that completed or were pruned, one trial at a time (its
    tuning seeds train at once); `probes` (key, value) are enqueued first
    (enqueue_probes).  Returns the Optuna study."""
    import optuna
    tune = plan["tune"]
    os.makedirs(root, exist_ok=True)
    storage = f"sqlite:///{os.path.join(root, 'optuna.db')}"
    pruner = optuna.pruners.SuccessiveHalvingPruner(
        min_resource=tune["min_episodes"], reduction_factor=tune["reduction_factor"])
    study = optuna.create_study(study_name=method, storage=storage, direction="maximize",
                                sampler=optuna.samplers.TPESampler(seed=tune["sampler_seed"]),
                                pruner=pruner, load_if_exists=True)
    if not study.trials and method != "qmix":
        for params in MAPPO_ENQUEUED + tune["enqueue_mappo"]:
            study.enqueue_trial(params)
    elif not study.trials:
        study.enqueue_trial(QMIX_ENQUEUED)
    # A trial cut off by a kill stays RUNNING in the database: mark it failed
    # (it does not count against the budget; trial numbers are never reused,
    # so the next trial trains in a folder of its own).
    for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
        study.tell(t.number, state=optuna.trial.TrialState.FAIL)
    if probes:
        enqueue_probes(study, probes)
    counted = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)
    objective = Trainer(plan, root, bin_dir, method).objective
    # A failed trial (a crash, a kill) does not count against the budget; the
    # next trial samples anew.  A search that only fails stops after as many
    # failures as trials, naming them in the log.
    failures = 0
    while len(study.get_trials(deepcopy=False, states=counted)) < trials and failures < trials:
        study.optimize(objective, n_trials=1, catch=(Exception,))
        if study.trials[-1].state == optuna.trial.TrialState.FAIL:
            failures += 1
    return study


TUNE_DEFAULTS = {"scenario": "urban", "seeds": [101], "episodes": 1440, "min_episodes": 480,
                 "reduction_factor": 3, "trials": 12, "methods": ["tag-mappo", "mlp-mappo", "qmix"],
                 "sampler_seed": 0, "learns_coverage": 0.5, "enqueue_mappo": []}


class _PointCheck:
    """Stands in for an Optuna trial in mappo_space: answers each suggestion
    with the point's value, notes a value the space would not take (and
    answers with one it would, so the space runs on), and what it asked."""

    def __init__(self, point):
        self.point, self.asked, self.problems = point, set(), []

    def _answer(self, name, valid, what, fallback):
        self.asked.add(name)
        if name in self.point:
            if valid(self.point[name]):
                return self.point[name]
            self.problems.append(f"{name}={self.point[name]!r} is not {what}")
        return fallback

    def suggest_float(self, name, low, high, log=False):
        return self._answer(name, lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)
                            and low <= v <= high, f"a number in [{low:g}, {high:g}]", low)

    def suggest_int(self, name, low, high):
        return self._answer(name, lambda v: isinstance(v, int) and not isinstance(v, bool)
                            and low <= v <= high, f"an integer in [{low}, {high}]", low)

    def suggest_categorical(self, name, choices):
        return self._answer(name, lambda v: v in choices, f"one of {choices}", choices[0])


def check_mappo_point(i, point):
    """Raises ValueError unless `point` (enqueue_mappo's entry i) is a point of
    mappo_space: every parameter it asks for, no other, each in its range
    (Optuna would sample in place of a value outside it)."""
    if not isinstance(point, dict):
        raise ValueError(f"tune enqueue_mappo[{i}] must be a mapping of search parameters")
    check = _PointCheck(point)
    mappo_space(check, envs=1)
    missing, unknown = sorted(check.asked - set(point)), sorted(set(point) - check.asked)
    problems = ([f"missing {missing}"] if missing else []) + \
        ([f"unknown {unknown}"] if unknown else []) + check.problems
    if problems:
        raise ValueError(f"tune enqueue_mappo[{i}]: " + "; ".join(problems)
                         + f" (a point of the MAPPO search: {sorted(check.asked)})")


def tune_settings(value, learned):
    """A plan's `tune:` mapping over the defaults; raises ValueError naming a bad key."""
    t = dict(TUNE_DEFAULTS)
    if not isinstance(value, dict):
        raise ValueError("'tune' must be a mapping")
    unknown = set(value) - set(TUNE_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown tune key(s) {sorted(unknown)}; known: {sorted(TUNE_DEFAULTS)}")
    t.update(value)
    bad = [m for m in t["methods"] if m not in learned]
    if bad or not t["methods"]:
        raise ValueError(f"tune methods {bad or '[]'} not among {list(learned)}")
    for key in ("episodes", "min_episodes", "reduction_factor", "trials"):
        if not isinstance(t[key], int) or t[key] < 1:
            raise ValueError(f"tune {key} must be a positive integer")
    if t["min_episodes"] > t["episodes"] or t["reduction_factor"] < 2:
        raise ValueError("tune needs min_episodes <= episodes and reduction_factor >= 2")
    if not t["seeds"] or not all(isinstance(s, int) and s >= 0 for s in t["seeds"]):
        raise ValueError("tune seeds must be a non-empty list of non-negative integers")
    if not isinstance(t["enqueue_mappo"], list):
        raise ValueError("tune enqueue_mappo must be a list of points of the MAPPO search")
    for i, point in enumerate(t["enqueue_mappo"]):
        check_mappo_point(i, point)
    return t


def write_results(root, plan, studies):
    """trials.csv, tuned.yaml, summary.md and Optuna's figures of every
    method's search, into `root`."""
    import optuna
    import yaml
    from optuna.visualization import matplotlib as ovm
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from tagtools.tables import markdown_table
    import csv
    import numpy as np
    tune = plan["tune"]
    last = tune["episodes"]
    keys = sorted({k for s in studies.values() for t in s.trials for k in t.params})
    with open(os.path.join(root, "trials.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["method", "trial", "state", "value", "last_rung", "coverage_at_last_rung",
                    "settings"] + keys)
        for method, s in studies.items():
            for t in s.trials:
                reached = max(t.intermediate_values) if t.intermediate_values else 0
                w.writerow([method, t.number, t.state.name,
                            f"{t.value:.6g}" if t.value is not None else
                            (f"{t.intermediate_values[reached]:.6g}" if reached else ""),
                            reached, f"{t.user_attrs.get(f'coverage_{reached}', float('nan')):.4g}",
                            " ".join(t.user_attrs.get("settings", []))]
                           + [t.params.get(k, "") for k in keys])
    tuned, lines = {}, ["# Hyperparameter search on equal budgets", "",
                        f"Plan `{plan['name']}`: {tune['scenario']}, tuning seeds {tune['seeds']} "
                        f"(disjoint from the final comparison's), {tune['trials']} trials a method, "
                        f"successive halving from {tune['min_episodes']} episodes by a factor "
                        f"{tune['reduction_factor']} up to {last}; the objective is the mean greedy "
                        "evaluation reward over the three phases, without and with a failure "
                        "(deploy/tagtools/tuning.py).", ""]
    rows = []
    for method, s in studies.items():
        done = [t for t in s.trials if t.state == optuna.trial.TrialState.COMPLETE]
        first = [t.intermediate_values.get(tune["min_episodes"]) for t in s.trials
                 if tune["min_episodes"] in t.intermediate_values]
        cov_first = [t.user_attrs.get(f"coverage_{tune['min_episodes']}") for t in s.trials
                     if f"coverage_{tune['min_episodes']}" in t.user_attrs]
        learns = sum(c >= tune["learns_coverage"] for c in cov_first)
        best = max(done, key=lambda t: t.value) if done else None
        if best:
            tuned[method] = best.user_attrs["settings"]
        q = np.percentile(first, [0, 25, 50, 75, 100]) if first else [float("nan")] * 5
        rows.append([method, len(s.trials), len(done), f"{best.value:.2f}" if best else "n/a",
                     " / ".join(f"{v:.1f}" for v in q),
                     f"{learns} of {len(cov_first)}"])
        for name, fig in (("history", ovm.plot_optimization_history),
                          ("importance", ovm.plot_param_importances)):
            try:
                ax = fig(s)
                ax.figure.set_size_inches(8, 5)
                ax.figure.tight_layout()
                ax.figure.savefig(os.path.join(root, f"{method}_{name}.png"), dpi=110)
                plt.close(ax.figure)
            except Exception as e:  # too few trials for importances, say
                lines.append(f"({method}: no {name} figure: {e})")
    lines += markdown_table(["method", "trials", "complete (reached the last rung)",
                             "best objective", "objective at the first rung: min / q1 / median / q3 / max",
                             f"trials whose greedy coverage at the first rung is >= {tune['learns_coverage']}"],
                            rows)
    lines += ["", "Best settings (the final comparison's plan takes these):", "", "```yaml"]
    lines += yaml.safe_dump(tuned, sort_keys=True).splitlines() + ["```"]
    with open(os.path.join(root, "tuned.yaml"), "w") as f:
        yaml.safe_dump(tuned, f, sort_keys=True)
    with open(os.path.join(root, "summary.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
