#!/usr/bin/python3
"""The repository stands alone, and its pages' links work.

    docs_test.py SOURCE_DIR

- No tracked file refers to the folder beside the repository that a
  developer's machine has and a user's clone does not (its name is built
  here from parts, so this file does not match itself).
- Every relative link of every tracked Markdown file, [text](target),
  points at a file or folder of the repository (its #anchor aside); web
  links and anchors within the page are not checked.
- Every #anchor of a relative link to a Markdown page names a heading of
  that page (GitHub's rule: lower case, punctuation dropped, spaces to -).
- No README or page under docs/ names an issue by number: they mean
  nothing to a user.
"""
import os
import re
import subprocess
import sys
import unittest

ROOT = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else os.getcwd()
OUTSIDE = "../" + "shared"
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def tracked(*patterns):
    out = subprocess.run(["git", "-C", ROOT, "ls-files", "-z", *patterns], check=True,
                         capture_output=True).stdout.decode()
    return [p for p in out.split("\0") if p]


def anchor(heading):
    """GitHub's anchor of a Markdown heading's text."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())  # \w keeps the underscores
    return text.replace(" ", "-")


def anchors(path):
    with open(path, encoding="utf-8") as f:
        return {anchor(m.group(1)) for m in re.finditer(r"^#+ (.*)$", f.read(), re.M)}


def bad_links(path, text):
    """(target, why) of each relative link of `text` (the page at `path`)
    that does not resolve."""
    bad = []
    # Links inside code blocks are examples, not links.
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target) or target.startswith("#"):
            continue
        file_part, _, frag = target.partition("#")
        resolved = os.path.normpath(os.path.join(os.path.dirname(path), file_part))
        if not os.path.exists(resolved):
            bad.append((target, "no such file"))
        elif frag and resolved.endswith(".md") and frag not in anchors(resolved):
            bad.append((target, f"no heading #{frag}"))
    return bad


class StandsAloneTest(unittest.TestCase):
    def test_no_file_refers_outside_the_repository(self):
        hits = []
        for rel in tracked():
            path = os.path.join(ROOT, rel)
            try:
                with open(path, encoding="utf-8") as f:
                    for n, line in enumerate(f, start=1):
                        if OUTSIDE in line:
                            hits.append(f"{rel}:{n}")
            except (UnicodeDecodeError, IsADirectoryError, FileNotFoundError):
                continue  # binary files, submodules
        self.assertEqual(hits, [], "files that refer outside the repository")

    def test_every_relative_link_resolves(self):
        bad = []
        for rel in tracked("*.md"):
            path = os.path.join(ROOT, rel)
            with open(path, encoding="utf-8") as f:
                bad += [f"{rel}: ({t}): {why}" for t, why in bad_links(path, f.read())]
        self.assertEqual(bad, [], "\n".join(bad))

    def test_no_page_names_an_issue_by_number(self):
        hits = []
        for rel in tracked("README.md", "docs/*.md", "docs/**/*.md"):
            with open(os.path.join(ROOT, rel), encoding="utf-8") as f:
                for n, line in enumerate(f, start=1):
                    if re.search(r"\bissues? \d+", line, re.I):
                        hits.append(f"{rel}:{n}: {line.strip()[:80]}")
        self.assertEqual(hits, [], "\n".join(hits))


class CheckerTest(unittest.TestCase):
    """The link checker itself, on a page made here."""

    def test_a_broken_link_and_a_missing_anchor_are_found(self):
        import tempfile
        with tempfile.TemporaryDirectory() as tmp:
            os.makedirs(os.path.join(tmp, "docs"))
            with open(os.path.join(tmp, "docs", "a.md"), "w") as f:
                f.write("# A page\n\n## The `envsim` command\n\n## Training: `tag_learn train`\n")
            page = os.path.join(tmp, "README.md")
            text = ("[ok](docs/a.md) [ok too](docs/a.md#the-envsim-command) [web](https://x.org/y) "
                    "[underscore](docs/a.md#training-tag_learn-train) "
                    "[here](#top) [gone](docs/b.md) [no anchor](docs/a.md#nowhere)\n"
                    "```\n[example](not/checked.md)\n```\n")
            self.assertEqual(bad_links(page, text),
                             [("docs/b.md", "no such file"), ("docs/a.md#nowhere", "no heading #nowhere")])


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=2)
