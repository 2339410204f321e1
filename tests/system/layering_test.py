#!/usr/bin/python3
"""The layering rule, checked on the build's own dependency graph: the pure
libraries reach no DDS and no LibTorch, however indirectly.

    layering_test.py SOURCE_DIR [WORK_DIR]

CMake's --graphviz writes the target graph of a fresh configuration (in
WORK_DIR, tests and benchmarks off); every library of RULES must not reach
(transitively, through any of its dependencies) a target whose name matches
one of its forbidden patterns. The service nodes must reach DDS and the
learning core LibTorch (REQUIRED): the positive control that the graph shows
such a dependency at all.
"""
import os
import re
import shutil
import subprocess
import sys
import tempfile

DDS = [r"^fastrtps$", r"^fastcdr$", r"^tag_dds$"]
TORCH = [r"^torch", r"^c10$", r"libtorch", r"libc10", r"^caffe2"]
PROTOBUF = [r"^protobuf::", r"^tag_idl$"]
# library -> what it must never reach
RULES = {
    "tag_common": DDS + TORCH + PROTOBUF,
    "tag_policy": DDS + TORCH + PROTOBUF,
    "tag_run_summary": DDS + TORCH + PROTOBUF,
    "tag_envsim_core": DDS + TORCH + PROTOBUF,
    "tag_wire_checks": DDS + TORCH,
    "tag_rollout_codec": DDS + TORCH,
    "tag_learn": DDS,
    "tag_training_flags": DDS,
    "tag_monitor_core": DDS + TORCH,
    # the Python module: the simulator and the Eigen policy, nothing else
    "tag_batched_env": DDS + TORCH + PROTOBUF,
    "tagenv_core": DDS + TORCH + PROTOBUF,
    # an actor runs the Eigen policy: no LibTorch, and none of the simulator
    "tag_actor": TORCH + [r"^tag_envsim_core$"],
}
REQUIRED = {"tag_envsim_node": DDS[0], "tag_learner_node": DDS[0], "tag_actor": DDS[0],
            "tag_learn": TORCH[0], "tagenv_core": r"^tag_envsim_core$"}


def graph(source, work):
    build = os.path.join(work, "build")
    dot = os.path.join(work, "deps.dot")
    subprocess.run(["cmake", "-S", source, "-B", build, "-G", "Ninja", "-DTAG_BUILD_TESTS=OFF",
                    "-DTAG_BUILD_BENCHMARKS=OFF", f"--graphviz={dot}"],
                   check=True, stdout=subprocess.DEVNULL)
    labels, edges = {}, {}
    for line in open(dot):
        m = re.match(r'\s*"(node\d+)" \[ label = "([^"\\]*)', line)
        if m:
            labels[m.group(1)] = m.group(2)
            continue
        m = re.match(r'\s*"(node\d+)" -> "(node\d+)"', line)
        if m:
            edges.setdefault(m.group(1), set()).add(m.group(2))
    by_name = {v: k for k, v in labels.items()}
    return labels, edges, by_name


def reachable(start, edges):
    seen, todo = set(), [start]
    while todo:
        n = todo.pop()
        for m in edges.get(n, ()):
            if m not in seen:
                seen.add(m)
                todo.append(m)
    return seen


def main():
    source = os.path.abspath(sys.argv[1])
    work = sys.argv[2] if len(sys.argv) > 2 else tempfile.mkdtemp(prefix="tag_layering_")
    try:
        labels, edges, by_name = graph(source, work)
    finally:
        if len(sys.argv) <= 2:
            shutil.rmtree(work, ignore_errors=True)
    failed = 0
    for lib, forbidden in RULES.items():
        if lib not in by_name:
            print(f"FAIL {lib}: not a target of the build")
            failed += 1
            continue
        reached = sorted({labels[n] for n in reachable(by_name[lib], edges)})
        bad = [r for r in reached if any(re.search(p, r) for p in forbidden)]
        if bad:
            print(f"FAIL {lib} reaches {', '.join(bad)}")
            failed += 1
        else:
            print(f"ok   {lib}: {len(reached)} dependencies, none of {len(forbidden)} forbidden")
    for lib, pattern in REQUIRED.items():
        reached = {labels[n] for n in reachable(by_name.get(lib, ""), edges)}
        if not any(re.search(pattern, r) for r in reached):
            print(f"FAIL {lib} does not reach {pattern}: the graph does not show what it links")
            failed += 1
        else:
            print(f"ok   {lib} reaches {pattern} (positive control)")
    print(f"{len(RULES) + len(REQUIRED) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
