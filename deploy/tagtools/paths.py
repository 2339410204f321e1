"""Where things are: the repository, the build and its binaries, the commands."""
import os

DEPLOY = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ROOT = os.path.dirname(DEPLOY)
DEFAULT_BUILD = os.path.join(ROOT, "build")
QOS_LOCAL = os.path.join(DEPLOY, "qos", "local.xml")
QOS_LOCAL_SHM = os.path.join(DEPLOY, "qos", "local_shm.xml")
PLANS = os.path.join(DEPLOY, "study", "plans")
MONITOR_WEB = os.path.join(ROOT, "services", "monitor", "web")

# Each binary's path inside a build folder.
BINARIES = {
    "learner": ("services", "learner", "learner"),
    "tag_learn": ("services", "learner", "tag_learn"),
    "envsim_node": ("services", "envsim", "envsim_node"),
    "envsim": ("services", "envsim", "envsim"),
    "actor": ("services", "actor", "actor"),
    "monitor": ("services", "monitor", "monitor"),
}

# The commands, for tools that start one another.
RUN_LOCAL = os.path.join(DEPLOY, "run_local.py")
PLOTS = os.path.join(DEPLOY, "study", "plots.py")
CLAIMS = os.path.join(DEPLOY, "study", "claims.py")
ABLATIONS = os.path.join(DEPLOY, "study", "ablations.py")
EVALUATE = os.path.join(DEPLOY, "study", "evaluate.py")


def binary(bin_dir, name):
    """The path of binary `name` (a key of BINARIES) in the build `bin_dir`."""
    return os.path.join(bin_dir, *BINARIES[name])


def relative_binary(name):
    """`name`'s path inside any build folder, for messages."""
    return os.path.join(*BINARIES[name])


PRESETS = os.path.join(ROOT, "deploy", "configs", "learner", "presets.yaml")


def learner_presets():
    """{preset: {method: {key: value}}} of deploy/configs/learner/presets.yaml,
    the file the learner compiles in."""
    import yaml
    with open(PRESETS) as f:
        return yaml.safe_load(f)
