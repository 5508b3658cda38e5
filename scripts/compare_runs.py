"""Which runs of a study reproduce earlier recordings of the same run, bit for bit.

A study folder's ``runs/<name>/curve.json`` holds a run's spec, its learning curve, its final
evaluation and its exploration's clipped share. For every run of ``STUDY``, this looks for the
run of the same name and spec in each ``EARLIER`` study folder and compares the two records,
everything but the process id and the wall time. A run equal to every earlier recording of it
says the code it ran on gives the same result as the code they ran on; one that differs says
which recordings a README table must not mix with it.

    python scripts/compare_runs.py results/final-v3 results/benchmark-v3-ten results/benchmark-v3
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

IGNORED = ("pid", "wall_time_s")  # what differs between two processes running the same run


def record(path: Path) -> dict:
    run = json.loads(path.read_text())
    for key in IGNORED:
        run.pop(key, None)
    return run


def compare(study: Path, earlier: list[Path]) -> dict[str, list[tuple[str, bool]]]:
    """Per run of ``study``: ``(earlier folder, equal)`` for each earlier recording of it."""
    found = {}
    for path in sorted(study.glob("runs/*/curve.json")):
        name, mine = path.parent.name, record(path)
        found[name] = []
        for folder in earlier:
            theirs_path = folder / "runs" / name / "curve.json"
            if theirs_path.exists():
                theirs = record(theirs_path)
                if theirs.get("spec") == mine.get("spec"):
                    found[name].append((folder.name, theirs == mine))
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("study", type=Path)
    parser.add_argument("earlier", type=Path, nargs="+")
    args = parser.parse_args(argv)
    for folder in (args.study, *args.earlier):
        if not (folder / "runs").is_dir():
            print(f"error: {folder} has no runs/ folder (not a study's --out)", file=sys.stderr)
            return 2
    found = compare(args.study, args.earlier)
    equal = [name for name, matches in found.items() if matches and all(ok for _, ok in matches)]
    differ = {name: m for name, m in found.items() if m and not all(ok for _, ok in m)}
    new = [name for name, matches in found.items() if not matches]
    print(
        f"{len(found)} runs: {len(equal)} equal to every earlier recording of them, "
        f"{len(differ)} not, {len(new)} not recorded before"
    )
    for name, matches in differ.items():
        same = ", ".join(folder for folder, ok in matches if ok) or "none"
        other = ", ".join(folder for folder, ok in matches if not ok)
        print(f"  {name}: differs from {other}; equal to {same}")
    if new:
        print("  not recorded before: " + " ".join(new))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
