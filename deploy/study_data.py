"""Reading a study's CSVs (the run folders of deploy/experiments.py), shared
by deploy/plots.py and deploy/claims.py.

    study = Study("runs/quick")
    study.training["urban"]["tag-mappo"]  -> {seed: {column: np.array per episode}}
    study.traces["urban"]["kmeans"]       -> list of per-episode {column: np.array per slot}
"""
import csv
import glob
import os
import sys

import numpy as np

METHOD_ORDER = ["tag-mappo", "mlp-mappo", "qmix", "kmeans", "hover", "random"]
METHOD_LABEL = {"tag-mappo": "TAG-MAPPO", "mlp-mappo": "MLP-MAPPO", "qmix": "QMIX (masked)",
                "kmeans": "K-Means", "hover": "Hover", "random": "Random"}
SCENARIO_ORDER = ["urban", "suburban", "rural"]
NUMERIC_SKIP = {"method", "scenario", "phase"}


def read_csv(path):
    """Columns of a CSV as numpy arrays (text columns stay lists of strings)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return {}
    out = {}
    for key in rows[0]:
        vals = [r[key] for r in rows]
        if key in NUMERIC_SKIP:
            out[key] = vals
        else:
            try:
                out[key] = np.array([float(v) for v in vals])
            except ValueError:
                out[key] = vals
    return out


def _split_run_name(folder):
    # <method>-<scenario>-s<seed>; methods may hold dashes.
    base = os.path.basename(folder)
    head, seed = base.rsplit("-s", 1)
    method, scenario = head.rsplit("-", 1)
    return method, scenario, int(seed)


class Study:
    def __init__(self, root):
        self.root = root
        self.training = {}   # scenario -> method -> seed -> columns
        self.traces = {}     # scenario -> method -> [episode columns]
        self.users = {}      # scenario -> method -> seed -> columns of users.csv
        for method, scenario, seed, folder, cols in self._runs("train", "metrics.csv"):
            self.training.setdefault(scenario, {}).setdefault(method, {})[seed] = cols
        for method, scenario, seed, folder, cols in self._runs("resilience", "trace.csv"):
            episodes = self.traces.setdefault(scenario, {}).setdefault(method, [])
            for ep in np.unique(cols["episode"]):
                sel = cols["episode"] == ep
                one = {k: (v[sel] if isinstance(v, np.ndarray) else
                           [x for x, s in zip(v, sel) if s]) for k, v in cols.items()}
                one["seed"] = seed
                episodes.append(one)
            upath = os.path.join(folder, "users.csv")
            if os.path.exists(upath):
                self.users.setdefault(scenario, {}).setdefault(method, {})[seed] = read_csv(upath)

    def _runs(self, stage, filename):
        """(method, scenario, seed, folder, columns) of every run of `stage` with data."""
        for folder in sorted(glob.glob(os.path.join(self.root, stage, "*"))):
            path = os.path.join(folder, filename)
            if not os.path.exists(path):
                continue
            cols = read_csv(path)
            if cols:
                yield (*_split_run_name(folder), folder, cols)

    def scenarios(self, data):
        return [s for s in SCENARIO_ORDER if s in data]

    @staticmethod
    def methods(by_method):
        return [m for m in METHOD_ORDER if m in by_method]

    def phase_boundaries(self, scenario):
        """First episode of the merging and evacuation phases, from the phase column."""
        out = {}
        for runs in self.training.get(scenario, {}).values():
            for cols in runs.values():
                for name in ("merging", "evacuation"):
                    if name in cols["phase"] and name not in out:
                        out[name] = int(cols["episode"][cols["phase"].index(name)])
        return out

    def failure_slot(self, episode):
        """The slot at which a UAV failed in a resilience episode (alive count drops)."""
        alive = episode["alive_uavs"]
        drops = np.nonzero(alive < alive[0])[0]
        return int(episode["slot"][drops[0]]) if len(drops) else None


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


def t_quantile_975(n):
    """Two-sided 95% Student-t quantile for n samples (n - 1 degrees of freedom)."""
    table = {2: 12.706, 3: 4.303, 4: 3.182, 5: 2.776, 6: 2.571, 7: 2.447, 8: 2.365, 9: 2.306,
             10: 2.262, 11: 2.228, 16: 2.131, 21: 2.086, 31: 2.042}
    if n < 2:
        return float("nan")
    best = max(k for k in table if k <= n)
    return table[best] if n <= 31 else 1.96


def smooth(x, window):
    """Trailing moving average (the first values average what there is)."""
    if window <= 1:
        return np.asarray(x, dtype=float)
    c = np.cumsum(np.insert(np.asarray(x, dtype=float), 0, 0.0))
    out = np.empty(len(x))
    for i in range(len(x)):
        lo = max(0, i + 1 - window)
        out[i] = (c[i + 1] - c[lo]) / (i + 1 - lo)
    return out


def mean_and_ci(series_by_seed):
    """Per-index mean and 95% CI half-width over seeds (arrays cut to the shortest)."""
    arrays = [np.asarray(s, dtype=float) for s in series_by_seed]
    n = min(len(a) for a in arrays)
    stack = np.vstack([a[:n] for a in arrays])
    mean = stack.mean(axis=0)
    if stack.shape[0] < 2:
        return mean, np.zeros(n)
    half = t_quantile_975(stack.shape[0]) * stack.std(axis=0, ddof=1) / np.sqrt(stack.shape[0])
    return mean, half
