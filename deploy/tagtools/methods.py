"""The methods and scenarios of a study: which exist, their order, labels and colours."""

LEARNED = ("tag-mappo", "mlp-mappo", "qmix")      # trained by tag_learn / the learner
BASELINES = ("kmeans", "greedy", "hover", "random")  # envsim run's built-in controllers
METHOD_ORDER = LEARNED + BASELINES
SCENARIO_ORDER = ("urban", "suburban", "rural")
PHASES = ("standard", "merging", "evacuation")
MAPPO = ("tag-mappo", "mlp-mappo")                 # sample a softmax policy (stochastic variants)

METHOD_LABEL = {"tag-mappo": "TAG-MAPPO", "mlp-mappo": "MLP-MAPPO", "qmix": "QMIX (masked)",
                "kmeans": "K-Means", "greedy": "Greedy coverage", "hover": "Hover",
                "random": "Random"}
ARM_COLORS = ["#8c564b", "#e377c2", "#bcbd22", "#17becf", "#393b79", "#637939", "#843c39"]


def label(method):
    return METHOD_LABEL.get(method, method)


def color(method, palette):
    """The paper's methods keep their colours (in `palette`); arms take the next free one."""
    if method in palette:
        return palette[method]
    palette[method] = ARM_COLORS[(len(palette) - 7) % len(ARM_COLORS)]
    return palette[method]


def ordered(methods):
    """The methods present, the paper's first in their order, then the rest by name."""
    return ([m for m in METHOD_ORDER if m in methods] +
            sorted(m for m in methods if m not in METHOD_ORDER))
