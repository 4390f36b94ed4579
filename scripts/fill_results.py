#!/usr/bin/env python3
"""Writes generated tables into a Markdown file: every block

    <!-- generated: docs/results/kd1/summary.md real -->
    ...
    <!-- end generated -->

is replaced by that file (relative to the repository root), or by its section whose
"### " heading starts with the given word (here "real"). Used by scripts/results.sh.

    python3 scripts/fill_results.py docs/RESULTS.md
"""
import os
import re
import sys

BLOCK = re.compile(r"(<!-- generated: (\S+)(?: (\S+))? -->\n)(.*?)(<!-- end generated -->)",
                   re.S)


def section(text, word):
    if not word:
        return text
    parts = re.split(r"(?m)^### ", text)
    for part in parts[1:]:
        if part.startswith(word):
            return "### " + part
    sys.exit(f"fill_results.py: no section '### {word}' in the generated file")


def main():
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    path = sys.argv[1]
    text = open(path).read()

    def replace(m):
        source = open(os.path.join(root, m.group(2))).read()
        return m.group(1) + section(source, m.group(3)).strip() + "\n" + m.group(5)

    out, n = BLOCK.subn(replace, text)
    open(path, "w").write(out)
    print(f"fill_results.py: {n} generated blocks written into {path}")


if __name__ == "__main__":
    main()
