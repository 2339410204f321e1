#!/usr/bin/env python3
"""Build the project's container image with podman where no registry is
reachable: the Debian 12 base comes from debootstrap, then
deploy/containers/Dockerfile builds on it as it does on a registry's
debian:12.

Both are cached within the machine: the base under a tag named after the
debootstrap command that made it, the image's layers by podman (a layer is
rebuilt only when the files it copies change), so a second build of the same
sources takes seconds.

  deploy/containers/image.py [--tag tag-mappo:latest]
"""
import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SUITE = "bookworm"
MIRROR = "http://deb.debian.org/debian"


def podman_env():
    """Podman with the settings these machines need (runc, no rlimits), read
    from the project's file unless the caller set CONTAINERS_CONF."""
    env = dict(os.environ)
    env.setdefault("CONTAINERS_CONF", os.path.join(HERE, "containers.conf"))
    return env


def podman(*args, check=True, capture=False):
    return subprocess.run(["podman", *args], env=podman_env(), check=check, text=True,
                          stdout=subprocess.PIPE if capture else None)


def image_exists(tag):
    return podman("image", "exists", tag, check=False).returncode == 0


def base_image():
    """The debootstrapped Debian 12 base, made once per machine."""
    version = subprocess.run(["dpkg-query", "-W", "-f=${Version}", "debootstrap"],
                             check=True, text=True, stdout=subprocess.PIPE).stdout
    recipe = f"debootstrap {version} --variant=minbase {SUITE} {MIRROR}"
    tag = "localhost/tag-mappo-base:" + SUITE + "-" + hashlib.sha256(recipe.encode()).hexdigest()[:12]
    if image_exists(tag):
        print(f"image: base {tag} (cached: {recipe})", flush=True)
        return tag
    start = time.monotonic()
    root = tempfile.mkdtemp(prefix="tag_base_", dir="/var/tmp")
    try:
        subprocess.run(["debootstrap", "--variant=minbase", SUITE, root, MIRROR], check=True,
                       stdout=subprocess.DEVNULL)
        tar = subprocess.Popen(["tar", "-C", root, "-c", "."], stdout=subprocess.PIPE)
        subprocess.run(["podman", "import", "-", tag], env=podman_env(), stdin=tar.stdout,
                       check=True, stdout=subprocess.DEVNULL)
        if tar.wait() != 0:
            sys.exit("image: tar of the debootstrapped base failed")
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f"image: base {tag} made in {time.monotonic() - start:.0f} s ({recipe})", flush=True)
    return tag


def build(tag):
    base = base_image()
    start = time.monotonic()
    # Host network for apt inside the build only; the containers themselves
    # run on a network of their own (see tests/system/container_test.py).
    podman("build", "--pull=never", "--network", "host", "--build-arg", f"BASE={base}",
           "-f", os.path.join(HERE, "Dockerfile"), "-t", tag, ROOT)
    size_bytes = int(podman("image", "inspect", "--format", "{{.Size}}", tag, capture=True).stdout)
    print(f"image: {tag} built in {time.monotonic() - start:.0f} s, {size_bytes / 1e9:.2f} GB",
          flush=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tag", default="localhost/tag-mappo:latest", help="the image's name")
    args = parser.parse_args()
    for tool in ("podman", "debootstrap", "runc"):
        if shutil.which(tool) is None:
            sys.exit(f"image: '{tool}' is missing (bash deploy/setup.sh build installs it)")
    build(args.tag)


if __name__ == "__main__":
    main()
