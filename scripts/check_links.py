#!/usr/bin/env python3
"""Checks that every relative link and image in README.md, ARCHITECTURE.md, claims.md and
docs/*.md resolves to a file or directory of the repository (CI runs it). Anchors are not
checked, only the file they point into."""
import glob
import os
import re
import sys

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)\)")
files = ["README.md", "ARCHITECTURE.md", "claims.md"] + sorted(
    os.path.relpath(p, ROOT) for p in glob.glob(os.path.join(ROOT, "docs", "*.md")))
bad = []
count = 0
for rel in files:
    path = os.path.join(ROOT, rel)
    if not os.path.exists(path):
        bad.append(f"{rel}: missing")
        continue
    text = open(path, encoding="utf-8").read()
    # Links inside code spans and fenced blocks are not links.
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`\n]*`", "", text)
    for target in LINK.findall(text):
        if re.match(r"^[a-z]+:", target) or target.startswith("#"):
            continue
        count += 1
        local = target.split("#", 1)[0]
        if not os.path.exists(os.path.normpath(os.path.join(os.path.dirname(path), local))):
            bad.append(f"{rel}: broken link {target}")
if bad:
    sys.exit("\n".join(bad))
print(f"{count} relative links in {len(files)} files resolve")
