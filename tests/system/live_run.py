"""A local deployment started with the live view (deploy/run_local.py
--live 0) for the monitor's tests: its output read on a thread, and the
monitor's URL once the launcher prints it."""
import os
import subprocess
import sys
import threading


class LiveRun:
    def __init__(self, launcher, bin_dir, run_dir, episodes, *extra):
        self.proc = subprocess.Popen(
            [sys.executable, launcher, "--bin-dir", bin_dir, "--episodes", str(episodes),
             "--envs", "4", "--seed", "3", "--run-dir", run_dir, "--domain",
             str(os.getpid() % 150 + 60), "--set", "episode.slots=100", "--set",
             "failure.mode=none", "--live", "0"] + list(extra),
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines, self.url = [], None
        self.ready = threading.Event()  # set at the URL, or when the output ends
        threading.Thread(target=self._pump, daemon=True).start()

    def _pump(self):
        for line in self.proc.stdout:
            self.lines.append(line)
            if line.startswith("[launcher] live view: "):
                self.url = line.split()[-1]
                self.ready.set()
        self.proc.stdout.close()
        self.ready.set()

    def wait(self, timeout=300):
        """Waits for the run to end; terminates it (the launcher stops every
        process it started) if it does not within `timeout`."""
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.proc.terminate()
            self.proc.wait(timeout=60)

    def stop(self):
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.wait(timeout=60)
