"""Reading a study's CSVs (the run folders of deploy/experiments.py), shared
by deploy/plots.py and deploy/claims.py.

    study = Study("runs/quick")
    study.training["urban"]["tag-mappo"]  -> {seed: {column: np.array per episode}}
    study.traces["urban"]["kmeans"]       -> list of per-episode {column: np.array per slot}
    study.variants["evacuation-stochastic"]["urban"]["tag-mappo"] -> the same, per variant
(the plan's first resilience variant is study.traces; study.variants holds
every variant, that one included, by name)
"""
import csv
import glob
import os
import sys

import numpy as np
import yaml
from scipy import stats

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
        self.variants = {}   # variant -> scenario -> method -> [episode columns]
        primary = self._primary_variant()
        for stage in sorted(os.path.basename(p) for p in glob.glob(os.path.join(root, "resilience*"))):
            variant = primary if stage == "resilience" else stage[len("resilience-"):]
            traces = self.variants.setdefault(variant, {})
            for method, scenario, seed, folder, cols in self._runs(stage, "trace.csv"):
                episodes = traces.setdefault(scenario, {}).setdefault(method, [])
                for ep in np.unique(cols["episode"]):
                    sel = cols["episode"] == ep
                    one = {k: (v[sel] if isinstance(v, np.ndarray) else
                               [x for x, s in zip(v, sel) if s]) for k, v in cols.items()}
                    one["seed"] = seed
                    episodes.append(one)
                upath = os.path.join(folder, "users.csv")
                if stage == "resilience" and os.path.exists(upath):
                    self.users.setdefault(scenario, {}).setdefault(method, {})[seed] = read_csv(upath)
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
            cols = read_csv(path)
            if cols:
                yield (*_split_run_name(folder), folder, cols)

    def scenarios(self, data):
        return [s for s in SCENARIO_ORDER if s in data]

    @staticmethod
    def methods(by_method):
        """The methods present, the paper's first, then a plan's arms by name."""
        return ([m for m in METHOD_ORDER if m in by_method] +
                sorted(m for m in by_method if m not in METHOD_ORDER))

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


def episode_recovery(study, e):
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
    f = study.failure_slot(e)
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


def label(method):
    return METHOD_LABEL.get(method, method)


ARM_COLORS = ["#8c564b", "#e377c2", "#bcbd22", "#17becf", "#393b79", "#637939", "#843c39"]


def color(method, palette):
    """The paper's methods keep their colours; arms take the next free one."""
    if method in palette:
        return palette[method]
    palette[method] = ARM_COLORS[(len(palette) - 6) % len(ARM_COLORS)]
    return palette[method]


def t_quantile_975(n):
    """Two-sided 95% Student-t quantile for n samples (n - 1 degrees of freedom)."""
    if n < 2:
        return float("nan")
    return float(stats.t.ppf(0.975, n - 1))


def paired_difference(a, b):
    """Mean of a[key] - b[key] over the keys both have (seeds, or (seed, episode)),
    with its 95 % Student-t confidence half-width: (mean, half, n)."""
    keys = sorted(set(a) & set(b))
    d = np.array([a[k] - b[k] for k in keys], dtype=float)
    if len(d) == 0:
        return float("nan"), float("nan"), 0
    half = t_quantile_975(len(d)) * d.std(ddof=1) / np.sqrt(len(d)) if len(d) > 1 else float("nan")
    return float(d.mean()), float(half), len(d)


def interval_verdict(mean, half, claim_sign):
    """'agrees' when the 95 % interval lies wholly on the claimed side of 0
    (claim_sign +1: a > b claimed; -1: a < b), 'disagrees' when it lies wholly
    on the other side, otherwise 'inconclusive'."""
    if not np.isfinite(half):
        return "inconclusive"
    lo, hi = mean - half, mean + half
    if claim_sign > 0:
        return "agrees" if lo > 0 else ("**disagrees**" if hi < 0 else "inconclusive")
    return "agrees" if hi < 0 else ("**disagrees**" if lo > 0 else "inconclusive")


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


TAIL_SHARE = 0.2  # "end of training": the last 20 % of a run's episodes


def tail_mean(x):
    """The mean over the last 20 % of a series (at least its last value)."""
    x = np.asarray(x, dtype=float)
    return float(np.mean(x[-max(1, int(round(len(x) * TAIL_SHARE))):]))


def end_of_training(study, scenario, method, column):
    """{seed: the mean of `column` over the last 20 % of that seed's episodes}."""
    return {seed: tail_mean(cols[column])
            for seed, cols in study.training.get(scenario, {}).get(method, {}).items()
            if column in cols}


def recovery(study, traces, scenario, method, key):
    """{(seed, episode): the episode's `key`} (study_data.episode_recovery), or
    for 'jain_rise' the episode's Jain after - before."""
    out = {}
    for e in traces.get(scenario, {}).get(method, []):
        n = episode_recovery(study, e)
        value = n["jain_after"] - n["jain_before"] if key == "jain_rise" and "jain_after" in n \
            else n.get(key)
        if value is not None:
            out[(e["seed"], int(e["episode"][0]))] = value
    return out


def seed_means(per_episode):
    by = {}
    for (seed, _), v in per_episode.items():
        by.setdefault(seed, []).append(v)
    return {s: float(np.mean(v)) for s, v in by.items()}


def level(values, scale=1.0, digits=3):
    v = np.array(list(values), dtype=float) * scale
    return f"{v.mean():.{digits}f}" if len(v) else "n/a"


def write_report(lines, out):
    """Writes a Markdown report atomically and prints it."""
    with open(out + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(out + ".tmp", out)
    print("\n".join(lines))
    print(f"\nwrote {out}")
