#!/usr/bin/python3
"""Where the synchronous service's cost over in-process training goes, and
whether two round trips in flight hide it (issue 23 asks for at most 1.2x at
E = 8):

    deploy/bench/bench_service_cost.py [--bin-dir build] [--runs 3] [--episodes 256] [--envs 8]
                                       [--variants inprocess,service,...] [--old-bin-dir DIR]

The variants, interleaved in each round so the machine's drift falls on
all alike, all seed 1, urban, at the build's defaults:
  inprocess       `tag_learn train --envs E`
  service         deploy/run_local.py --envs E (learner, one envsim, 4 actors)
  service-2x      deploy/run_local.py --envsims 2 --envs E/2: the same
                  episodes byte for byte, two envsims whose obs -> action round
                  trips overlap (each steps while the actors answer the other)
  service-1actor  deploy/run_local.py --actors-per-process 4: one actor
                  process answers all four UAVs (fewer wake-ups a slot: one
                  process woken by the observations instead of four)
  service-shm     deploy/run_local.py --profile deploy/qos/local_shm.xml:
                  shared memory beside loopback UDP
  service-spread  deploy/run_local.py --actor-cpus spread: actor k pinned to
                  CPU k mod 2 (the default until 2026-12-22)
With --old-bin-dir, every variant also runs on that build's binaries
("service @old"), interleaved with the others: old and new binaries compared
in the same rounds on the same machine, each also against its own build's
first variant.
For each: the steady ms/episode (as deploy/bench/bench_training.py), its
ratio to inprocess, and the CPU time each kind of process used (read from
/proc while the run goes, summed over the processes of that kind the run
started; in-process all of it is tag_learn's) per slot of the E
environments, start-up included. If the service's processes use both cores while they collect, the
round trip is CPU, not waiting, and no overlap can hide it.
"""
import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402
from tagtools.runs import steady_ms_per_episode  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402

# Process name -> the column it counts in (in-process, tag_learn does it all).
KIND_OF = {"tag_learn": "learner", "learner": "learner", "envsim_node": "envsim", "actor": "actors"}
KINDS = ("learner", "envsim", "actors")
CLOCK_TICKS = os.sysconf("SC_CLK_TCK")
VARIANTS = ("inprocess", "service", "service-2x", "service-1actor", "service-shm",
            "service-spread")
SLOTS_PER_EPISODE = 200  # deploy/configs/urban.yaml's episode.slots, which both trainers use


def descendants_cpu_s(root_pid):
    """{(pid, kind): cpu seconds} of root_pid and its descendants named in KIND_OF."""
    parent, name, cpu = {}, {}, {}
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/stat") as f:
                stat = f.read()
        except OSError:
            continue  # gone meanwhile
        fields = stat[stat.rindex(")") + 2:].split()
        pid = int(entry)
        parent[pid] = int(fields[1])
        name[pid] = stat[stat.index("(") + 1:stat.rindex(")")]
        cpu[pid] = (int(fields[11]) + int(fields[12])) / CLOCK_TICKS
    found = {}
    for pid in cpu:
        if name[pid] not in KIND_OF:
            continue
        p = pid
        while p and p != root_pid:
            p = parent.get(p)
        if p == root_pid:
            found[(pid, KIND_OF[name[pid]])] = cpu[pid]
    return found


