#pragma once
// Sub-commands of the `skelfit` command-line tool. Each takes the arguments after its name and
// returns the process exit code: 0 success, 1 a failed job, 2 bad input or bad usage.

#include <string>
#include <vector>

namespace skelfit::cli {

using Arguments = std::vector<std::string>;

/// Exit codes of the command-line contract.
enum ExitCode { kExitOk = 0, kExitFailed = 1, kExitBadInput = 2 };

int runInfo(const Arguments& arguments);
/// skelfit convert IN OUT [--processor intel|dec|mips] [--storage float|int] [--units mm|cm|m]
int runConvert(const Arguments& arguments);

/// skelfit fit TRIAL [--template T] [--markerset M] [--stage local] [--symmetric]
/// [--bvh-units mm|cm|m] [--threads N] --out DIR
int runFit(const Arguments& arguments);

/// skelfit solve --project FILE [TRIAL...] [--bvh-units mm|cm|m] [--threads N]
/// [--update-project] --out DIR
int runSolve(const Arguments& arguments);

/// skelfit markerset FILE [--template T]: prints a marker set (bundled name, JSON, VSK, VST) as
/// marker-set JSON.
int runMarkerSet(const Arguments& arguments);

/// skelfit project list|add-trial|remove-trial|relink-trial FILE ...
int runProject(const Arguments& arguments);

/// Prints "skelfit: <message>" on stderr.
void printError(const std::string& message);

}  // namespace skelfit::cli
