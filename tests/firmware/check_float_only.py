#!/usr/bin/env python3
"""Fails when a firmware image's per-sample code uses double precision.

    check_float_only.py [--expect-double] OBJDUMP IMAGE ROOT_REGEX [ROOT_REGEX ...]

From the disassembly (objdump -d -C) the call graph is followed from every function whose name
matches a ROOT_REGEX (direct calls bl/blx and, conditional or not, tail calls b to a function symbol). Forbidden in
the reachable code: the soft-float double routines of libgcc (__aeabi_d*, __aeabi_*2d, __*df3,
...), the double functions of libm (sin, cos, exp, sqrt, ... without the f suffix), any
double-precision FPU instruction (.f64), and indirect calls (the graph would be incomplete).
On a single-precision FPU (Cortex-M4F, FPv5-SP) each of them would be a software routine of
tens to hundreds of cycles in the interrupt. --expect-double reverses the verdict (the test
that shows the check fires).
"""
import re
import subprocess
import sys

SOFT_DOUBLE = re.compile(r"^(__aeabi_(d\w+|[ilfu]\w*2d|l2d|ul2d)|__\w+df[23]|__extendsfdf2|__truncdfsf2"
                         r"|__float\w*df|__fix\w*df\w*)$")
LIBM_DOUBLE = re.compile(r"^(sin|cos|tan|asin|acos|atan|atan2|exp|expm1|log|log1p|pow|sqrt|hypot|"
                         r"sinh|cosh|tanh|fmod|cbrt|__(?:ieee754|kernel)_\w+(?<!f))$")  # ...f: the float ones
FUNC = re.compile(r"^([0-9a-f]+) <(.+)>:$")
CALL = re.compile(r"\s(bl|blx|b(?:eq|ne|cs|cc|hs|lo|mi|pl|vs|vc|hi|ls|ge|lt|gt|le)?(?:\.w|\.n)?)"
                  r"\s+[0-9a-f]+ <(.+)>$")
LOCAL = re.compile(r"\+0x[0-9a-f]+$")  # a branch inside a function: <name+0x1a>
INDIRECT = re.compile(r"\sblx\s+r\d+|\sbx\s+r(?!14|lr)\d+")


def main(objdump: str, image: str, roots: list[str], expect_double: bool = False) -> int:
    text = subprocess.run([objdump, "-d", "-C", "--no-show-raw-insn", image], check=True,
                          capture_output=True, text=True).stdout
    calls: dict[str, set[str]] = {}
    problems: dict[str, list[str]] = {}
    current = None
    for line in text.splitlines():
        m = FUNC.match(line)
        if m:
            current = m.group(2)
            calls.setdefault(current, set())
            problems.setdefault(current, [])
            continue
        if current is None:
            continue
        c = CALL.search(line)
        if c and c.group(2) != current and not LOCAL.search(c.group(2)):
            calls[current].add(c.group(2))
        if ".f64" in line:
            problems[current].append("double-precision instruction: " + line.strip())
        if INDIRECT.search(line):
            problems[current].append("indirect call: " + line.strip())
    start = [f for f in calls if any(re.search(r, f) for r in roots)]
    if not start:
        print(f"{image}: no function matches {roots}")
        return 1
    seen, stack, bad = set(), list(start), []
    while stack:
        f = stack.pop()
        if f in seen:
            continue
        seen.add(f)
        name = f.split("(")[0]
        if SOFT_DOUBLE.match(name) or LIBM_DOUBLE.match(name):
            bad.append(f"calls {f}")
            continue
        bad += [f"{f}: {p}" for p in problems.get(f, [])]
        stack += calls.get(f, ())
    if expect_double:
        print(f"{image}: {len(bad)} uses of double precision found" if bad else
              f"{image}: no double precision found, although expected")
        return 0 if bad else 1
    if bad:
        print(f"{image}: double precision in the per-sample code:\n  " + "\n  ".join(sorted(set(bad))))
        return 1
    print(f"{image}: {len(seen)} functions reachable from {len(start)} roots, single precision only")
    return 0


if __name__ == "__main__":
    args = sys.argv[1:]
    expect = bool(args) and args[0] == "--expect-double"
    if expect:
        args = args[1:]
    if len(args) < 3:
        sys.exit(__doc__)
    sys.exit(main(args[0], args[1], args[2:], expect))
