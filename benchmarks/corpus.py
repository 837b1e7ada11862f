"""The table of docs/corpus.md: ``compare --robot NAME`` with its defaults over the corpus.

For every name of the corpus (``tests/test_corpus.py``, so the test extra must
be installed: example-robot-data's fixed-base arms and the arms of its
floating-base robots, the installed ones)
it runs ``redundancy compare --robot NAME --json --no-figures`` in this
process and prints one markdown row: joints, the chosen start [deg; m for a
prismatic joint], the lines run (with their length when it is not the
default 0.3 m), the stable laws' largest tracking error [mm], the other
laws' divergences (the count of lines; the time when every one of them
stopped at the same step within the first 10 ms) and the lines skipped,
with their reason's kind.

Usage::

    python benchmarks/corpus.py            # the table on stdout, progress on stderr
    python benchmarks/corpus.py ur5 panda  # some names only
"""

from __future__ import annotations

import contextlib
import io
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_corpus import CORPUS, STABLE  # noqa: E402

from redundancy.cli.main import main  # noqa: E402
from redundancy.laws import LAWS  # noqa: E402
from redundancy.model.robot import load_robot  # noqa: E402
from redundancy.studies.suites_spatial import DEFAULT_LENGTH  # noqa: E402

#: How the table names a robot whose run is not simply its name.
LABELS = {
    "baxter": "baxter (left arm)",
    "panda": "panda (its suite)",
    "tiago": "tiago (torso + arm)",
    "anymal_kinova": "anymal_kinova (arm, base fixed)",
    "b1_z1": "b1_z1 (arm, base fixed)",
    "bluevolta_bravo7_no_ee": "bluevolta_bravo7_no_ee (base fixed)",
    "falcon_bravo7_no_ee": "falcon_bravo7_no_ee (base fixed)",
    "hextilt": "hextilt (arm, base fixed)",
    "so100": "so100 (base fixed)",
    "so101": "so101 (base fixed)",
}

#: A skipped line's reason, by the first of these words it contains.
SKIP_KINDS = (
    ("torso", "torso limit"),
    ("singular", "singularity"),
    ("limit", "joint limits"),
    ("reach", "unreachable"),
)


#: The first word of every divergence's reason met (``joint``: a joint speed above the limit).
WHY: set[str] = set()


def compare_json(name: str) -> dict:
    """``redundancy compare --robot NAME --json --no-figures``'s output, parsed."""
    out = io.StringIO()
    argv = ["compare", "--robot", name, "--json", "--no-figures", "--no-progress"]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        code = main(argv)
    if code != 0:
        raise RuntimeError(f"compare --robot {name} exited with {code}")
    return json.loads(out.getvalue())


def start_text(robot, q0: list[float]) -> str:
    kinds = [joint.shortname() for joint in robot.model.joints[1:]]
    prismatic = [kind.startswith("JointModelP") for kind in kinds]
    values = [
        f"{v:.3f} m" if is_prismatic else f"{np.rad2deg(v):.0f}"
        for v, is_prismatic in zip(q0, prismatic, strict=True)
    ]
    return "(" + ", ".join(values) + ")"


def skip_kind(reason: str) -> str:
    lowered = reason.lower()
    return next((kind for word, kind in SKIP_KINDS if word in lowered), reason)


def row(name: str) -> str:
    report = compare_json(name)
    runs = report["runs"]
    if not runs:
        raise RuntimeError(f"{name}: no line ran ({report['skipped']})")
    paths = list(dict.fromkeys(run["path"] for run in runs))
    first = runs[0]  # every line of a robot has the same length and start
    robot = load_robot(name)
    goal = np.array(first["goal"])
    start = robot.terms(np.array(first["q0"])).x[: len(goal)]
    length = float(np.linalg.norm(goal - start))
    lines = str(len(paths))
    if abs(length - DEFAULT_LENGTH) > 5e-3 and name != "panda":
        lines += f" ({length:.2f} m)"
    stable = [run for run in runs if run["law"] in STABLE]
    unstable = [run["path"] + " " + run["law"] for run in stable if run["diverged"]]
    if unstable:
        raise RuntimeError(f"{name}: a stable law diverged: {unstable}")
    err_mm = 1e3 * max(run["max_err"] for run in stable)
    diverged: dict[str, list[float]] = {law: [] for law in LAWS}
    for run in runs:
        if run["diverged"]:
            diverged[run["law"]].append(run["diverged_at"])
            WHY.add(run["diverged_reason"].split(" at ")[0].split(" ")[0])
    parts = []
    for law, times in diverged.items():
        if not times:
            continue
        text = f"{law} {len(times)}"
        if len(set(times)) == 1 and times[0] <= 0.010 + 1e-12:
            text += f" (at {times[0]:.3f} s)"
        parts.append(text)
    by_kind: dict[str, list[str]] = defaultdict(list)
    for skipped in report["skipped"]:
        by_kind[skip_kind(skipped["reason"])].append(skipped["path"])
    skipped_text = "; ".join(f"{', '.join(p)}: {kind}" for kind, p in by_kind.items())
    cells = [
        LABELS.get(name, name),
        str(len(first["q0"])),
        start_text(robot, first["q0"]),
        lines,
        f"{err_mm:.3f}",
        ", ".join(parts) or "none",
        skipped_text or "-",
    ]
    return "| " + " | ".join(cells) + " |"


def main_corpus(names: list[str]) -> int:
    print(
        "| robot | joints | start [deg] | lines run | stable laws' max_err [mm] "
        "| diverged (lines) | skipped |"
    )
    print("|---|---|---|---|---|---|---|")
    start = time.perf_counter()
    for name in names or CORPUS:
        began = time.perf_counter()
        print(row(name), flush=True)
        print(f"{name}: {time.perf_counter() - began:.1f} s", file=sys.stderr)
    print(f"all: {time.perf_counter() - start:.1f} s", file=sys.stderr)
    print(f"divergences' reasons begin with: {sorted(WHY)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main_corpus(sys.argv[1:]))
