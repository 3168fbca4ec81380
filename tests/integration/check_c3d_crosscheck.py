#!/usr/bin/env python3
"""Cross-checks SkelFit's C3D reader against the independent ezc3d reader.

For every .c3d file under DATA/c3d (recursively), `skelfit info` must agree with ezc3d on the frame
count, marker count, labels, rate and first frame, and the positions written by
`skelfit convert FILE out.trc` must agree with ezc3d's points (converted to mm) sample by
sample, including which samples are missing. Files ezc3d cannot read (MIPS byte order) are
compared against SkelFit's reading of their Intel twin instead. Files listed in EXPECTED_ERRORS
must be rejected with the given problem.

Exits non-zero on any mismatch and prints a summary.
"""

import argparse
import json
import math
import os
import pathlib
import subprocess
import sys
import warnings

# Files that must be rejected, with a piece of the expected message (none at present: the two
# that once were, Optotrak.c3d with a data section cut short and duplicate_labels.c3d, are read
# as ezc3d reads them, with warnings).
EXPECTED_ERRORS = {}

# ezc3d cannot read MIPS (SGI) files: name fragments mapping them to their Intel twin.
MIPS_TWINS = [("sgi_", "pc_"), ("Eb015si", "Eb015pi"), ("Eb015sr", "Eb015pr")]

UNIT_TO_MM = {"mm": 1.0, "cm": 10.0, "m": 1000.0, "": 1.0}


def run_skelfit(skelfit, *args):
    return subprocess.run([skelfit, *args], capture_output=True, text=True, check=False)


def read_trc(path):
    """Parses a TRC file: (labels, first frame, frames as lists of per-marker (x, y, z) or None)."""
    with open(path, encoding="utf-8") as handle:
        lines = handle.read().split("\n")
    header = dict(zip(lines[1].split("\t"), lines[2].split("\t")))
    markers = int(header["NumMarkers"])
    names = lines[3].split("\t")
    labels = [names[2 + 3 * m].strip() for m in range(markers)]
    frames = []
    first = None
    for line in lines[5:]:
        if not line.strip():
            continue
        fields = line.split("\t")
        if first is None:
            first = int(fields[0])
        row = []
        for m in range(markers):
            values = fields[2 + 3 * m: 5 + 3 * m]
            if len(values) < 3 or any(v.strip() == "" for v in values):
                row.append(None)
            else:
                row.append(tuple(float(v) for v in values))
        frames.append(row)
    return labels, first, frames


def skelfit_reading(skelfit, path, work):
    """SkelFit's info JSON and TRC positions for a file, or raises RuntimeError."""
    info = run_skelfit(skelfit, "info", str(path))
    if info.returncode != 0:
        raise RuntimeError(info.stderr.strip())
    summary = json.loads(info.stdout)
    work.mkdir(parents=True, exist_ok=True)
    trc = work / (path.stem + ".trc")
    converted = run_skelfit(skelfit, "convert", str(path), str(trc))
    if converted.returncode != 0:
        raise RuntimeError("convert failed: " + converted.stderr.strip())
    labels, first, frames = read_trc(trc)
    return summary, labels, first, frames


def unique_labels(labels):
    """Repeated non-empty labels renamed as SkelFit does: the first free suffix _2, _3..."""
    used = set(labels)
    seen = set()
    out = []
    for label in labels:
        if label and label in seen:
            suffix = 2
            while f"{label}_{suffix}" in used:
                suffix += 1
            label = f"{label}_{suffix}"
            used.add(label)
        seen.add(label)
        out.append(label)
    return out


def ezc3d_reading(path):
    """The same quantities from ezc3d: (summary dict, frames of per-marker positions in mm)."""
    import ezc3d  # pylint: disable=import-outside-toplevel

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c3d = ezc3d.c3d(str(path))
    parameters = c3d["parameters"]
    point = parameters["POINT"]
    labels = [str(label).strip() for label in point["LABELS"]["value"]]
    extra = 2
    while len(labels) < int(point["USED"]["value"][0]) and f"LABELS{extra}" in point:
        labels += [str(label).strip() for label in point[f"LABELS{extra}"]["value"]]
        extra += 1
    labels = unique_labels(labels)
    units = point.get("UNITS", {}).get("value", [])
    scale = UNIT_TO_MM[str(units[0]).strip().lower()] if len(units) else 1.0
    points = c3d["data"]["points"]  # 4 x markers x frames, NaN when missing
    count = points.shape[2]
    frames = []
    for f in range(count):
        row = []
        for m in range(points.shape[1]):
            xyz = points[0:3, m, f]
            if any(math.isnan(v) or math.isinf(v) for v in xyz):
                row.append(None)
            else:
                row.append(tuple(float(v) * scale for v in xyz))
        frames.append(row)
    rate = point.get("RATE", {}).get("value", [])
    summary = {
        "markers": points.shape[1],
        "labels": labels[: points.shape[1]],
        "frames": count,
        # POINT:RATE, falling back to the header (force-plate-only exports leave the header 0).
        "rate": float(rate[0]) if len(rate) else float(c3d["header"]["points"]["frame_rate"]),
        # ezc3d numbers frames from 0; C3D headers (and SkelFit) from 1.
        "first_frame": int(c3d["header"]["points"]["first_frame"]) + 1,
    }
    return summary, frames


