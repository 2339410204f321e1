"""Hosts on one machine, and faults of the network between them.

A Testbed is a set of hosts, each a network namespace with one interface
(eth0) on a bridge that lives in a switch namespace of its own; the
addresses exist only inside these namespaces, so nothing a host sends
leaves them. Faults are iptables rules inside the hosts' namespaces (this
kernel has no netem):

- loss: a share of a host's packets dropped at random (iptables'
  `statistic` match, the kernel's own random draw), incoming, outgoing or
  both, towards every other host or chosen ones;
- a cut: chosen hosts cannot reach others; symmetric (neither side hears
  the other) or one-way (A's packets do not reach B, B's still reach A).

Every rule drops packets as they arrive (INPUT of the receiving host): a
packet dropped as it leaves (OUTPUT) would fail the sender's sendto() with
EPERM, which no real network does. Each fault is one iptables chain of its
own in each host it touches, so removing it removes exactly its rules.
Leaving the Testbed (a `with` block, whatever happens) deletes every
namespace, and with them every rule; `leftovers()` says what is still
there. A FaultPlan is a list of timed faults, written by hand or drawn from
a seed; `Scheduler` applies it against the wall clock and records each
fault as it happened. Root only (ip netns, iptables).

    with Testbed(["learner", "envsim", "actors"]) as bed:
        proc = bed.popen("envsim", [...], log)
        f = bed.loss("actors", 0.05)          # 5 % of its packets, both ways
        bed.remove(f)
        c = bed.cut(["actors"], ["learner", "envsim"])
"""
import dataclasses
import os
import random
import signal
import subprocess
import threading
import time


_OPEN = []  # the testbeds entered and not yet closed (close_all)


def close_all():
    """Closes every open testbed: for a signal handler, whatever the main
    thread is doing. Further SIGTERM, SIGINT and SIGHUP wait until it is
    done (a second signal, as `timeout` forwards one beside the sender's,
    must not cut the cleanup short and leave namespaces behind)."""
    blocked = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT, signal.SIGHUP})
    try:
        for bed in list(_OPEN):
            bed.close()
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, blocked)


def exit_cleanly_on_signals():
    """On SIGTERM or SIGINT (a test's timeout, Ctrl-C): every open testbed
    stops its processes and deletes its namespaces, then the process
    exits with 128 + the signal."""
    def stop(signum, _frame):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM, signal.SIGINT, signal.SIGHUP})
        close_all()
        os._exit(128 + signum)
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)


def _run(*cmd, check=True):
    done = subprocess.run(list(cmd), text=True, capture_output=True)
    if check and done.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {done.returncode}: {done.stderr.strip()}")
    return done


@dataclasses.dataclass
class Fault:
    """One fault as applied: its id, what it is, and the rules it added
    ({host: [iptables arguments]}), for the summary and for removal."""
    fault_id: int
    kind: str            # loss | cut
    description: str
    rules: dict
    applied_at_s: float = 0.0
    removed_at_s: float | None = None
    note_at_apply: object = None  # what the scheduler's note() said then
    note_at_heal: object = None


