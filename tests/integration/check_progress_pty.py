#!/usr/bin/env python3
"""Progress of `skelfit fit` on a terminal: stderr is a pseudo-terminal here (stdout a pipe).

Checks that the fit rewrites one progress line in place on stderr ("skelfit fit: global motion
 42%, about 3 s left"), naming its stages in order, with a time left once a stage has run a
while, and erases it before it ends; that stdout holds only the summary line; and that with
--quiet nothing at all is written to the terminal. Exits non-zero on any mismatch.
"""

import argparse
import os
import pathlib
import pty
import re
import subprocess
import sys

PROGRESS = re.compile(r"skelfit fit: (local|global) [a-z]+ +[0-9]{1,3}%(, about [0-9]+ s left)?")
SUMMARY = re.compile(r"fit: stages local\+global, [0-9]+ frames, marker residual RMS "
                     r"[0-9]+\.[0-9]{2} mm, worst joint precision [0-9]+\.[0-9]{2} mm \([^)]+\), "
                     r"[0-9]+\.[0-9]{2} s -> .*\n")


def run_on_terminal(arguments):
    """Runs a command with stderr on a pseudo-terminal: (exit code, stdout, terminal bytes)."""
    master, slave = pty.openpty()
    process = subprocess.Popen(arguments, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=slave)
    os.close(slave)
    terminal = b""
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # EIO: the last writer closed the terminal
            break
        if not chunk:
            break
        terminal += chunk
    stdout = process.stdout.read()
    process.wait()
    os.close(master)
    return process.returncode, stdout.decode(), terminal.decode(errors="replace")


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--skelfit", required=True)
    parser.add_argument("--data", required=True)
    parser.add_argument("--work", required=True)
    arguments = parser.parse_args()
    gym = pathlib.Path(arguments.data).resolve().parents[1] / "resources" / "demo" / "gym.c3d"
    work = pathlib.Path(arguments.work)
    work.mkdir(parents=True, exist_ok=True)
    failures = []

    code, stdout, terminal = run_on_terminal(
        [arguments.skelfit, "fit", str(gym), "--threads", "2", "--out", str(work / "fit")])
    if code != 0:
        failures.append(f"fit exited {code}: {terminal!r}")
    frames = [frame.replace("\x1b[K", "") for frame in terminal.split("\r")]
    frames = [frame for frame in frames if frame]
    if not frames:
        failures.append("no progress on the terminal")
    bad = [frame for frame in frames if not PROGRESS.fullmatch(frame)]
    if bad:
        failures.append(f"{len(bad)} progress lines not as expected, first {bad[0]!r}")
    stages = []
    for frame in frames:
        match = PROGRESS.fullmatch(frame)
        if match:
            stage = " ".join(frame.split(" ")[2:4])
            if not stages or stages[-1] != stage:
                stages.append(stage)
    if not stages or not stages[0].startswith("local ") or not any(
            stage.startswith("global ") for stage in stages):
        failures.append(f"stages shown: {stages}")
    if not any("s left" in frame for frame in frames):
        failures.append("no time left shown")
    if not terminal.endswith("\r\x1b[K"):
        failures.append(f"the progress line is not erased at the end: {terminal[-60:]!r}")
    if not SUMMARY.fullmatch(stdout):
        failures.append(f"stdout is not the summary line: {stdout!r}")
    print(f"terminal: {len(frames)} progress lines, stages {', '.join(stages)}")

    code, stdout, terminal = run_on_terminal(
        [arguments.skelfit, "fit", str(gym), "--threads", "2", "--quiet", "--out",
         str(work / "quiet")])
    if code != 0 or terminal != "":
        failures.append(f"--quiet: exit {code}, terminal {terminal[:200]!r}")
    if not SUMMARY.fullmatch(stdout):
        failures.append(f"--quiet: stdout is not the summary line: {stdout!r}")

    for failure in failures:
        print(f"FAILED  {failure}")
    print(f"progress on a terminal: {'ok' if not failures else 'FAILED'}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
