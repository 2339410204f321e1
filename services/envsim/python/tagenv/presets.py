"""The learners' settings by preset, from the file the C++ learner compiles
in and the study plans read (deploy/configs/learner/presets.yaml, shipped
beside this module as presets.yaml): what `tag_learn train --preset NAME
--method METHOD` trains with over Table II's defaults.

    tagenv.learner_settings("mlp-mappo")            # the tuned preset
    tagenv.learner_settings("tag-mappo", "table2")  # {}: Table II as it is
"""
import os

import yaml

PRESETS_FILE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "presets.yaml")


def learner_settings(method, preset="tuned"):
    """{key: value} of `method`'s `--ppo` (or `--qmix`) settings in `preset`
    (the keys the preset changes; a ValueError names a preset or method
    that is not in the file)."""
    with open(PRESETS_FILE) as f:
        presets = yaml.safe_load(f)
    if preset not in presets:
        raise ValueError(f"preset {preset!r}: one of {', '.join(presets)}")
    if method not in presets[preset]:
        raise ValueError(f"method {method!r}: one of {', '.join(presets[preset])}")
    return dict(presets[preset][method] or {})
