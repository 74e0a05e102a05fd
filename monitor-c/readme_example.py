#!/usr/bin/env python3
"""The README's C example compiles and runs as shown: its C block is examples/c/main.c, and
running the commands of the console block after it (from the repository root, as a reader
would) prints exactly the lines shown there.

Usage: monitor-c/readme_example.py
"""
import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("\n## From C and C++", 1)[1].split("\n## ", 1)[0]
    code = re.search(r"```c\n(.*?)```", section, re.S).group(1)
    console = re.search(r"```console\n(.*?)```", section, re.S).group(1)
    main_c = (ROOT / "examples/c/main.c").read_text()
    if code != main_c:
        print("README's C example differs from examples/c/main.c", file=sys.stderr)
        return 1
    commands, expected = [], []
    for line in console.splitlines():
        if line.startswith("$ "):
            commands.append(line[2:])
        else:
            expected.append(line)
    got = []
    try:
        for cmd in commands:
            out = subprocess.run(cmd, shell=True, cwd=ROOT, capture_output=True, text=True)
            if out.returncode != 0:
                print(f"`{cmd}` failed:\n{out.stdout}{out.stderr}", file=sys.stderr)
                return 1
            got.extend(out.stdout.splitlines())
    finally:
        (ROOT / "example").unlink(missing_ok=True)
    if got != expected:
        print("README's C example printed:", *got, "instead of:", *expected, sep="\n", file=sys.stderr)
        return 1
    print(f"README's C example: {len(commands)} commands ran, output as shown ({len(got)} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
