"""What the podman tests share: podman with the project's settings for
these machines (deploy/containers/containers.conf: runc, no rlimits), and
a test's failure line."""
import os
import subprocess

SOURCE = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
ENV = dict(os.environ, CONTAINERS_CONF=os.path.join(SOURCE, "deploy", "containers", "containers.conf"))


def podman(*args, check=True):
    """Runs podman; its output (stdout and stderr) in .stdout; with check,
    a failure is an AssertionError naming the command and what it said."""
    done = subprocess.run(["podman", *args], env=ENV, text=True,
                          stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    if check and done.returncode != 0:
        raise AssertionError(f"podman {' '.join(args)}: exit {done.returncode}\n{done.stdout}")
    return done


def failer(name):
    """fail(message) for the test `name`: prints the failure and exits 1."""
    def fail(message):
        print(f"{name}: FAIL " + message, flush=True)
        raise SystemExit(1)
    return fail
