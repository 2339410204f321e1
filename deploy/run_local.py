#!/usr/bin/python3
"""The one-command local deployment: learner + envsim(s) + one actor per UAV.

    deploy/run_local.py [--method tag-mappo|mlp-mappo|qmix] [--scenario urban]
                        [--episodes 5000] [--envs 8] [--envsims 1] [--seed 0]
                        [--run-dir runs/NAME] [--kill-actor K:EPISODE:SLOT[:BACK]]...
                        [--restart-after SECONDS] [--set key=value]... [--ppo key=value]...
                        [--qmix key=value]... [--profile XML] [--actor-scheduling batch|normal]
                        [--actor-cpus spread|none] [--round-trip-log]
                        [--live [PORT]] [--allow-faults] [--actors-per-process N] [--action-timeout S]
    deploy/run_local.py --policy RUN/policy.tagw [--policy-arch mlp|attention] [--sample]
                        [--phase standard|merging|evacuation] [--episodes N] [--kill-actor ...]

With --policy it flies a trained policy without the learner: envsim runs the
episodes itself and records them in the run folder, and the actors load the
weights from the file.

Every process runs on this machine with deploy/qos/local.xml (loopback UDP
only; --profile deploy/qos/local_shm.xml adds shared memory) on a DDS domain
of its own. The actors run with SCHED_BATCH by default (the actor's
--scheduling), placed by the kernel like envsim and the learner
(--actor-cpus spread pins actor k to the k-th CPU this launcher may use). Logs go to
<run-dir>/logs/<process>.log, and the learner's progress is printed live. On
Ctrl-C or SIGTERM every started process gets SIGTERM (the learner writes a
final checkpoint), then SIGKILL after a grace period; leftover shared-memory
segments are removed with `fastdds shm clean`. --kill-actor K:E:S makes the
envsim whose iteration holds episode E announce slot S, and this launcher
then SIGKILLs actor K, a real node failure; one actor serves all of an
envsim's environments, so UAV K fails in every episode of that iteration;
as the next iteration begins envsim asks for actor K again, and this
launcher starts it (in-process a failed UAV is back at the next episode).
--kill-actor K:E:S:B also starts actor K again at slot B of that iteration
(envsim announces it and waits for the new actor's answer), its UAV serving
from slot B: failure.recover_after_slots = B - S by real process restart.
A kill of an episode or slot the run does not have is refused at start; one
that did not happen by the end of the run is an error (exit status 1).
--restart-after starts the actor again that many seconds later.
--standby-learner starts a second learner that takes over, from the newest
checkpoint, when the first one's DDS liveliness is lost.

--live [PORT] (default 8765) also starts the monitor (services/monitor): the
live view on http://127.0.0.1:PORT/, a page of its own and the Foxglove
WebSocket protocol on the same port (connect Foxglove to ws://127.0.0.1:PORT).
With --allow-faults its page can kill or restart an actor that this launcher
started.
"""
import os
import signal
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from tagtools.launcher import Launcher, parse_args  # noqa: E402


def main():
    args = parse_args(description=__doc__)
    launcher = Launcher(args)

    def on_signal(signum, _frame):
        # Only record it: printing or waiting here could meet a lock the
        # interrupted main thread holds.
        launcher.stop_signal = signum
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    try:
        code = launcher.run()
    finally:
        launcher.stop_all()
    for line in launcher.lingering_report():
        print(line, flush=True)
    missed = launcher.faults_missed()
    if missed and launcher.stop_signal is None:
        print(f"[launcher] error: kill(s) asked for did not happen before the run ended: "
              f"{', '.join(missed)}", flush=True)
        code = code or 1
    print(f"[launcher] done ({'envsim' if args.policy else 'learner'} exit {code}, {launcher.kills} actor kill(s), {launcher.restart_count()} restart(s)"
          f"{f', {launcher.takeovers} standby takeover(s)' if args.standby_learner else ''}); "
          f"run folder {launcher.run_dir}", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
