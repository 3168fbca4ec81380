#!/usr/bin/env python3
"""Cross-checks SkelFit's BVH writer against the independent bvhio reader.

`skelfit-gym` (built beside `skelfit`) writes the true motion of seeded synthetic trials as BVH
(`--bvh`) together with the truth (`--truth`: joint centres per frame in the Z-up lab, mm). The
BVH is read with bvhio, whose forward kinematics must place every joint within 0.5 mm of the
truth in every frame, once converted back (BVH Y up -> lab Z up: (x, y, z) -> (x, -z, y), and
units -> mm). The hierarchy (names, parents), frame count and frame time must match too.

Exits non-zero on any mismatch and prints a summary.
"""

import argparse
import json
import pathlib
import subprocess
import sys

TOLERANCE_MM = 0.5
UNIT_TO_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0}
CASES = [
    # (motion, seconds, BVH units, seed)
    ("gym", 8.0, "cm", 3),
    ("walk", 4.0, "m", 4),
    ("reach", 4.0, "mm", 5),
]


def bvh_to_lab(point, unit_mm):
    """BVH world (Y up) to the Z-up lab, mm."""
    x, y, z = point
    return (unit_mm * x, -unit_mm * z, unit_mm * y)


def check_case(gym, work, motion, seconds, units, seed, bvhio):
    stem = work / f"{motion}-{units}"
    trial, truth_file, bvh_file = (stem.with_suffix(s) for s in (".c3d", ".json", ".bvh"))
    command = [str(gym), "--out", str(trial), "--truth", str(truth_file), "--bvh", str(bvh_file),
               "--bvh-units", units, "--motion", motion, "--seconds", str(seconds),
               "--seed", str(seed), "--noise", "0"]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        return [f"{motion}: skelfit-gym failed ({result.returncode}): {result.stderr.strip()}"]
    truth = json.loads(truth_file.read_text(encoding="utf-8"))
    names = [a["name"] for a in truth["articulations"]]
    parents = {a["name"]: a["parent"] for a in truth["articulations"]}
    problems = []

    root = bvhio.readAsHierarchy(str(bvh_file))
    joints = {joint.Name: joint for joint, _, _ in root.layout()}
    if sorted(joints) != sorted(names):
        return [f"{motion}: BVH joints {sorted(joints)} != template {sorted(names)}"]
    for name, joint in joints.items():
        parent = joint.Parent.Name if joint.Parent is not None else None
        if parent != parents[name]:
            problems.append(f"{motion}: {name} has parent {parent}, expected {parents[name]}")
    container = bvhio.readAsBvh(str(bvh_file))
    frames = truth["frames"]
    if container.FrameCount != frames:
        problems.append(f"{motion}: {container.FrameCount} BVH frames, truth has {frames}")
    if abs(container.FrameTime - 1.0 / truth["rate"]) > 1e-6:
        problems.append(f"{motion}: frame time {container.FrameTime} for rate {truth['rate']}")

    unit_mm = UNIT_TO_MM[units]
    worst = (0.0, None, None)
    for frame in range(min(frames, container.FrameCount)):
        root.loadPose(frame)
        expected = truth["joints"][frame]
        for index, name in enumerate(names):
            got = bvh_to_lab(joints[name].PositionWorld, unit_mm)
            error = sum((g - e) ** 2 for g, e in zip(got, expected[index])) ** 0.5
            if error > worst[0]:
                worst = (error, frame, name)
    print(f"{motion} ({units}): {frames} frames, {len(names)} joints, "
          f"largest joint error {worst[0]:.2e} mm (frame {worst[1]}, {worst[2]})")
    if worst[0] > TOLERANCE_MM:
        problems.append(f"{motion}: joint {worst[2]} frame {worst[1]} off by {worst[0]:.3f} mm")
    return problems


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skelfit", required=True, help="path of the skelfit executable")
    parser.add_argument("--data", required=True, help="tests/data (unused: trials are generated)")
    parser.add_argument("--work", required=True, help="scratch directory")
    args = parser.parse_args()
    try:
        import bvhio  # pylint: disable=import-outside-toplevel
    except ImportError:
        print("bvhio is not installed: cannot cross-check", file=sys.stderr)
        return 1
    gym = pathlib.Path(args.skelfit).resolve().parent / "skelfit-gym"
    if not gym.exists():
        print(f"{gym} not found (build the skelfit-gym target)", file=sys.stderr)
        return 1
    work = pathlib.Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    problems = []
    for motion, seconds, units, seed in CASES:
        problems += check_case(gym, work, motion, seconds, units, seed, bvhio)
    for problem in problems:
        print("MISMATCH:", problem)
    print(f"{len(CASES)} BVH files checked, {len(problems)} problems")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
