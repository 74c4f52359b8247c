"""Compare ``summary.json`` files number by number, times, dates and versions aside.

Used to check that a refactoring left behaviour unchanged: every number must agree within
1e-9 absolute + 1e-7 relative, settling times within one control period.

    python tools/compare_summaries.py BEFORE/summary.json AFTER/summary.json [MORE PAIRS …]

Exit status 0 when every pair agrees, 1 otherwise (the differences are printed).
"""

from __future__ import annotations

import json
import math
import sys

#: Keys that differ between runs by nature.
SKIP = {"created", "wall_time_s", "timing", "electrolocation_version"}


def differences(before: object, after: object, path: str, period: float) -> list[str]:
    """Where ``after`` differs from ``before`` beyond the tolerances (dotted paths)."""
    found: list[str] = []
    if isinstance(before, dict) and isinstance(after, dict):
        if set(before) != set(after):
            found.append(f"{path}: keys differ {sorted(set(before) ^ set(after))}")
        for key in before:
            if key not in SKIP and key in after:
                found += differences(before[key], after[key], f"{path}.{key}", period)
    elif isinstance(before, list) and isinstance(after, list):
        if len(before) != len(after):
            return [f"{path}: lengths {len(before)} != {len(after)}"]
        for i, (x, y) in enumerate(zip(before, after, strict=True)):
            found += differences(x, y, f"{path}[{i}]", period)
    elif (isinstance(before, (int, float)) and not isinstance(before, bool)
          and isinstance(after, (int, float)) and not isinstance(after, bool)):
        tolerance = period if "settling" in path else 1e-9 + 1e-7 * abs(before)
        if not (abs(before - after) <= tolerance
                or (math.isnan(before) and math.isnan(after))):
            found.append(f"{path}: {before!r} != {after!r}")
    elif before != after:
        found.append(f"{path}: {before!r} != {after!r}")
    return found


def main(argv: list[str]) -> int:
    """Compare the pairs of files in ``argv``; print a verdict per pair."""
    if len(argv) < 2 or len(argv) % 2:
        print(__doc__)
        return 2
    failed = 0
    for before_path, after_path in zip(argv[::2], argv[1::2], strict=True):
        with open(before_path, encoding="utf-8") as a, open(after_path, encoding="utf-8") as b:
            before, after = json.load(a), json.load(b)
        period = before.get("rig", {}).get("control_period", 0.05)
        found = differences(before, after, "", period)
        print(f"{before_path} vs {after_path}: "
              + ("identical within tolerance" if not found else f"{len(found)} differences"))
        for line in found[:20]:
            print("   ", line)
        failed += bool(found)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
