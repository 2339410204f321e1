#!/usr/bin/python3
"""The network fault injector (deploy/soak/netbed.py) on three hosts it
makes: UDP datagrams counted between them with each kind of fault, every
fault's rules gone when it is removed, every namespace gone at the end.

    netbed_test.py SOURCE_DIR

Each check sends N datagrams from one host to another (a receiver on the
target counts them); with no fault all N arrive (the positive control of
every "nothing arrives" below, in the same test).
"""
import os
import subprocess
import sys
import time

SRC = os.path.abspath(sys.argv[1])
sys.path.insert(0, os.path.join(SRC, "deploy", "soak"))
import netbed  # noqa: E402

N = 400
PORT = 47000
RECEIVER = r"""
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("0.0.0.0", int(sys.argv[1])))
s.settimeout(0.2)
print("ready", flush=True)
n, idle = 0, 0
while idle < 10:
    try:
        s.recv(64)
        n += 1
        idle = 0
    except socket.timeout:
        idle += 1
print(n, flush=True)
"""
SENDER = r"""
import socket, sys, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
for i in range(int(sys.argv[3])):
    s.sendto(b"x", (sys.argv[1], int(sys.argv[2])))
    time.sleep(0.0005)
"""
# A process that holds a testbed with a process on a host and waits, as
# network_soak.py does while a run goes on.
HOLDER = r"""
import sys, time
sys.path.insert(0, sys.argv[1])
import netbed
netbed.exit_cleanly_on_signals()
bed = netbed.Testbed(["a", "b", "c"], subnet="10.236.0", tag=sys.argv[2])
with bed:
    bed.popen("a", ["sleep", "60"], "/dev/null")
    print("ready", flush=True)
    time.sleep(60)
"""
failures = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def delivered(bed, src, dst, port):
    """Datagrams of N sent from src that reach a receiver on dst."""
    rx = subprocess.Popen(["ip", "netns", "exec", bed.ns(dst), "/usr/bin/python3", "-c", RECEIVER,
                           str(port)], stdout=subprocess.PIPE, text=True)
    assert rx.stdout.readline().strip() == "ready"
    subprocess.run(["ip", "netns", "exec", bed.ns(src), "/usr/bin/python3", "-c", SENDER,
                    bed.addresses[dst], str(port), str(N)], check=True)
    out, _ = rx.communicate(timeout=30)
    return int(out.split()[-1])


def namespaces(tag):
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return sorted(line.split()[0] for line in out.splitlines() if line.startswith(tag + "-"))


def signals_case():
    """SIGTERM three times in a row (a test's timeout and `timeout` both
    forward one) to a process holding a testbed: it still deletes every
    namespace before it exits 143."""
    tag = f"nbsig{os.getpid() % 100000}"
    holder = subprocess.Popen(["/usr/bin/python3", "-c", HOLDER, os.path.join(SRC, "deploy", "soak"), tag],
                              stdout=subprocess.PIPE, text=True)
    ready = holder.stdout.readline().strip() == "ready"
    check(ready and len(namespaces(tag)) == 4, f"signals: the holder's 4 namespaces are there ({namespaces(tag)})")
    for _ in range(3):
        holder.send_signal(15)
        time.sleep(0.01)
    code = holder.wait(30)
    left = namespaces(tag)
    check(code == 143 and left == [], f"signals: after 3 SIGTERMs it exited {code} and left {left or 'no namespace'}")
    for ns in left:
        subprocess.run(["ip", "netns", "del", ns], check=False)


def main():
    if os.geteuid() != 0:
        print("netbed_test: needs root (ip netns, iptables)")
        return 1
    bed = netbed.Testbed(["a", "b", "c"], subnet="10.237.0")
    with bed:
        check(delivered(bed, "a", "b", PORT) == N, f"no fault: a -> b {N} of {N}")
        f = bed.cut(["a"], ["b"])
        check(delivered(bed, "a", "b", PORT + 1) == 0, "cut a <-> b: a -> b none")
        check(delivered(bed, "b", "a", PORT + 2) == 0, "cut a <-> b: b -> a none")
        check(delivered(bed, "a", "c", PORT + 3) == N, f"cut a <-> b: a -> c all {N} (c is not cut)")
        check(len(bed.fault_rules("a")) > 0 and len(bed.fault_rules("b")) > 0
              and bed.fault_rules("c") == [], "the cut's rules are on a and b only")
        bed.remove(f)
        check(bed.fault_rules("a") == [] and bed.fault_rules("b") == [], "removed: no fault rule on a or b")
        check(delivered(bed, "b", "a", PORT + 4) == N, f"healed: b -> a all {N}")
        f = bed.cut(["a"], ["b"], one_way=True)
        check(delivered(bed, "a", "b", PORT + 5) == 0, "one-way cut a -> b: a -> b none")
        check(delivered(bed, "b", "a", PORT + 6) == N, f"one-way cut a -> b: b -> a all {N}")
        bed.remove(f)
        f = bed.loss("b", 1.0, direction="in")
        check(delivered(bed, "a", "b", PORT + 7) == 0, "100 % loss into b: a -> b none")
        check(delivered(bed, "b", "c", PORT + 8) == N, f"100 % loss into b: b -> c all {N} (out is free)")
        bed.remove(f)
        f = bed.loss("b", 0.25, direction="both")
        got = delivered(bed, "a", "b", PORT + 9)
        # Binomial(400, 0.75): mean 300, sd 8.7; [260, 340] is beyond 4.5 sd either way.
        check(260 <= got <= 340, f"25 % loss into b: a -> b {got} of {N} (expected about 300)")
        bed.remove(f)
        check(delivered(bed, "a", "b", PORT + 10) == N, f"healed: a -> b all {N}")
        plan = [netbed.PlannedFault(0.0, 0.5, "cut", ["c"]),
                netbed.PlannedFault(0.2, 0.5, "loss", ["a"], rate=0.5, direction="out")]
        sched = netbed.Scheduler(bed, plan).start()
        time.sleep(0.3)
        check(len(bed.fault_rules("c")) > 0 and len(bed.fault_rules("b")) > 0,
              "the scheduler: both planned faults in force at 0.3 s")
        end = time.monotonic() + 5
        while not sched.done() and time.monotonic() < end:
            time.sleep(0.05)
        check(sched.done() and [f.kind for f in sched.happened] == ["cut", "loss"]
              and all(f.removed_at_s is not None for f in sched.happened),
              f"the scheduler applied and healed both: {[(f.description, f.applied_at_s, f.removed_at_s) for f in sched.happened]}")
        check(all(bed.fault_rules(h) == [] for h in bed.hosts), "no fault rule left on any host")
        plan1 = netbed.seeded_plan(7, 60, bed.hosts, 10)
        check(plan1 == netbed.seeded_plan(7, 60, bed.hosts, 10) and plan1 != netbed.seeded_plan(8, 60, bed.hosts, 10),
              "a seeded plan: the same seed the same plan, another seed another")
        check(len(bed.leftovers()) == 4, f"before the end: the 4 namespaces are there ({bed.leftovers()})")
    check(bed.leftovers() == [], "after the end: no namespace of the testbed left")
    signals_case()
    print(f"{'0' if failures else '1'} passed, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