class Testbed:
    """Hosts (network namespaces) on a bridge; see the module's docstring.
    Times (a fault's applied_at_s, removed_at_s) are seconds since
    start_clock() (by default since the Testbed was made)."""

    def __init__(self, hosts, subnet="10.236.0", tag=None):
        if len(hosts) != len(set(hosts)) or not hosts:
            raise ValueError(f"hosts {hosts}: give distinct names")
        if len(hosts) > 250:
            raise ValueError("at most 250 hosts")
        self.hosts = list(hosts)
        self.tag = tag or f"nb{os.getpid()}"
        self.addresses = {h: f"{subnet}.{i + 1}" for i, h in enumerate(self.hosts)}
        self.faults = {}
        self._next_id = 1
        self._t0 = time.monotonic()
        self._procs = []

    def start_clock(self):
        """Times from now on (e.g. from the service's start)."""
        self._t0 = time.monotonic()

    def elapsed(self):
        """Seconds since the clock started, as fault times are given."""
        return round(time.monotonic() - self._t0, 3)

    # ------------------------------------------------------------ hosts
    def ns(self, host):
        if host not in self.addresses:
            raise ValueError(f"no host {host!r}; the hosts are {self.hosts}")
        return f"{self.tag}-{host}"

    def __enter__(self):
        _OPEN.append(self)
        try:
            self._create()
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _create(self):
        sw = f"{self.tag}-sw"
        _run("ip", "netns", "add", sw)
        _run("ip", "netns", "exec", sw, "ip", "link", "add", "br0", "type", "bridge")
        _run("ip", "netns", "exec", sw, "ip", "link", "set", "br0", "up")
        for i, host in enumerate(self.hosts):
            ns, a, b = self.ns(host), f"{self.tag}{i}a", f"{self.tag}{i}b"
            _run("ip", "netns", "add", ns)
            _run("ip", "link", "add", a, "type", "veth", "peer", "name", b)
            _run("ip", "link", "set", a, "netns", ns)
            _run("ip", "link", "set", b, "netns", sw)
            _run("ip", "netns", "exec", sw, "ip", "link", "set", b, "master", "br0", "up")
            _run("ip", "netns", "exec", ns, "ip", "link", "set", "lo", "up")
            _run("ip", "netns", "exec", ns, "ip", "link", "set", a, "name", "eth0")
            _run("ip", "netns", "exec", ns, "ip", "addr", "add", f"{self.addresses[host]}/24", "dev", "eth0")
            _run("ip", "netns", "exec", ns, "ip", "link", "set", "eth0", "up")

    def popen(self, host, cmd, log_path, env=None, append=False):
        """Starts `cmd` on `host`, its output to `log_path` (after what it
        holds, with `append`: a restart); the Testbed stops it (SIGKILL, by
        its own PID) when it closes if it still runs."""
        log = open(log_path, "a" if append else "w")
        proc = subprocess.Popen(["ip", "netns", "exec", self.ns(host)] + list(cmd),
                                stdout=log, stderr=subprocess.STDOUT, env=env)
        log.close()
        self._procs.append(proc)
        return proc

    def close(self):
        if self in _OPEN:
            _OPEN.remove(self)
        for p in self._procs:
            if p.poll() is None:
                p.kill()
        for p in self._procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                pass
        for host in self.hosts + ["sw"]:
            _run("ip", "netns", "del", f"{self.tag}-{host}", check=False)

    def leftovers(self):
        """The namespaces of this Testbed that still exist (none after close())."""
        names = _run("ip", "netns", "list").stdout.split()
        return sorted(n for n in names if n.startswith(self.tag + "-"))

    def fault_rules(self, host):
        """This host's iptables rules that belong to a fault (its chains TF<n>)."""
        saved = _run("ip", "netns", "exec", self.ns(host), "iptables-save").stdout
        return [line for line in saved.splitlines() if "TF" in line and not line.startswith("#")]

    # ------------------------------------------------------------ faults
    def _others(self, hosts):
        return [h for h in self.hosts if h not in hosts]

    def _restore(self, texts):
        """Applies {host: iptables-restore text} (--noflush: only these
        lines), every host at once, each host's lines in one step; raises
        naming the hosts that refused."""
        procs = {h: subprocess.Popen(["ip", "netns", "exec", self.ns(h), "iptables-restore", "--noflush"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True)
                 for h in texts}
        errors = []
        for h, proc in procs.items():
            out, _ = proc.communicate("*filter\n" + texts[h] + "COMMIT\n")
            if proc.returncode != 0:
                errors.append(f"{h}: {out.strip()}")
        if errors:
            raise RuntimeError("iptables-restore: " + "; ".join(errors))

    def _add(self, kind, description, rules):
        """Installs {receiving host: [match args]} as one chain per host,
        jumped to from its INPUT for packets that come in on eth0: one
        iptables-restore a host, the hosts at once, so a fault starts (and
        heals) within milliseconds everywhere, not host by host."""
        fid = self._next_id
        self._next_id += 1
        chain = f"TF{fid}"
        texts = {h: f":{chain} - [0:0]\n" + "".join(f"-A {chain} {' '.join(m)} -j DROP\n" for m in ms)
                 + f"-I INPUT 1 -i eth0 -j {chain}\n" for h, ms in rules.items()}
        started = time.monotonic()
        try:
            self._restore(texts)
        except BaseException:
            self._remove_chain(chain, list(rules))
            raise
        fault = Fault(fid, kind, description, {h: [" ".join(m) for m in ms] for h, ms in rules.items()},
                      applied_at_s=round(started - self._t0, 3))
        fault._chain, fault._hosts = chain, list(rules)  # noqa: SLF001 (private bookkeeping)
        self.faults[fid] = fault
        return fault

    def _remove_chain(self, chain, hosts):
        texts = {h: f"-D INPUT -i eth0 -j {chain}\n-F {chain}\n-X {chain}\n" for h in hosts}
        try:
            self._restore(texts)
        except RuntimeError:  # a host where it was never installed: remove what is there
            for h in hosts:
                for args in (["-D", "INPUT", "-i", "eth0", "-j", chain], ["-F", chain], ["-X", chain]):
                    _run("ip", "netns", "exec", self.ns(h), "iptables", *args, check=False)

    def remove(self, fault):
        """Heals one fault: its chains and jumps go, nothing else."""
        if fault.removed_at_s is not None:
            return
        started = time.monotonic()
        self._remove_chain(fault._chain, fault._hosts)  # noqa: SLF001
        fault.removed_at_s = round(started - self._t0, 3)

    def loss(self, host, rate, direction="both", peers=None):
        """Drops `rate` (0 < rate <= 1) of `host`'s packets at random:
        direction "in", "out" or "both"; to and from `peers` only (default:
        every other host)."""
        if not 0 < rate <= 1:
            raise ValueError(f"loss rate {rate}: a share in (0, 1]")
        if direction not in ("in", "out", "both"):
            raise ValueError(f"direction {direction!r}: in, out or both")
        peers = peers or self._others([host])
        chance = ["-m", "statistic", "--mode", "random", "--probability", f"{rate:g}"]
        rules = {}
        if direction in ("in", "both"):  # what reaches `host` from its peers
            rules[host] = [["-s", self.addresses[p]] + chance for p in peers]
        if direction in ("out", "both"):  # what `host` sends, dropped as it reaches each peer
            for p in peers:
                rules.setdefault(p, []).append(["-s", self.addresses[host]] + chance)
        return self._add("loss", f"{rate:.0%} loss on {host} ({direction}, with {', '.join(peers)})", rules)

    def cut(self, side_a, side_b=None, one_way=False):
        """Cuts hosts `side_a` off from `side_b` (default: every other
        host). Symmetric: nothing crosses; one-way: A's packets do not reach
        B, B's still reach A."""
        side_a = list(side_a)
        side_b = list(side_b) if side_b else self._others(side_a)
        if set(side_a) & set(side_b) or not side_a or not side_b:
            raise ValueError(f"cut {side_a} from {side_b}: two disjoint, non-empty sides")
        rules = {}
        for b in side_b:  # A's packets do not reach B
            rules[b] = [["-s", self.addresses[a]] for a in side_a]
        if not one_way:  # nor B's A
            for a in side_a:
                rules[a] = [["-s", self.addresses[b]] for b in side_b]
        arrow = "->" if one_way else "<->"
        return self._add("cut", f"cut {', '.join(side_a)} {arrow} {', '.join(side_b)}", rules)


@dataclasses.dataclass
class PlannedFault:
    at_s: float          # seconds after the scheduler starts
    duration_s: float
    kind: str            # loss | cut
    hosts: list          # loss: [host]; cut: side A
    rate: float = 0.0    # loss only
    direction: str = "both"
    others: list = None  # cut: side B (default: the rest)
    one_way: bool = False
    at_note: int | None = None  # instead of at_s: once the scheduler's note() reaches this


def seeded_plan(seed, span_s, hosts, count, kinds=("loss", "cut"), rates=(0.01, 0.05, 0.2),
                duration_s=(0.3, 3.0)):
    """`count` faults drawn from `seed`, spread over `span_s` seconds: each
    a loss at one of `rates` on one host, or a cut of one host from the
    rest (one in four one-way), lasting a uniform draw from `duration_s`.
    The same seed gives the same plan."""
    rng = random.Random(seed)
    plan = []
    for i in range(count):
        at = span_s * (i + rng.random()) / count
        host = rng.choice(hosts)
        kind = rng.choice(kinds)
        dur = round(rng.uniform(*duration_s), 3)
        if kind == "loss":
            plan.append(PlannedFault(round(at, 3), dur, "loss", [host], rate=rng.choice(rates),
                                     direction=rng.choice(["in", "out", "both"])))
        else:
            plan.append(PlannedFault(round(at, 3), dur, "cut", [host], one_way=rng.random() < 0.25))
    return plan


class Scheduler:
    """Applies a plan in a thread of its own, each fault at its time and
    healed after its duration; `happened` lists them as they were applied
    (with the testbed's clock). stop() heals what is still in force."""

    def __init__(self, bed, plan, note=None):
        """`note()`, if given, is called as each fault is applied and healed;
        what it returns is kept on the fault (e.g. the episodes written)."""
        self.bed, self.plan = bed, sorted(plan, key=lambda f: f.at_s)
        self.note = note or (lambda: None)
        self.happened = []
        self.errors = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def start(self):
        self._t0 = time.monotonic()
        self._thread.start()
        return self

    def _due(self, planned, now, noted):
        if planned.at_note is not None:
            return noted is not None and noted >= planned.at_note
        return planned.at_s <= now

    def _loop(self):
        active = []  # (heal at, fault)
        pending = list(self.plan)
        watch = any(p.at_note is not None for p in pending)
        while not self._stop.is_set() and (pending or active):
            now = time.monotonic() - self._t0
            for heal_at, fault in [a for a in active if a[0] <= now]:
                self.bed.remove(fault)
                fault.note_at_heal = self.note()
                active.remove((heal_at, fault))
            noted = self.note() if watch and pending else None
            for p in [p for p in pending if self._due(p, now, noted)]:
                pending.remove(p)
                try:
                    if p.kind == "loss":
                        f = self.bed.loss(p.hosts[0], p.rate, p.direction)
                    else:
                        f = self.bed.cut(p.hosts, p.others, p.one_way)
                except (RuntimeError, ValueError) as e:
                    self.errors.append(f"{p}: {e}")
                    continue
                f.note_at_apply = self.note()
                self.happened.append(f)
                active.append((now + p.duration_s, f))
            self._stop.wait(0.01)
        for _, fault in active:
            self.bed.remove(fault)

    def stop(self):
        self._stop.set()
        self._thread.join(30)

    def done(self):
        return not self._thread.is_alive()
