"""A study's run folders (deploy/study/experiments.py) read as one, and the
numbers read from them, shared by plots.py, claims.py, ablations.py and
resilience_service.py.

    study = Study("runs/quick")
    study.training["urban"]["tag-mappo"]  -> {seed: {column: np.array per episode}}
    study.traces["urban"]["kmeans"]       -> list of per-episode {column: np.array per slot}
    study.variants["evacuation-stochastic"]["urban"]["tag-mappo"] -> the same, per variant
(the plan's first resilience variant is study.traces; study.variants holds
every variant, that one included, by name)
"""
import glob
import os
import sys

import numpy as np
import yaml

from tagtools import methods, runs
from tagtools.stats import tail_mean

# Set by deploy/study/publish.py --scenario for the reports it makes from a
# view of one scenario's runs: "SCENARIO:STUDY", the study the view is of.
SCENARIO_VIEW_ENV = "TAG_SCENARIO_VIEW"


def generated_by(script, study_path):
    """How a report says which command made it: `deploy/study/<script> STUDY`,
    or, from publish.py's view of one scenario, that scenario's runs of the
    study (the view itself is a temporary folder nobody can run again)."""
    view = os.environ.get(SCENARIO_VIEW_ENV)
    if view:
        scenario, original = view.split(":", 1)
        return (f"`deploy/study/{script}` on the {scenario} runs of `{original}` "
                f"(`deploy/study/publish.py {original} DEST --scenario {scenario}`)")
    return f"`deploy/study/{script} {study_path}`"


class Study:
    def __init__(self, root):
        self.root = root
        self.training = {}   # scenario -> method -> seed -> columns
        self.traces = {}     # scenario -> method -> [episode columns]
        self.users = {}      # scenario -> method -> seed -> columns of users.csv
        for method, scenario, seed, folder, cols in self._runs("train", "metrics.csv"):
            self.training.setdefault(scenario, {}).setdefault(method, {})[seed] = cols
        self.variants = {}   # variant -> scenario -> method -> [episode columns]
        primary = self._primary_variant()
        for stage in sorted(os.path.basename(p) for p in glob.glob(os.path.join(root, "resilience*"))):
            variant = primary if stage == "resilience" else stage[len("resilience-"):]
            traces = self.variants.setdefault(variant, {})
            for method, scenario, seed, folder, cols in self._runs(stage, "trace.csv"):
                episodes = traces.setdefault(scenario, {}).setdefault(method, [])
                for one in runs.split_episodes(cols):
                    one["seed"] = seed
                    episodes.append(one)
                upath = os.path.join(folder, "users.csv")
                if stage == "resilience" and os.path.exists(upath):
                    self.users.setdefault(scenario, {}).setdefault(method, {})[seed] = \
                        runs.read_columns(upath)
        self.traces = self.variants.get(primary, {})

    def _primary_variant(self):
        """The name of the variant in resilience/ (the plan's first), from plan.yaml."""
        try:
            with open(os.path.join(self.root, "plan.yaml")) as f:
                res = (yaml.safe_load(f) or {}).get("resilience", {})
            return res.get("variants", [f"{res.get('phase', 'standard')}-greedy"])[0]
        except (OSError, yaml.YAMLError, AttributeError, IndexError):
            return "standard-greedy"

    def _runs(self, stage, filename):
        """(method, scenario, seed, folder, columns) of every run of `stage` with data."""
        for folder in sorted(glob.glob(os.path.join(self.root, stage, "*"))):
            path = os.path.join(folder, filename)
            if not os.path.exists(path):
                continue
            cols = runs.read_columns(path)
            if cols:
                yield (*runs.parse_run_name(folder), folder, cols)

    def scenarios(self, data):
        return [s for s in methods.SCENARIO_ORDER if s in data]

    @staticmethod
    def methods(by_method):
        """The methods present, the paper's first, then a plan's arms by name."""
        return methods.ordered(by_method)

    def phase_boundaries(self, scenario):
        """First episode of the merging and evacuation phases, from the phase column."""
        out = {}
        for by_seed in self.training.get(scenario, {}).values():
            for cols in by_seed.values():
                for name in ("merging", "evacuation"):
                    if name in cols["phase"] and name not in out:
                        out[name] = int(cols["episode"][cols["phase"].index(name)])
        return out


def episode_recovery(e):
    """One resilience episode's numbers (f: its failure slot, T: its slots):
      handoffs, ee                  over the whole episode
      share    mean coverage over [f+11, f+15] / the pre-failure coverage (mean over [f-10, f))
      dip      lowest coverage over [f, f+5) / the pre-failure coverage
      to90     first s >= f whose 5-slot mean coverage [s, s+5) is >= 0.9 x pre-failure, minus f
      coverage_after  mean coverage over [f, f+30)
      jain_before, jain_after   mean Jain index over [f-30, f) and [T-30, T)
    The recovery numbers are absent when the episode has no failure with 10 slots
    before and 16 after it, or no coverage before it."""
    out = {"handoffs": float(np.sum(e["handoffs"])),
           "ee": float(np.mean(e["energy_efficiency_bps_per_w"]))}
    f = runs.failure_slot(e)
    cov, jain, slots = e["coverage"], e["jain"], e["slot"]
    if f is None or f < 10 or f + 16 > len(cov):
        return out
    i = int(np.nonzero(slots == f)[0][0])
    pre = float(np.mean(cov[i - 10:i]))
    if pre <= 0:
        return out
    t90 = next((s - i for s in range(i, len(cov) - 4) if np.mean(cov[s:s + 5]) >= 0.9 * pre),
               len(cov) - i)
    out.update(share=float(np.mean(cov[i + 11:i + 16])) / pre,
               dip=float(np.min(cov[i:i + 5])) / pre, to90=float(t90),
               coverage_after=float(np.mean(cov[i:i + 30])),
               jain_before=float(np.mean(jain[max(0, i - 30):i])),
               jain_after=float(np.mean(jain[-30:])))
    return out


def open_study(path, tool):
    """The Study at `path`, or exits 2 with an error naming what is missing."""
    if not os.path.isdir(path):
        print(f"{tool}: error: no study folder '{path}'", file=sys.stderr)
        sys.exit(2)
    study = Study(path)
    if not study.training and not study.traces:
        print(f"{tool}: error: '{path}' holds no train/*/metrics.csv nor resilience/*/trace.csv",
              file=sys.stderr)
        sys.exit(2)
    return study


def end_of_training(study, scenario, method, column):
    """{seed: the mean of `column` over the last 20 % of that seed's episodes}."""
    return {seed: tail_mean(cols[column])
            for seed, cols in study.training.get(scenario, {}).get(method, {}).items()
            if column in cols}


def recovery(traces, scenario, method, key):
    """{(seed, episode): the episode's `key`} (episode_recovery), or for
    'jain_rise' the episode's Jain after - before."""
    out = {}
    for e in traces.get(scenario, {}).get(method, []):
        n = episode_recovery(e)
        value = n["jain_after"] - n["jain_before"] if key == "jain_rise" and "jain_after" in n \
            else n.get(key)
        if value is not None:
            out[(e["seed"], int(e["episode"][0]))] = value
    return out


def write_report(lines, out):
    """Writes a Markdown report atomically and prints it."""
    with open(out + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(out + ".tmp", out)
    print("\n".join(lines))
    print(f"\nwrote {out}")
