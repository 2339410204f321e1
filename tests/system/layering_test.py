#!/usr/bin/python3
"""The layering rules, checked twice: on the build's own dependency graph
(the pure libraries reach no DDS and no LibTorch, the learning core none of
the simulator, however indirectly) and on every #include of every source
file under common/ and services/ (which room may include which).

    layering_test.py SOURCE_DIR [WORK_DIR]

Links: CMake's --graphviz writes the target graph of a fresh configuration
(in WORK_DIR, tests and benchmarks off); every library of RULES must not
reach (transitively, through any of its dependencies) a target whose name
matches one of its forbidden patterns. The service nodes must reach DDS and
the learning core LibTorch (REQUIRED): the positive control that the graph
shows such a dependency at all.

Includes: a file's room is its folder (common/rollout, services/envsim/model,
...); ROOMS says which other rooms each may include (its own always, and
common/ everywhere).  COMPOSITIONS are the files that run the simulator
in-process and so include both sides by design; DEBT lists, file by file
with its reason, the includes that break a rule today, so that a new one
fails the test and a fixed one must leave the list (a listed include that
is gone fails too).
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
    "tag_rollout_codec": DDS + TORCH + [r"^tag_envsim", r"^tag_learn"],
    "tag_rollout": DDS + TORCH + PROTOBUF + [r"^tag_envsim", r"^tag_learn"],
    "tag_learn_core": DDS + [r"^tag_envsim", r"^tag_idl$"],  # (Debian's LibTorch links protobuf itself)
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
            "tag_learn_core": TORCH[0], "tag_learn": r"^tag_envsim_core$",
            "tagenv_core": r"^tag_envsim_core$"}

ENVSIM = ["services/envsim/model", "services/envsim/env", "services/envsim/run"]
LEARNING_CORE = ["services/learner/nets", "services/learner/mappo", "services/learner/qmix"]
# room -> the other rooms it may include (besides itself and common/'s pure rooms).
ROOMS = {
    "common": [],
    "common/rollout": [],
    "common/dds": [],
    "services/envsim/model": [],
    "services/envsim/env": ["services/envsim/model"],
    "services/envsim/run": ["services/envsim/model", "services/envsim/env"],
    "services/envsim/node": ENVSIM + ["common/dds"],
    "services/envsim/tools": ENVSIM + ["services/envsim/node", "common/dds"],
    "services/envsim/python": ENVSIM,
    "services/learner/nets": [],
    "services/learner/mappo": ["services/learner/nets"],
    "services/learner/qmix": ["services/learner/nets", "services/learner/mappo"],
    "services/learner/run": LEARNING_CORE,
    "services/learner/node": LEARNING_CORE + ["services/learner/run", "common/dds"],
    "services/learner/tools": LEARNING_CORE + ["services/learner/run", "services/learner/node",
                                               "common/dds"],
    "services/actor": ["common/dds"],
    "services/monitor": ["common/dds"],
}
# Files that run the simulator in-process: they may include envsim's rooms too.
COMPOSITIONS = {
    "services/learner/run/trainer.h": ENVSIM, "services/learner/run/trainer.cc": ENVSIM,
    "services/learner/run/critic_test.h": ENVSIM, "services/learner/run/critic_test.cc": ENVSIM,
    "services/learner/tools/learn_main.cc": ENVSIM,
}
SCENARIO_DEBT = ("the learner reads the scenario file with envsim's parser (SimConfig) for its "
                 "shapes and phase schedule")
# (file, included header) -> why it is still there.
DEBT = {
    ("services/learner/node/learner_node.h", "services/envsim/env/sim_config.h"): SCENARIO_DEBT,
    ("services/learner/tools/training_flags.h", "services/envsim/env/sim_config.h"): SCENARIO_DEBT,
    ("services/learner/run/run_book.h", "services/envsim/run/run_record.h"):
        "metrics.csv is written by envsim's RunFolder, beside the simulator's trace.csv",
}
PURE_COMMON = ["common", "common/rollout"]  # what every room may include


def room_of(path):
    parts = path.split("/")
    depth = 2 if parts[0] == "common" else 3
    return "/".join(parts[:depth]) if len(parts) > depth else "/".join(parts[:depth - 1])


def include_violations(source):
    """(violations, debts seen): every quoted include against ROOMS."""
    bad, seen = [], set()
    for top in ("common", "services"):
        for folder, _, names in os.walk(os.path.join(source, top)):
            for name in sorted(names):
                if not name.endswith((".h", ".cc", ".cc.in")):
                    continue
                path = os.path.relpath(os.path.join(folder, name), source)
                room = room_of(path)
                if room not in ROOMS:
                    bad.append(f"{path}: room {room} has no rule in ROOMS")
                    continue
                allowed = set(ROOMS[room]) | set(PURE_COMMON) | {room}
                allowed |= set(COMPOSITIONS.get(path, ()))
                text = open(os.path.join(source, path), errors="replace").read()
                for header in re.findall(r'^\s*#\s*include\s+"([^"]+/[^"]+)"', text, re.M):
                    if not header.startswith(("common/", "services/")):
                        continue  # generated headers (messages.pb.h) and the like
                    if room_of(header) in allowed:
                        continue
                    if (path, header) in DEBT:
                        seen.add((path, header))
                        continue
                    bad.append(f"{path} includes {header}: {room} may include "
                               f"{', '.join(sorted(allowed))}")
    return bad, seen


def qos_choices(source):
    """Files under services/ that pick a DDS QoS themselves (name a QosKind)
    rather than take their topic's from common/dds/topics.h; and how many
    topics.h itself names (the control: the search finds them)."""
    pattern = re.compile(r"\bQosKind\b")
    found = []
    for root, _, files in os.walk(os.path.join(source, "services")):
        for name in sorted(files):
            if name.endswith((".h", ".cc")):
                path = os.path.join(root, name)
                if pattern.search(open(path, errors="replace").read()):
                    found.append(os.path.relpath(path, source))
    in_table = len(pattern.findall(open(os.path.join(source, "common", "dds", "topics.h")).read()))
    return found, in_table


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
    picked, in_table = qos_choices(source)
    if picked or in_table == 0:
        print(f"FAIL QoS by topic: {', '.join(picked) or 'common/dds/topics.h names no QosKind'}"
              + (" choose a QosKind themselves" if picked else ""))
        failed += 1
    else:
        print(f"ok   QoS by topic: no file under services/ names a QosKind; topics.h names {in_table}")
    violations, seen = include_violations(source)
    stale = sorted(set(DEBT) - seen)
    for v in violations:
        print(f"FAIL include: {v}")
    for path, header in stale:
        print(f"FAIL include: {path} no longer includes {header}: take it off DEBT")
    includes_ok = not violations and not stale
    print(f"{'ok  ' if includes_ok else 'FAIL'} includes: {len(ROOMS)} rooms, "
          f"{len(violations)} includes against the rules, {len(seen)} listed as debt:")
    for (path, header), why in sorted(DEBT.items()):
        print(f"       {path} -> {header}: {why}")
    checks = len(RULES) + len(REQUIRED) + 2
    failed += 0 if includes_ok else 1
    print(f"{checks - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