def compare_positions(ours, theirs, labels):
    """First mismatch between two frame lists, or None."""
    if len(ours) != len(theirs):
        return f"{len(ours)} frames in the TRC, {len(theirs)} in the reference"
    for f, (row, reference) in enumerate(zip(ours, theirs)):
        for m, (a, b) in enumerate(zip(row, reference)):
            if (a is None) != (b is None):
                state = "missing" if a is None else "seen"
                return f"frame {f} marker {labels[m]}: {state} here, not in the reference"
            if a is None:
                continue
            for k in range(3):
                tolerance = 1e-3 + 1e-6 * abs(b[k])
                if abs(a[k] - b[k]) > tolerance:
                    return (f"frame {f} marker {labels[m]} axis {'xyz'[k]}: "
                            f"{a[k]} here, {b[k]} in the reference")
    return None


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--skelfit", required=True)
    parser.add_argument("--data", required=True)
    parser.add_argument("--work", required=True)
    arguments = parser.parse_args()

    try:
        import ezc3d  # noqa: F401 pylint: disable=import-outside-toplevel,unused-import
    except ImportError:
        print("ezc3d is not installed: cannot cross-check")
        return 1

    data = pathlib.Path(arguments.data)
    work = pathlib.Path(arguments.work)
    work.mkdir(parents=True, exist_ok=True)
    # The marker files live in DATA/c3d; DATA itself is searched when given that folder or
    # another collection.
    root = data / "c3d" if (data / "c3d").is_dir() else data
    files = sorted(p for p in root.rglob("*") if p.suffix.lower() == ".c3d")
    if not files:
        print(f"no .c3d files under {data}")
        return 1

    failures = []
    checked = 0
    for path in files:
        name = path.relative_to(data)
        expected_error = EXPECTED_ERRORS.get(path.name)
        if expected_error is not None:
            info = run_skelfit(arguments.skelfit, "info", str(path))
            line = info.stderr.strip()
            if (info.returncode == 2 and expected_error in line and str(path) in line
                    and len(line.splitlines()) == 1):
                print(f"ok      {name}: rejected as expected ({line})")
            else:
                failures.append(f"{name}: expected rejection '{expected_error}', got exit "
                                f"{info.returncode} {line!r}")
            checked += 1
            continue
        try:
            summary, trc_labels, trc_first, trc_frames = skelfit_reading(
                arguments.skelfit, path, work)
        except RuntimeError as error:
            failures.append(f"{name}: skelfit cannot read it: {error}")
            continue

        reference_name = "ezc3d"
        try:
            reference, reference_frames = ezc3d_reading(path)
        except Exception:  # pylint: disable=broad-except
            twin = None
            for fragment, replacement in MIPS_TWINS:
                if fragment in path.name:
                    candidate = path.with_name(path.name.replace(fragment, replacement))
                    if candidate.exists():
                        twin = candidate
            if twin is None:
                failures.append(f"{name}: ezc3d cannot read it and it has no Intel twin")
                continue
            reference_name = f"skelfit reading of {twin.name}"
            try:
                twin_summary, _, _, reference_frames = skelfit_reading(
                    arguments.skelfit, twin, work / "twin")
            except RuntimeError as error:
                failures.append(f"{name}: cannot read the Intel twin {twin.name}: {error}")
                continue
            reference = {key: twin_summary[key]
                         for key in ("markers", "labels", "frames", "rate", "first_frame")}

        problems = []
        if summary["first_frame"] == 0 and reference["first_frame"] == 1:
            # A header first frame of 0 (invalid, frames count from 1): SkelFit reports it as
            # written, ezc3d clamps its 0-based number to 0.
            reference["first_frame"] = 0
        for key in ("markers", "labels", "frames", "first_frame"):
            if summary[key] != reference[key]:
                problems.append(f"{key}: {summary[key]!r} here, {reference[key]!r} in {reference_name}")
        no_reference_rate = reference["rate"] == 0 and reference["markers"] == 0
        if not no_reference_rate and not math.isclose(summary["rate"], reference["rate"],
                                                      rel_tol=1e-6):
            problems.append(f"rate: {summary['rate']} here, {reference['rate']} in {reference_name}")
        if trc_labels != summary["labels"] or trc_first != summary["first_frame"]:
            problems.append("the converted TRC's labels or first frame differ from `info`")
        mismatch = compare_positions(trc_frames, reference_frames, summary["labels"])
        if mismatch:
            problems.append(f"positions vs {reference_name}: {mismatch}")
        samples = sum(len(row) for row in trc_frames)
        missing = sum(1 for row in trc_frames for sample in row if sample is None)
        if samples and not math.isclose(summary["missing_fraction"], missing / samples,
                                        rel_tol=1e-9, abs_tol=1e-12):
            problems.append("missing_fraction disagrees with the converted TRC")
        checked += 1
        if problems:
            failures.append(f"{name}: " + "; ".join(problems))
        else:
            print(f"ok      {name}: {summary['frames']} frames, {summary['markers']} markers, "
                  f"first frame {summary['first_frame']}, vs {reference_name}")

    print()
    for failure in failures:
        print(f"FAILED  {failure}")
    print(f"{checked} of {len(files)} C3D files checked, {len(failures)} failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
