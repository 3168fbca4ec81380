#!/usr/bin/env python3
"""Cross-checks the gap-filled C3D of `skelfit solve` with the independent ezc3d reader.

A generated actor's gym is calibrated (`skelfit fit --project`), a walk of the same actor is added
(`skelfit project add-trial`) and solved (`skelfit solve`). ezc3d must read `filled.c3d` with the
walk's labels followed by the joint names, every sample of a posed frame present, measured samples
equal to the walk's own (read by ezc3d too) and flagged as measured, and the filled samples and
joint centres flagged as not measured: SkelFit writes the residual word 1 for measured samples and
0 for filled ones, which ezc3d reads as residual 0 with, respectively without, a camera bit.

Exits non-zero on any mismatch.
"""

import argparse
import pathlib
import shutil
import subprocess
import sys
import warnings


def run(*args):
    result = subprocess.run([str(a) for a in args], capture_output=True, text=True, check=False)
    if result.returncode != 0:
        sys.exit(f"{' '.join(map(str, args))} failed ({result.returncode}): {result.stderr}")
    return result


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--skelfit", required=True)
    parser.add_argument("--data", required=True)
    parser.add_argument("--work", required=True)
    arguments = parser.parse_args()
    try:
        import ezc3d  # noqa: PLC0415
        import numpy  # noqa: PLC0415
    except ImportError as error:
        sys.exit(f"ezc3d is needed for this check: {error}")
    warnings.simplefilter("ignore")
    skelfit = pathlib.Path(arguments.skelfit)
    gym_tool = skelfit.parent / "skelfit-gym"
    work = pathlib.Path(arguments.work)
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    common = ["--seed", "61", "--noise", "0.5", "--artefact", "6", "--gaps", "0.04"]
    run(gym_tool, "--out", work / "gym.c3d", "--seconds", "10", *common)
    run(gym_tool, "--out", work / "walk.c3d", "--seconds", "4", "--motion", "walk", "--take", "1",
        *common)
    project = work / "actor.skelfit"
    run(skelfit, "fit", work / "gym.c3d", "--project", project, "--out", work / "fit")
    run(skelfit, "project", "add-trial", project, work / "walk.c3d")
    run(skelfit, "solve", "--project", project, "--out", work / "solved")

    source = ezc3d.c3d(str(work / "walk.c3d"))
    filled = ezc3d.c3d(str(work / "solved" / "walk" / "filled.c3d"))
    labels = list(source["parameters"]["POINT"]["LABELS"]["value"])
    filled_labels = list(filled["parameters"]["POINT"]["LABELS"]["value"])
    failures = []
    if filled_labels[: len(labels)] != labels:
        failures.append("the walk's labels are not the first points of filled.c3d")
    joints = filled_labels[len(labels):]
    if joints[:3] != ["Hips", "Spine", "Spine1"]:
        failures.append(f"joint points expected after the markers, got {joints[:3]}")
    points = source["data"]["points"]
    out = filled["data"]["points"]
    residual_in = source["data"]["meta_points"]["residuals"][0]
    residual_out = filled["data"]["meta_points"]["residuals"][0]
    cameras_out = filled["data"]["meta_points"]["camera_masks"].any(axis=0)
    if out.shape[2] != points.shape[2]:
        failures.append(f"{out.shape[2]} frames, expected {points.shape[2]}")
    markers = len(labels)
    measured = residual_in >= 0
    finite_in = numpy.isfinite(points[:3]).all(axis=0)
    measured &= finite_in
    same = numpy.abs(out[:3, :markers] - points[:3]) <= 1e-3
    if not same.all(axis=0)[measured].all():
        failures.append("a measured sample changed")
    if not (cameras_out[:markers][measured] & (residual_out[:markers][measured] >= 0)).all():
        failures.append("a measured sample is not flagged as measured")
    gaps = ~measured
    if gaps.sum() == 0:
        failures.append("the walk has no gaps to fill")
    if not ((residual_out[:markers][gaps] == 0) & ~cameras_out[:markers][gaps]).all():
        failures.append("a filled sample is not flagged as filled")
    if not numpy.isfinite(out[:3, :markers][:, gaps]).all():
        failures.append("a gap was not filled")
    if not ((residual_out[markers:] == 0) & ~cameras_out[markers:]).all():
        failures.append("a joint centre is not flagged as computed")
    print(f"filled.c3d: {markers} markers + {len(joints)} joints, {points.shape[2]} frames, "
          f"{int(gaps.sum())} gap samples filled and flagged")
    for failure in failures:
        print("MISMATCH:", failure)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
