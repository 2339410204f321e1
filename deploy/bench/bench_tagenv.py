#!/usr/bin/python3
"""Slots per second of the simulator from Python against C++, in one run on
one machine: tagenv's batched env (N environments stepped in C++, arrays
out) and its PettingZoo ParallelEnv (one environment, dicts per agent), next
to envsim_benchmark's BM_VectorStep/N (VectorEnv step + observations, no
Python: the yardstick) and BM_BatchedStep/N (the batched env's C++ alone),
rounds interleaved so the machine's load falls on all alike.

    PYTHONPATH=build/python /usr/bin/python3 deploy/bench/bench_tagenv.py [--bin-dir build]
        [--envs 8] [--threads 1,2] [--rounds 3] [--slots 2000]

Every figure is environment-slots per CPU second (one slot of one
environment), the median of the rounds; a batched env with more than one
thread is timed by the wall clock. The batched env does more than the C++ yardstick:
its global states too, and a reset every 200 slots. Prints a markdown table.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402

import tagenv  # noqa: E402


def cpp_rate(bin_dir, name, envs):
    exe = os.path.join(bin_dir, "tests", "envsim_benchmark")
    out = subprocess.run([exe, f"--benchmark_filter={name}/{envs}$", "--benchmark_format=json",
                          "--benchmark_min_time=1"], check=True, capture_output=True, text=True).stdout
    return json.loads(out)["benchmarks"][0]["items_per_second"]


def clock(threads):
    """CPU time of this process for one thread (as Google Benchmark's rates
    are per CPU second: the least sensitive to other load on a shared
    machine); wall time where threads step in parallel."""
    return time.process_time if threads == 1 else time.perf_counter


def batched_rate(envs, threads, slots):
    vec = tagenv.vector_env(envs, "urban", seed=1, num_threads=threads)
    vec.reset()
    actions = np.random.default_rng(0).integers(0, tagenv.num_actions, (64, envs, vec.num_agents),
                                                dtype=np.int32)
    now = clock(threads)
    start = now()
    for t in range(slots):
        vec.step(actions[t % 64])
    return slots * envs / (now() - start)


def parallel_rate(slots):
    env = tagenv.parallel_env("urban")
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    start = time.process_time()
    for _ in range(slots):
        if not env.agents:
            env.reset()
        env.step({a: int(x) for a, x in zip(env.agents, rng.integers(0, 11, len(env.agents)))})
    return slots / (time.process_time() - start)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bin-dir", default=tp.DEFAULT_BUILD)
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--threads", default="1", help="comma-separated; above 1 measured in wall time")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--slots", type=int, default=4000, help="batched steps per measurement")
    a = p.parse_args()
    threads = [int(t) for t in a.threads.split(",")]
    rates = {"cpp": [], "cpp-batched": [], "parallel": [], **{f"batched-{t}": [] for t in threads}}
    for _ in range(a.rounds):
        rates["cpp"].append(cpp_rate(a.bin_dir, "BM_VectorStep", a.envs))
        rates["cpp-batched"].append(cpp_rate(a.bin_dir, "BM_BatchedStep", a.envs))
        for t in threads:
            rates[f"batched-{t}"].append(batched_rate(a.envs, t, a.slots))
        rates["parallel"].append(parallel_rate(a.slots))
    med = {k: statistics.median(v) for k, v in rates.items()}
    def ratio(key):  # the median of the rounds' paired ratios, and their range
        r = sorted(x / c for x, c in zip(rates[key], rates["cpp"]))
        return f"{statistics.median(r):.2f} ({r[0]:.2f}–{r[-1]:.2f})"

    rows = [[f"C++ VectorEnv, N = {a.envs} (envsim_benchmark BM_VectorStep/{a.envs})",
             f"{med['cpp']:.0f}", "1"],
            [f"C++ BatchedEnv, N = {a.envs}, no Python (BM_BatchedStep/{a.envs})",
             f"{med['cpp-batched']:.0f}", ratio("cpp-batched")]]
    for t in threads:
        rows.append([f"tagenv.vector_env({a.envs}, num_threads={t})" + (" (wall time)" if t > 1 else ""),
                     f"{med[f'batched-{t}']:.0f}", ratio(f"batched-{t}")])
    rows.append(["tagenv.parallel_env (PettingZoo dicts, one env)", f"{med['parallel']:.0f}",
                 ratio("parallel")])
    cpu = next((line.split(":", 1)[1].strip() for line in open("/proc/cpuinfo") if line.startswith("model name")), "?")
    print(f"{a.rounds} rounds interleaved, medians; CPU {cpu}, {os.cpu_count()} logical CPUs")
    print("\n".join(markdown_table(["what steps", "env-slots / s", "of C++ (paired per round: median, range)"],
                                   rows)))


if __name__ == "__main__":
    main()
