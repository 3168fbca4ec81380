// skelfit: the command-line tool. Its commands, flags and outputs are a stable contract.

#include <iostream>
#include <string>

#include "Commands.h"
#include "skelfit/core/JsonDocument.h"

namespace skelfit::cli {

// Characters of a message after "skelfit: " (with "..." when cut, the line stays under 300).
constexpr size_t kMaxErrorCharacters = 280;

// One line, under 300 characters whatever the input put into the message (control characters
// and bytes that are not UTF-8 escaped, long messages cut).
void printError(const std::string& message) {
  std::cerr << "skelfit: " << skelfit::shortenedForMessage(message, kMaxErrorCharacters) << "\n";
}

namespace {

constexpr const char* kUsage = R"(usage: skelfit COMMAND [ARGS]

Fits an actor's anatomical skeleton to optical motion-capture marker data.

Commands:
  info FILE        print one JSON object describing a marker trial (.c3d or .trc):
                   markers, labels, frames, rate, units, first_frame, missing_fraction
  convert IN OUT   rewrite a marker trial as .c3d or .trc (by OUT's extension); C3D options:
                   --processor intel|dec|mips, --storage float|int, --units mm|cm|m
  fit TRIAL --out DIR
                   fit the template to a trial and write DIR/joints.csv (per-frame joint
                   centres, lab mm), DIR/skeleton.bvh (fitted skeleton and motion),
                   DIR/report.json (bones with uncertainty, per-joint precision, residuals,
                   warnings, timings) and, after the global stage, DIR/fitted.c3d (joint
                   centres and fitted markers); --template humanoid|FILE,
                   --markerset cmu41|plugin-gait|opensim-gait2354|FILE,
                   --stage local|global (default global: the local technique, then the
                   whole-skeleton refinement),
                   --symmetric (left/right bones equal), --bvh-units mm|cm|m (default cm),
                   --envelope FILE.obj|.ply|.stl|.glb (skin envelope), --project FILE.skelfit
                   (record the session; with no TRIAL, run it from the project), --threads N
                   (default all cores; the outputs are the same for any N), --vsk FILE.vsk
                   (the calibrated Vicon subject), --extras rigid-sets|none (points outside
                   the marker set fitted on their rigid sets' segment, the default, or left
                   out); --template and --markerset also read Vicon subjects (.vsk, .vst)
  solve --project FILE.skelfit [TRIAL...] --out DIR
                   solve session trials with the project's fitted skeleton (all of them when
                   no TRIAL is named; TRIAL is a trial id, "gym", the path of a project trial
                   or another trial file); per trial DIR/<id>/ receives skeleton.bvh,
                   joints.csv, report.json (per-frame residuals, flagged frames, per-marker
                   RMS, timings) and filled.c3d (gaps filled from the skeleton, flagged with
                   residual 0, joint centres added); --bvh-units mm|cm|m (default cm),
                   --threads N, --update-project (record each trial's solve state); exit 1
                   naming the trials that failed
  markerset FILE [--template humanoid|FILE]
                   print a marker set (a bundled name, a JSON file, a Vicon .vsk or .vst) as
                   SkelFit understands it, as marker-set JSON; a Vicon subject's markers are
                   converted into the template's segment frames (default humanoid)
  project list FILE.skelfit
                   one line per session trial: id, state (not-solved, solved, failed,
                   stale), file (ok, missing, moved, changed), path, name; tab-separated
  project add-trial FILE.skelfit TRIAL [--id ID] [--name NAME]
                   add a session trial (by relative path and SHA-256); prints its id
  project remove-trial FILE.skelfit ID
  project relink-trial FILE.skelfit ID TRIAL
                   point a trial (or "gym") at another file

Options:
  --help           show this help and exit
  --version        show the version and exit
  --quiet          (fit, solve) no progress line on stderr; it is shown only when stderr is a
                   terminal. On success fit prints one summary line on stdout

Exit codes: 0 success, 1 a job failed, 2 bad input or usage (one line on stderr:
"skelfit: FILE: what is wrong").
)";

}  // namespace
}  // namespace skelfit::cli

int main(int argc, char** argv) {
  using namespace skelfit::cli;
  if (argc < 2) {
    std::cerr << kUsage;
    return kExitBadInput;
  }
  const std::string command = argv[1];
  Arguments rest(argv + 2, argv + argc);
  if (command == "--help" || command == "-h" || command == "help") {
    std::cout << kUsage;
    return kExitOk;
  }
  if (command == "--version") {
    std::cout << "skelfit " << SKELFIT_VERSION << "\n";
    return kExitOk;
  }
  if (command == "info") return runInfo(rest);
  if (command == "convert") return runConvert(rest);
  if (command == "fit") return runFit(rest);
  if (command == "solve") return runSolve(rest);
  if (command == "project") return runProject(rest);
  if (command == "markerset") return runMarkerSet(rest);
  printError("unknown command '" + command + "' (see skelfit --help)");
  return kExitBadInput;
}
