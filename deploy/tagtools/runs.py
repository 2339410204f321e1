"""Run folders (spec/outputs.md): their names, their CSVs, their traces, and
the services' summary.json.

A study's run folder is named <method>-<scenario>-s<seed> (methods may hold
dashes); the launcher adds a time stamp to its default folder.
"""
import csv
import gzip
import io
import json
import os

import numpy as np

TEXT_COLUMNS = {"method", "scenario", "phase"}
# Columns that measure time, not the algorithm: compared runs leave them out.
TIMING_COLUMNS = {"wall_time_s", "rollout_s", "update_s", "env_steps_per_s",
                  "seconds_per_episode"}


def read_csv_gz(path):
    """The rows of a gzipped CSV (write_csv_gz's, or a results folder's) as
    dicts of strings."""
    with gzip.open(path, "rt", newline="") as f:
        return list(csv.DictReader(f))


def write_csv_gz(path, header, rows):
    """A CSV, gzipped with no time stamp in its header (the same rows give the
    same bytes, so a results folder written again shows no change in git),
    written beside and moved into place."""
    with gzip.GzipFile(path + ".tmp", "wb", mtime=0) as raw, \
            io.TextIOWrapper(raw, newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    os.replace(path + ".tmp", path)


def run_name(method, scenario, seed):
    return f"{method}-{scenario}-s{seed}"


def parse_run_name(folder):
    """(method, scenario, seed) of a folder named by run_name."""
    head, seed = os.path.basename(os.path.normpath(folder)).rsplit("-s", 1)
    method, scenario = head.rsplit("-", 1)
    return method, scenario, int(seed)


def read_rows(path):
    """The rows of a CSV as dicts of strings ([] for a missing file)."""
    try:
        with open(path, newline="") as f:
            return list(csv.DictReader(f))
    except FileNotFoundError:
        return []


def columns(rows):
    """Rows (read_rows) as columns: numpy arrays, text columns lists of strings."""
    if not rows:
        return {}
    out = {}
    for key in rows[0]:
        vals = [r[key] for r in rows]
        if key in TEXT_COLUMNS:
            out[key] = vals
            continue
        try:
            out[key] = np.array([float(v) for v in vals])
        except ValueError:
            out[key] = vals
    return out


def read_columns(path):
    """A CSV's columns (see columns)."""
    return columns(read_rows(path))


def episodes_recorded(run_dir):
    """How many episodes the run folder's metrics.csv holds (0 if none)."""
    try:
        with open(os.path.join(run_dir, "metrics.csv")) as f:
            return max(0, sum(1 for _ in f) - 1)
    except FileNotFoundError:
        return 0


def split_episodes(cols):
    """A trace's columns (read_columns of trace.csv) as one dict of columns
    per episode, in the order of their episode numbers."""
    out = []
    for ep in np.unique(cols["episode"]):
        sel = cols["episode"] == ep
        out.append({k: (v[sel] if isinstance(v, np.ndarray) else [x for x, s in zip(v, sel) if s])
                    for k, v in cols.items()})
    return out


def failure_slot(episode):
    """The slot at which a UAV failed in an episode's trace (the alive count
    drops below its first value), or None."""
    alive = episode["alive_uavs"]
    drops = np.nonzero(alive < alive[0])[0]
    return int(episode["slot"][drops[0]]) if len(drops) else None


def read_summary(path):
    """A service's summary.json (written at its exit), as a dict; raises
    FileNotFoundError naming the file if the service wrote none."""
    with open(path) as f:
        return json.load(f)


def summaries(run_dir, prefix):
    """{process: summary} of the run folder's logs/<process>.summary.json
    whose process name starts with `prefix` (actor, envsim, learner, monitor)."""
    logs = os.path.join(run_dir, "logs")
    out = {}
    for name in sorted(os.listdir(logs)) if os.path.isdir(logs) else []:
        if name.startswith(prefix) and name.endswith(".summary.json"):
            out[name[:-len(".summary.json")]] = read_summary(os.path.join(logs, name))
    return out


def steady_ms_per_episode(run_dir, envs):
    """A run's steady speed: from the end of its first iteration (of `envs`
    episodes) to its last episode, by metrics.csv's wall_time_s, divided by
    the episodes in between, so process start-up and the first weights'
    delivery are left out; NaN for a run of one iteration."""
    rows = read_rows(os.path.join(run_dir, "metrics.csv"))
    first = envs - 1  # the last episode of the first iteration
    if len(rows) - 1 - first <= 0:
        return float("nan")
    t0, t1 = float(rows[first]["wall_time_s"]), float(rows[-1]["wall_time_s"])
    return 1000.0 * (t1 - t0) / (len(rows) - 1 - first)
