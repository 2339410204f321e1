#!/usr/bin/python3
"""Runs `envsim evaluate` and spec_reference.py on N random snapshots and
compares every number (relative tolerance 1e-6, as the outside checks do).

    compare_evaluate.py ENVSIM_BINARY N
"""
import json
import math
import os
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import spec_reference  # noqa: E402


def close(a, b, path, errors):
    if isinstance(a, list):
        if not isinstance(b, list) or len(a) != len(b):
            errors.append(f"{path}: length {len(a)} vs {len(b) if isinstance(b, list) else b}")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            close(x, y, f"{path}[{i}]", errors)
        return
    if not math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9):
        errors.append(f"{path}: envsim {a!r} vs reference {b!r}")


def main():
    binary, n = sys.argv[1], int(sys.argv[2])
    failures = 0
    with tempfile.TemporaryDirectory() as d:
        spec_reference.make_cases(d, n)
        for name in sorted(os.listdir(d)):
            path = os.path.join(d, name)
            out = subprocess.run([binary, "evaluate", "--snapshot", path],
                                 capture_output=True, text=True)
            if out.returncode != 0:
                print(f"{name}: envsim failed: {out.stderr.strip()}")
                failures += 1
                continue
            got = json.loads(out.stdout)
            with open(path) as f:
                want = spec_reference.evaluate(json.load(f))
            errors = []
            if set(got) != set(want):
                errors.append(f"keys differ: {sorted(set(got) ^ set(want))}")
            for key in want:
                if key in got:
                    close(got[key], want[key], key, errors)
            if errors:
                failures += 1
                print(f"{name}: {len(errors)} mismatch(es), first: {errors[:3]}")
    print(f"{n - failures} passed, {failures} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
