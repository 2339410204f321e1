"""Fleet sizes of simulator configs (deploy/configs/fleets/)."""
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
