#!/usr/bin/env python3
"""Prints the README snippet NAME: the fenced block right after the line `<!-- checked: NAME -->`.

The tests run these blocks as they stand, so the README's examples cannot rot.
  usage: snippet.py README NAME
"""
import re
import sys


def snippet(text, name):
    lines = text.splitlines()
    marker = f"<!-- checked: {name} -->"
    starts = [i for i, line in enumerate(lines) if line.strip() == marker]
    if len(starts) != 1:
        raise SystemExit(f"snippet.py: {len(starts)} markers '{marker}' in the README, not 1")
    i = starts[0] + 1
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines) or not re.match(r"^```\w*\s*$", lines[i]):
        raise SystemExit(f"snippet.py: no fenced block right after '{marker}'")
    end = next((j for j in range(i + 1, len(lines)) if lines[j].startswith("```")), None)
    if end is None:
        raise SystemExit(f"snippet.py: the block after '{marker}' is not closed")
    return "\n".join(lines[i + 1:end]) + "\n"


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    with open(sys.argv[1], encoding="utf-8") as f:
        sys.stdout.write(snippet(f.read(), sys.argv[2]))