def run_variant(variant, b, args, run_dir):
    """(steady ms/episode, {kind: cpu seconds}) of one run on the binaries of build b."""
    if variant == "inprocess":
        cmd = [tp.binary(b, "tag_learn"), "train", "--episodes", str(args.episodes), "--envs",
               str(args.envs), "--seed", "1", "--run-dir", run_dir, "--quiet",
               "--checkpoint-every", "1000"]
    else:
        envsims = 2 if variant == "service-2x" else 1
        cmd = [sys.executable, tp.RUN_LOCAL, "--bin-dir", b, "--episodes", str(args.episodes),
               "--envs", str(args.envs // envsims), "--envsims", str(envsims), "--seed", "1",
               "--run-dir", run_dir, "--checkpoint-every", "1000"]
        if variant == "service-1actor":
            cmd += ["--actors-per-process", "4"]
        if variant == "service-shm":
            cmd += ["--profile", tp.QOS_LOCAL_SHM]
        if variant == "service-spread":
            cmd += ["--actor-cpus", "spread"]
    last = {}
    with open(run_dir + ".log", "w") as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        while proc.poll() is None:
            last.update(descendants_cpu_s(proc.pid))  # a process's last reading before it exits
            time.sleep(0.1)
    if proc.returncode != 0:
        with open(run_dir + ".log") as log:
            raise RuntimeError(f"{variant}: exit {proc.returncode}:\n{log.read()[-2000:]}")
    cpu = {k: 0.0 for k in KINDS}
    for (_, kind), seconds in last.items():
        cpu[kind] += seconds
    return steady_ms_per_episode(run_dir, args.envs), cpu


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--runs", type=int, default=3)
    p.add_argument("--episodes", type=int, default=256)
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--variants", default=",".join(VARIANTS),
                   help="comma-separated, of " + ", ".join(VARIANTS) + " (the first is the base)")
    p.add_argument("--old-bin-dir", default="",
                   help="another build: its service variants run beside this build's")
    args = p.parse_args()
    variants = args.variants.split(",")
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown or len(set(variants)) != len(variants):
        p.error(f"--variants {args.variants}: each once, of {', '.join(VARIANTS)}")
    # The binaries of both builds.
    for b, names in ((args.bin_dir, ("tag_learn", "learner", "envsim_node", "actor")),
                     (args.old_bin_dir, ("tag_learn", "learner", "envsim_node", "actor"))):
        missing = [n for n in names if b and not os.path.isfile(tp.binary(b, n))]
        if missing:
            p.error(f"build '{b}' has no {', '.join(missing)} (build it, or name the build "
                    "directory)")
    # (label, variant, build) in the order each round runs them.
    configs = [(v, v, args.bin_dir) for v in variants]
    if args.old_bin_dir:
        configs += [(f"{v} @old", v, args.old_bin_dir) for v in variants]
    if args.envs < 2 or args.envs % 2:
        p.error("--envs must be even (service-2x gives each envsim half)")
    if args.episodes < 3 * args.envs or args.episodes % args.envs:
        p.error("--episodes must be a multiple of --envs, at least 3 x --envs")
    labels = [label for label, _, _ in configs]
    ms, cpu = {v: [] for v in labels}, {v: [] for v in labels}
    tmp = tempfile.mkdtemp(prefix="tag_bench_service_cost_")
    try:
        for r in range(args.runs):
            for label, v, b in (configs if r % 2 == 0 else configs[::-1]):
                run_dir = os.path.join(tmp, f"{label.replace(' @', '-')}-{r}")
                m, c = run_variant(v, b, args, run_dir)
                ms[label].append(m)
                cpu[label].append(c)
                print(f"run {r + 1}/{args.runs}  {label:14s} {m:6.1f} ms/episode", flush=True)
                shutil.rmtree(run_dir, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    slots = args.episodes // args.envs * SLOTS_PER_EPISODE  # steps of the E environments
    base = statistics.median(ms[labels[0]])
    old_base = statistics.median(ms[f"{variants[0]} @old"]) if args.old_bin_dir else 0
    rows = []
    for v in labels:
        med = statistics.median(ms[v])
        row = [v, f"{med:.1f}", f"{med / base:.2f}"]
        if args.old_bin_dir:
            row.append(f"{med / (old_base if v.endswith(' @old') else base):.2f}")
        for k in KINDS:
            row.append(f"{1000 * statistics.median(c[k] for c in cpu[v]) / slots:.3f}")
        rows.append(row)
    print()
    own = [f"/ its build's {variants[0]}"] if args.old_bin_dir else []
    print("\n".join(markdown_table(
        ["variant", "ms/episode", f"/ {variants[0]}"] + own + ["learner CPU ms/slot",
         "envsim CPU ms/slot", "actors CPU ms/slot"], rows)))
    print(f"\n(medians of {args.runs} runs, {args.episodes} episodes, E = {args.envs}; a slot: "
          f"one step of all E environments; CPU: user + system"
          + (f"; @old: the binaries of {args.old_bin_dir}" if args.old_bin_dir else "") + ")")


if __name__ == "__main__":
    sys.exit(main())
