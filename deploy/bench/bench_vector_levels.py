#!/usr/bin/python3
"""The simulator's AVX2 path against its AVX-512 one on the same CPU, in one run:

    deploy/bench/bench_vector_levels.py [--build build] [--avx2-build ../build-avx2]
                                        [--rounds 3] [--filter REGEX]

The simulator's hot loops are cloned per vector level (model/vector_clones.h)
and the CPU picks one at load time, so on an AVX-512 machine the AVX2 code
never runs.  --avx2-build is a second build tree configured with
-DTAG_AVX512_CLONES=OFF (made here if it is absent: only envsim_benchmark is
built), whose clones stop at AVX2.  Rounds alternate the two builds; the
table gives each benchmark's median CPU time and ns per link over the rounds,
and the CPU's name and vector level, which every speed figure should carry.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from tagtools import paths as tp  # noqa: E402
from tagtools.tables import markdown_table  # noqa: E402

DEFAULT_FILTER = r"BM_Step/4/140$|BM_StepScale/(4|16|64)/(140|1000)$|BM_StepScale/16/10000$"


def cpu_description():
    """'AMD EPYC, AVX-512' or '..., AVX2': the model name and the widest level."""
    name, flags = "unknown CPU", set()
    with open("/proc/cpuinfo") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key.strip() == "model name" and name == "unknown CPU":
                name = value.strip()
            if key.strip() == "flags" and not flags:
                flags = set(value.split())
    level = "AVX-512" if "avx512f" in flags else "AVX2" if "avx2" in flags else "SSE2"
    return f"{name}, {level}"


def ensure_avx2_build(build):
    if not os.path.exists(os.path.join(build, "CMakeCache.txt")):
        subprocess.run(["cmake", "-S", tp.ROOT, "-B", build, "-G", "Ninja",
                        "-DCMAKE_BUILD_TYPE=Release", "-DTAG_AVX512_CLONES=OFF"],
                       check=True, stdout=subprocess.DEVNULL)
    cache = open(os.path.join(build, "CMakeCache.txt")).read()
    if "TAG_AVX512_CLONES:BOOL=OFF" not in cache:
        sys.exit(f"bench_vector_levels: {build} is not configured with -DTAG_AVX512_CLONES=OFF")
    subprocess.run(["cmake", "--build", build, "--target", "envsim_benchmark"], check=True,
                   stdout=subprocess.DEVNULL)


def run(build, pattern):
    out = subprocess.run([os.path.join(build, "tests", "envsim_benchmark"),
                          f"--benchmark_filter={pattern}", "--benchmark_format=json"],
                         check=True, capture_output=True, text=True).stdout
    rows = {}
    for b in json.loads(out)["benchmarks"]:
        to_ns = {"ns": 1.0, "us": 1e3, "ms": 1e6}[b["time_unit"]]
        per_link = b.get("ns_per_link")  # an inverted rate: seconds per link
        rows[b["name"]] = (b["cpu_time"] * to_ns, per_link * 1e9 if per_link else None)
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--build", default=tp.DEFAULT_BUILD)
    p.add_argument("--avx2-build", default=os.path.join(tp.ROOT, "..", "build-avx2"))
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--filter", default=DEFAULT_FILTER)
    args = p.parse_args()
    if args.rounds < 1:
        p.error("--rounds must be at least 1")
    ensure_avx2_build(args.avx2_build)
    builds = {"AVX-512 clones": args.build, "AVX2 only": args.avx2_build}
    samples = {level: {} for level in builds}
    for r in range(args.rounds):
        for level, build in builds.items():
            for name, value in run(build, args.filter).items():
                samples[level].setdefault(name, []).append(value)
        print(f"round {r + 1} of {args.rounds} done", file=sys.stderr)

    def median(values):  # (ns, ns per link or None) over the rounds
        links = [v[1] for v in values if v[1] is not None]
        return statistics.median(v[0] for v in values), statistics.median(links) if links else None

    medians = {level: {n: median(v) for n, v in by_name.items()} for level, by_name in samples.items()}
    wide, narrow = medians["AVX-512 clones"], medians["AVX2 only"]

    def cell(ns, per_link):
        return f"{ns / 1e3:.2f} µs" + (f", {per_link:.1f} ns/link" if per_link is not None else "")

    table = [[n, cell(*wide[n]), cell(*narrow[n]), f"{narrow[n][0] / wide[n][0]:.2f}×"]
             for n in wide if n in narrow]
    print(f"{cpu_description()}; medians of {args.rounds} interleaved rounds, CPU time\n")
    print("\n".join(markdown_table(["benchmark", "AVX-512 clones", "AVX2 only", "AVX2 / AVX-512"], table)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
