"""A study plan's simulator settings: the flags every run of it takes, and
the fleet size of its config (deploy/configs/fleets/)."""
import os

import yaml

from tagtools.paths import ROOT


def fleet_size(config, sets):
    """uav.count of a simulator YAML of the repository (None: the scenarios'
    4) after `sets` (KEY=VALUE; the last uav.count= wins)."""
    count = 4
    if config:
        with open(os.path.join(ROOT, config)) as f:
            count = ((yaml.safe_load(f) or {}).get("uav") or {}).get("count", count)
    for s in sets:
        if s.startswith("uav.count="):
            count = int(s.split("=", 1)[1])
    return count


def simulator_flags(plan):
    """The plan's simulator config and `set` overrides as envsim and
    tag_learn flags (--config PATH, then --set KEY=VALUE each)."""
    config = ["--config", os.path.join(ROOT, plan["config"])] if plan.get("config") else []
    return config + sum((["--set", s] for s in plan["set"]), [])
