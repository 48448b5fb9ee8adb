#!/usr/bin/env python3
"""The flash table of docs/embedded.md from the test image:

    footprint.py OBJDUMP NM deltaest_firmware_test.elf

For each step (and the start-up configuration) the code reachable from it in the call graph
(check_float_only.py's), summed over the function sizes nm reports: first deltaest's and Eigen's
functions, then everything (with libm's sinf/cosf/sqrtf and memcpy). State sizes and the stack
are printed by the image itself under QEMU.
"""
import re
import subprocess
import sys

import check_float_only as graph

ROOTS = [
    ("AKF step", r"^deltaest::Akf<float>::step\("),
    ("AKF (decoupled) step", r"^deltaest::AkfDecoupled<float>::step\("),
    ("LFDM step", r"^deltaest::Lfdm<float>::step\("),
    ("AMB step", r"^deltaest::Amb<float>::step\("),
    ("PD step", r"^deltaest::PdController<float>::step\("),
    ("control step (all of the above)", r"^deltaest::ControlLoop<float>::step\("),
    ("start-up configuration (all)", r"^firmware::Components::configure\("),
]


def main(objdump: str, nm: str, image: str) -> int:
    text = subprocess.run([objdump, "-d", "-C", "--no-show-raw-insn", image], check=True,
                          capture_output=True, text=True).stdout
    calls: dict[str, set[str]] = {}
    current = None
    for line in text.splitlines():
        m = graph.FUNC.match(line)
        if m:
            current = m.group(2)
            calls.setdefault(current, set())
        elif current is not None:
            c = graph.CALL.search(line)
            if c and c.group(2) != current and not graph.LOCAL.search(c.group(2)):
                calls[current].add(c.group(2))
    sizes: dict[str, int] = {}
    for line in subprocess.run([nm, "-C", "-S", image], check=True, capture_output=True,
                               text=True).stdout.splitlines():
        parts = line.split(" ", 3)
        if len(parts) == 4 and parts[2] in "tTwW":
            sizes[parts[3]] = int(parts[1], 16)
    print("| code | functions | deltaest + Eigen [B] | with libm, libgcc [B] |")
    print("|---|---:|---:|---:|")
    for name, pattern in ROOTS:
        seen, stack = set(), [f for f in calls if re.search(pattern, f)]
        if not stack:
            print(f"{image}: no function matches {pattern}", file=sys.stderr)
            return 1
        while stack:
            f = stack.pop()
            if f not in seen:
                seen.add(f)
                stack += calls.get(f, ())
        own = sum(sizes.get(f, 0) for f in seen if "deltaest::" in f or "Eigen::" in f)
        total = sum(sizes.get(f, 0) for f in seen)
        print(f"| {name} | {len(seen)} | {own} | {total} |")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 4:
        sys.exit(__doc__)
    sys.exit(main(*sys.argv[1:]))
