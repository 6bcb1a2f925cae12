#!/usr/bin/env python3
"""The longest function bodies in the project's C++ sources (tests, benchmarks and fuzz targets
left out), as `lines file:line signature`, longest first.

    scripts/function-lengths.py [COUNT]     # default 20

A function is a definition that starts at column 0 (the project's style, clang-format) and
ends at its matching closing brace; its length counts the signature's lines too. A reading aid
for docs/architecture.md's rule (no function over 120 lines outside tests), not a parser: a
lambda inside a function counts as part of it.
"""
import os
import re
import sys

SKIP = ("build", "out", "runs", "tests", "fuzz", "bench", ".git", "shared")
START = re.compile(r"^[A-Za-z].*\)\s*(const)?\s*(noexcept)?\s*(->.*)?\{\s*$")
NOT_A_FUNCTION = re.compile(r"^(namespace|struct|class|enum|union|extern)\b")


def functions(path):
    lines = open(path, errors="replace").read().split("\n")
    i = 0
    while i < len(lines):
        line = lines[i]
        opens_body = START.match(line) or (
            re.match(r"^[A-Za-z]", line)
            and line.rstrip().endswith("{")
            and not NOT_A_FUNCTION.match(line)
            and "(" in "".join(lines[max(0, i - 3) : i + 1])
        )
        if not opens_body:
            i += 1
            continue
        depth, j = 0, i
        while j < len(lines):
            depth += lines[j].count("{") - lines[j].count("}")
            if depth <= 0 and "}" in lines[j]:
                break
            j += 1
        start = i  # the signature may span lines above
        while (
            start > 0
            and lines[start - 1].strip()
            and not lines[start - 1].strip().endswith((";", "}", "{"))
            and not lines[start - 1].startswith("//")
        ):
            start -= 1
        yield j - start + 1, start + 1, lines[start].strip()
        i = j + 1


def main():
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
    found = []
    for folder, dirs, files in os.walk(root):
        rel = os.path.relpath(folder, root)
        parts = rel.split(os.sep)
        if parts[0] in SKIP or "test" in parts:
            dirs[:] = []
            continue
        for name in files:
            if name.endswith(".cc"):
                path = os.path.join(folder, name)
                for length, line, signature in functions(path):
                    found.append((length, os.path.relpath(path, root), line, signature))
    found.sort(key=lambda f: -f[0])
    for length, path, line, signature in found[:count]:
        print(f"{length:5d} {path}:{line} {signature[:80]}")


if __name__ == "__main__":
    main()
