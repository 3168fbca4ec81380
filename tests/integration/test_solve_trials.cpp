// `skelfit solve --project FILE [TRIAL...] --out DIR` and `skelfit project ...`: a generated actor
// calibrated on its gym, then two further takes of other motions (walk, reach-and-squat) solved
// with the fitted skeleton; accuracy against the generator's truth, the gap-filled C3D, the
// recorded solve states, determinism and the error cases.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <nlohmann/json.hpp>
#include <set>

#include "GymGenerator.h"
#include "TestSupport.h"
#include "skelfit/core/FitQuality.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/TrialIO.h"

using namespace skelfit;
using namespace skelfit::test;
namespace fs = std::filesystem;

namespace {

// Joints whose centres the markers determine: hips, knees, ankles, shoulders, elbows, wrists.
const char* kEvaluatedJoints[] = {"LeftUpLeg",   "RightUpLeg",   "LeftLeg",  "RightLeg",
                                  "LeftFoot",    "RightFoot",    "LeftArm",  "RightArm",
                                  "LeftForeArm", "RightForeArm", "LeftHand", "RightHand"};

GymOptions takeOptions(GymMotion motion, unsigned take, double seconds) {
  GymOptions options;
  options.seed = 53;
  options.take = take;
  options.motion = motion;
  options.durationSeconds = seconds;
  options.noiseMm = 0.5;
  options.skinArtefactMm = 8.0;
  options.gapFraction = 0.03;
  return options;
}

struct Session {
  fs::path directory, project;
  GymTrial gym, walk, squat;
  CommandResult fit, addWalk, addSquat, solve;
};

// The actor's session: gym calibrated with `skelfit fit --project`, walk and squat added and
// solved with --update-project.
const Session& session() {
  static const Session s = [] {
    Session r;
    r.directory = scratchDirectory("solve-trials");
    fs::create_directories(r.directory / "data");
    r.gym = generateGym(takeOptions(GymMotion::kRangeOfMotion, 0, 16.0));
    r.walk = generateGym(takeOptions(GymMotion::kWalk, 1, 10.0));
    r.squat = generateGym(takeOptions(GymMotion::kReachAndSquat, 2, 10.0));
    writeC3d(r.gym.trial, r.directory / "data" / "gym.c3d");
    writeC3d(r.walk.trial, r.directory / "data" / "walk.c3d");
    writeC3d(r.squat.trial, r.directory / "data" / "squat.c3d");
    r.project = r.directory / "actor.skelfit";
    r.fit = runSkelfit({"fit", (r.directory / "data" / "gym.c3d").string(), "--project",
                        r.project.string(), "--out", (r.directory / "fit").string()});
    r.addWalk = runSkelfit(
        {"project", "add-trial", r.project.string(), (r.directory / "data" / "walk.c3d").string()});
    r.addSquat = runSkelfit({"project", "add-trial", r.project.string(),
                             (r.directory / "data" / "squat.c3d").string(), "--id", "squat",
                             "--name", "Reach and squat"});
    r.solve = runSkelfit({"solve", "--project", r.project.string(), "--out",
                          (r.directory / "solved").string(), "--update-project"});
    return r;
  }();
  return s;
}

// Mean over the evaluated joints of each joint's RMS distance to the truth (mm); every frame of
// joints.csv must be solved.
double jointRms(const fs::path& jointsCsv, const GymTrial& truth) {
  std::vector<std::string> names;
  const auto joints = readJointsCsv(jointsCsv, &names);
  EXPECT_EQ(static_cast<int>(joints.size()), truth.trial.frameCount());
  double sum = 0.0;
  for (const char* name : kEvaluatedJoints) {
    const int column =
        static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
    int frames = 0;
    sum += jointTrackRms(joints, column, truth.truth.joints, truth.truth.skeleton.find(name),
                         &frames);
    EXPECT_GT(frames, 0.95 * joints.size()) << name;
  }
  return sum / std::size(kEvaluatedJoints);
}

// The POINT residual word of every sample of a float-storage Intel C3D file as SkelFit writes it
// (no analog data): [frame][point].
std::vector<std::vector<float>> c3dResiduals(const fs::path& file) {
  const std::string bytes = readFileBytes(file);
  auto word = [&](int index) {
    return static_cast<int>(static_cast<unsigned char>(bytes.at(2 * index))) |
           (static_cast<int>(static_cast<unsigned char>(bytes.at(2 * index + 1))) << 8);
  };
  const int points = word(1), analog = word(2), first = word(3), last = word(4), start = word(8);
  EXPECT_EQ(analog, 0);
  float scale = 0.0f;
  std::memcpy(&scale, bytes.data() + 12, 4);
  EXPECT_LT(scale, 0.0f);  // float storage
  std::vector<std::vector<float>> residuals(last - first + 1, std::vector<float>(points));
  size_t offset = static_cast<size_t>(start - 1) * 512;
  for (auto& frame : residuals) {
    for (float& residual : frame) {
      std::memcpy(&residual, bytes.data() + offset + 12, 4);
      offset += 16;
    }
  }
  return residuals;
}

std::set<std::string> filesIn(const fs::path& directory) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(directory)) names.insert(entry.path().filename());
  return names;
}

}  // namespace

TEST(SolveTrials, SolvesEverySessionTrialIntoItsOwnDirectory) {
  const Session& s = session();
  ASSERT_EQ(s.fit.exitCode, 0) << s.fit.standardError;
  ASSERT_EQ(s.addWalk.exitCode, 0) << s.addWalk.standardError;
  EXPECT_EQ(s.addWalk.standardOutput, "walk\n");  // the id from the file name
  ASSERT_EQ(s.addSquat.exitCode, 0) << s.addSquat.standardError;
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const auto lines = splitLines(s.solve.standardOutput);
  ASSERT_EQ(lines.size(), 2u) << s.solve.standardOutput;
  EXPECT_EQ(lines[0].rfind("walk: solved 1200 frames (0 flagged), residual RMS ", 0), 0u)
      << lines[0];
  EXPECT_EQ(lines[1].rfind("squat: solved 1200 frames (0 flagged), residual RMS ", 0), 0u)
      << lines[1];
  const std::set<std::string> expected = {"filled.c3d", "joints.csv", "report.json",
                                          "skeleton.bvh"};
  EXPECT_EQ(filesIn(s.directory / "solved"), (std::set<std::string>{"squat", "walk"}));
  EXPECT_EQ(filesIn(s.directory / "solved" / "walk"), expected);
  EXPECT_EQ(filesIn(s.directory / "solved" / "squat"), expected);
  // joints.csv has fit's format: the same header, one row per frame.
  EXPECT_EQ(splitLines(readFileBytes(s.directory / "solved" / "walk" / "joints.csv")).at(0),
            splitLines(readFileBytes(s.directory / "fit" / "joints.csv")).at(0));
}

TEST(SolveTrials, OtherTrialsMatchTheTruthAsWellAsTheGymWithinFivePercent) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const double gym = jointRms(s.directory / "fit" / "joints.csv", s.gym);
  const double walk = jointRms(s.directory / "solved" / "walk" / "joints.csv", s.walk);
  const double squat = jointRms(s.directory / "solved" / "squat" / "joints.csv", s.squat);
  std::printf("joint-centre RMS (mean of %zu joints): gym %.2f mm, walk %.2f mm, squat %.2f mm\n",
              std::size(kEvaluatedJoints), gym, walk, squat);
  // Tolerance 5 %: measured, the walk comes out 1.9 % above the gym (3.02 vs 2.97 mm) and the squat
  // 8 % below. Solving the gym itself with the fixed skeleton gives the fit's figure to 0.01 mm,
  // and the walk solved without smoothness gives 3.03 mm: the difference is the walk's own data
  // (other poses, other skin artefact), not the solve.
  EXPECT_LE(walk, 1.05 * gym);
  EXPECT_LE(squat, 1.05 * gym);
}

TEST(SolveTrials, GapsAreFilledNearTheHiddenTrueMarkersAndFlagged) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  for (const auto& [id, take] :
       {std::pair<std::string, const GymTrial*>{"walk", &s.walk}, {"squat", &s.squat}}) {
    const fs::path file = s.directory / "solved" / id / "filled.c3d";
    const MarkerTrial input = readC3d(s.directory / "data" / (id + ".c3d"));
    const MarkerTrial filled = readC3d(file);
    const auto residuals = c3dResiduals(file);
    const int markers = input.markerCount();
    ASSERT_EQ(filled.frameCount(), input.frameCount());
    ASSERT_EQ(filled.markerCount(), markers + take->truth.skeleton.articulationCount());
    for (int k = 0; k < markers; ++k) EXPECT_EQ(filled.labels()[k], input.labels()[k]);
    EXPECT_EQ(filled.labels()[markers], take->truth.skeleton.articulation(0).name);
    double squares = 0.0, worst = 0.0;
    int gaps = 0;
    std::vector<double> markerSquares(markers, 0.0);
    std::vector<int> markerGaps(markers, 0);
    for (int f = 0; f < input.frameCount(); ++f) {
      for (int k = 0; k < markers; ++k) {
        ASSERT_FALSE(filled.isMissing(f, k)) << id << " frame " << f << " marker " << k;
        if (!input.isMissing(f, k)) {
          // Original samples untouched, measured (positive residual).
          ASSERT_EQ(filled.position(f, k), input.position(f, k));
          ASSERT_EQ(residuals[f][k], 1.0f);
          continue;
        }
        ASSERT_EQ(residuals[f][k], 0.0f);  // filled
        const double error =
            (filled.position(f, k) - take->truth.cleanMarkers.position(f, k)).norm();
        squares += error * error;
        markerSquares[k] += error * error;
        ++markerGaps[k];
        worst = std::max(worst, error);
        ++gaps;
      }
      for (int j = markers; j < filled.markerCount(); ++j) {
        ASSERT_EQ(residuals[f][j], 0.0f);  // joint centres are computed, not measured
      }
    }
    for (int k = 0; k < markers; ++k) {
      if (markerGaps[k] == 0) continue;
      std::printf("  %-5s %4d filled, RMS %6.2f mm\n", input.labels()[k].c_str(), markerGaps[k],
                  std::sqrt(markerSquares[k] / markerGaps[k]));
    }
    const double rms = std::sqrt(squares / std::max(gaps, 1));
    std::printf(
        "%s: %d gap samples filled, error to the hidden true markers RMS %.2f mm, "
        "worst %.2f mm\n",
        id.c_str(), gaps, rms, worst);
    EXPECT_GT(gaps, 0.02 * input.frameCount() * markers);
    EXPECT_LE(rms, 5.0);
    const auto report =
        nlohmann::json::parse(readFileBytes(s.directory / "solved" / id / "report.json"));
    EXPECT_EQ(report["filled"]["samples"].get<int>(), gaps);
  }
}

TEST(SolveTrials, ReportCarriesPerFrameResidualsFlagsMarkersAndTimings) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const auto report =
      nlohmann::json::parse(readFileBytes(s.directory / "solved" / "walk" / "report.json"));
  EXPECT_EQ(report["trial"], "walk");
  EXPECT_EQ(report["frames"], 1200);
  EXPECT_EQ(report["model_markers"], 41);
  EXPECT_EQ(report["residuals"]["frame_rms"].size(), 1200u);
  EXPECT_EQ(report["residuals"]["flagged_frames"].size(), 0u);
  EXPECT_EQ(report["residuals"]["posed_frames"], 1200);
  EXPECT_LE(report["residuals"]["rms"].get<double>(), 6.0);
  EXPECT_TRUE(report["markers"]["LTHI"]["residual_rms"].is_number());
  EXPECT_EQ(report["markers"]["LTHI"]["segment"], "LeftUpLeg");
  for (const char* timing : {"read", "solve", "write", "total", "frames_per_second"}) {
    EXPECT_TRUE(report["timings"][timing].is_number()) << timing;
  }
}

TEST(SolveTrials, RecordsTheSolveStatesAndListsTheTrials) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const Project project = loadProject(s.project);
  ASSERT_EQ(project.trials.size(), 2u);
  EXPECT_EQ(project.trials[1].name, "Reach and squat");
  for (const SessionTrial& trial : project.trials) {
    EXPECT_EQ(trialState(project, trial), TrialState::kSolved) << trial.id;
  }
  const CommandResult list = runSkelfit({"project", "list", s.project.string()});
  ASSERT_EQ(list.exitCode, 0) << list.standardError;
  EXPECT_EQ(list.standardOutput,
            "walk\tsolved\tok\tdata/walk.c3d\twalk\n"
            "squat\tsolved\tok\tdata/squat.c3d\tReach and squat\n");
}

TEST(SolveTrials, OutputsAreTheSameForAnyThreadCount) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const fs::path one = s.directory / "threads-1", two = s.directory / "threads-2";
  // By id and by the trial's path: the same trial.
  const CommandResult a = runSkelfit(
      {"solve", "--project", s.project.string(), "walk", "--threads", "1", "--out", one.string()});
  const CommandResult b = runSkelfit({"solve", "--project", s.project.string(),
                                      (s.directory / "data" / "walk.c3d").string(), "--threads",
                                      "2", "--out", two.string()});
  ASSERT_EQ(a.exitCode, 0) << a.standardError;
  ASSERT_EQ(b.exitCode, 0) << b.standardError;
  for (const char* file : {"joints.csv", "skeleton.bvh", "filled.c3d"}) {
    const std::string bytes = readFileBytes(one / "walk" / file);
    EXPECT_FALSE(bytes.empty());
    EXPECT_TRUE(bytes == readFileBytes(two / "walk" / file)) << file;
    EXPECT_TRUE(bytes == readFileBytes(s.directory / "solved" / "walk" / file)) << file;
  }
}

TEST(SolveTrials, AFileNotInTheProjectIsSolvedWithoutBeingAdded) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const fs::path extra = s.directory / "extra take.c3d";
  fs::copy_file(s.directory / "data" / "squat.c3d", extra, fs::copy_options::overwrite_existing);
  const fs::path out = s.directory / "extra";
  const CommandResult result =
      runSkelfit({"solve", "--project", s.project.string(), extra.string(), "--out", out.string()});
  ASSERT_EQ(result.exitCode, 0) << result.standardError;
  EXPECT_EQ(readFileBytes(out / "extra-take" / "joints.csv"),
            readFileBytes(s.directory / "solved" / "squat" / "joints.csv"));
  EXPECT_EQ(loadProject(s.project).trials.size(), 2u);
}

TEST(SolveTrials, MissingAndChangedTrialsFailByNameWhileTheOthersAreSolved) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  // A copy of the project with two more trials: one then deleted, one then overwritten.
  const fs::path project = s.directory / "broken.skelfit";
  fs::copy_file(s.project, project, fs::copy_options::overwrite_existing);
  fs::copy_file(s.directory / "data" / "walk.c3d", s.directory / "data" / "gone.c3d");
  fs::copy_file(s.directory / "data" / "walk.c3d", s.directory / "data" / "edited.c3d");
  for (const char* name : {"gone", "edited"}) {
    const CommandResult add =
        runSkelfit({"project", "add-trial", project.string(),
                    (s.directory / "data" / (std::string(name) + ".c3d")).string()});
    ASSERT_EQ(add.exitCode, 0) << add.standardError;
  }
  fs::remove(s.directory / "data" / "gone.c3d");
  fs::copy_file(s.directory / "data" / "squat.c3d", s.directory / "data" / "edited.c3d",
                fs::copy_options::overwrite_existing);
  const fs::path out = s.directory / "broken";
  const CommandResult result = runSkelfit(
      {"solve", "--project", project.string(), "--out", out.string(), "--update-project"});
  EXPECT_EQ(result.exitCode, 1);
  const std::string gone = (s.directory / "data" / "gone.c3d").string();
  const std::string edited = (s.directory / "data" / "edited.c3d").string();
  EXPECT_NE(
      result.standardError.find("skelfit: trial \"gone\" (" + gone + "): the file is missing\n"),
      std::string::npos)
      << result.standardError;
  EXPECT_NE(result.standardError.find(
                "skelfit: trial \"edited\" (" + edited +
                "): its content changed since it was added to the project (SHA-256 differs)"),
            std::string::npos)
      << result.standardError;
  EXPECT_NE(result.standardError.find("skelfit: 2 of 4 trials failed: gone, edited\n"),
            std::string::npos)
      << result.standardError;
  EXPECT_TRUE(fs::exists(out / "walk" / "joints.csv"));
  EXPECT_TRUE(fs::exists(out / "squat" / "joints.csv"));
  EXPECT_FALSE(fs::exists(out / "gone"));
  const Project saved = loadProject(project);
  EXPECT_EQ(trialState(saved, *saved.findTrial("walk")), TrialState::kSolved);
  EXPECT_EQ(trialState(saved, *saved.findTrial("gone")), TrialState::kFailed);
  EXPECT_NE(saved.findTrial("gone")->solve.message.find("the file is missing"), std::string::npos);
  EXPECT_EQ(trialState(saved, *saved.findTrial("edited")), TrialState::kFailed);

  // Relinking accepts the new content (not solved yet); removing forgets the trial.
  const CommandResult relink =
      runSkelfit({"project", "relink-trial", project.string(), "edited", edited});
  ASSERT_EQ(relink.exitCode, 0) << relink.standardError;
  const CommandResult remove = runSkelfit({"project", "remove-trial", project.string(), "gone"});
  ASSERT_EQ(remove.exitCode, 0) << remove.standardError;
  const CommandResult list = runSkelfit({"project", "list", project.string()});
  EXPECT_EQ(list.standardOutput,
            "walk\tsolved\tok\tdata/walk.c3d\twalk\n"
            "squat\tsolved\tok\tdata/squat.c3d\tReach and squat\n"
            "edited\tnot-solved\tok\tdata/edited.c3d\tedited\n");
  const CommandResult again =
      runSkelfit({"solve", "--project", project.string(), "edited", "--out", out.string()});
  EXPECT_EQ(again.exitCode, 0) << again.standardError;
}

TEST(SolveTrials, AnUnknownTrialIsABadInputNamingTheProjectsTrials) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const CommandResult result = runSkelfit({"solve", "--project", s.project.string(), "run", "--out",
                                           (s.directory / "unknown").string()});
  EXPECT_EQ(result.exitCode, 2);
  EXPECT_EQ(result.standardError, "skelfit: " + s.project.string() +
                                      ": no trial \"run\" in the project (its trials: walk, "
                                      "squat) and no such file\n");
  EXPECT_FALSE(fs::exists(s.directory / "unknown"));
  const CommandResult remove = runSkelfit({"project", "remove-trial", s.project.string(), "run"});
  EXPECT_EQ(remove.exitCode, 2);
  EXPECT_EQ(remove.standardError, "skelfit: " + s.project.string() +
                                      ": no trial \"run\" in the project (its trials: walk, "
                                      "squat)\n");
}

TEST(SolveTrials, AddTrialRefusesDuplicatesBadIdsAndFilesThatAreNotTrials) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const std::string walk = (s.directory / "data" / "walk.c3d").string();
  const CommandResult twice = runSkelfit({"project", "add-trial", s.project.string(), walk});
  EXPECT_EQ(twice.exitCode, 2);
  EXPECT_EQ(twice.standardError, "skelfit: " + walk + ": already in the project as \"walk\"\n");
  const fs::path text = s.directory / "notes.c3d";
  writeFileBytes(text, "not a c3d file at all, just some words to fill a header block");
  const CommandResult bad = runSkelfit({"project", "add-trial", s.project.string(), text.string()});
  EXPECT_EQ(bad.exitCode, 2);
  EXPECT_EQ(bad.standardError.rfind("skelfit: " + text.string() + ": ", 0), 0u)
      << bad.standardError;
  fs::copy_file(s.directory / "data" / "walk.c3d", s.directory / "walk-again.c3d",
                fs::copy_options::overwrite_existing);
  const CommandResult id = runSkelfit({"project", "add-trial", s.project.string(),
                                       (s.directory / "walk-again.c3d").string(), "--id", "a/b"});
  EXPECT_EQ(id.exitCode, 2);
  EXPECT_NE(id.standardError.find("--id a/b: an id is letters, digits"), std::string::npos);
  EXPECT_EQ(loadProject(s.project).trials.size(), 2u);
}

TEST(SolveTrials, AProjectWithoutAFittedSkeletonIsABadInput) {
  const fs::path directory = scratchDirectory("solve-uncalibrated");
  GymOptions options = takeOptions(GymMotion::kWalk, 1, 2.0);
  writeC3d(generateGym(options).trial, directory / "walk.c3d");
  Project project;
  project.actor = "nobody";
  const fs::path file = directory / "actor.skelfit";
  saveProject(project, file);
  const CommandResult add =
      runSkelfit({"project", "add-trial", file.string(), (directory / "walk.c3d").string()});
  ASSERT_EQ(add.exitCode, 0) << add.standardError;
  const CommandResult result =
      runSkelfit({"solve", "--project", file.string(), "--out", (directory / "out").string()});
  EXPECT_EQ(result.exitCode, 2);
  EXPECT_EQ(result.standardError,
            "skelfit: " + file.string() +
                ": the project has no fitted skeleton with placed markers; calibrate it first: "
                "skelfit fit --project " +
                file.string() + " --out DIR\n");
  const CommandResult missing =
      runSkelfit({"solve", "--project", (directory / "none.skelfit").string(), "--out",
                  (directory / "o").string()});
  EXPECT_EQ(missing.exitCode, 2);
  EXPECT_EQ(
      missing.standardError.rfind("skelfit: " + (directory / "none.skelfit").string() + ": ", 0),
      0u)
      << missing.standardError;
}

TEST(SolveTrials, ARecalibrationMarksTheSolvedTrialsStale) {
  const Session& s = session();
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const fs::path project = s.directory / "recalibrated.skelfit";
  fs::copy_file(s.project, project, fs::copy_options::overwrite_existing);
  // Another skeleton from the same gym: left and right bones shared.
  const CommandResult fit = runSkelfit({"fit", "--project", project.string(), "--symmetric",
                                        "--out", (s.directory / "refit").string()});
  ASSERT_EQ(fit.exitCode, 0) << fit.standardError;
  const CommandResult list = runSkelfit({"project", "list", project.string()});
  EXPECT_EQ(list.standardOutput,
            "walk\tstale\tok\tdata/walk.c3d\twalk\n"
            "squat\tstale\tok\tdata/squat.c3d\tReach and squat\n");
  const CommandResult solve = runSkelfit({"solve", "--project", project.string(), "walk", "--out",
                                          (s.directory / "resolved").string(), "--update-project"});
  ASSERT_EQ(solve.exitCode, 0) << solve.standardError;
  const Project saved = loadProject(project);
  EXPECT_EQ(trialState(saved, *saved.findTrial("walk")), TrialState::kSolved);
  EXPECT_EQ(trialState(saved, *saved.findTrial("squat")), TrialState::kStale);
}

TEST(SolveTrials, TheProjectsSlidingCirclesLetThoseMarkersSlideInAnotherTake) {
  // An actor whose limb markers (flagged noisy) slide up to 10 degrees around their bones,
  // calibrated with circles; another take (a walk) solved with the project, then with the same
  // project with its circles taken out (the markers fixed at the circles' rest points).
  // Measured (seed 12): 0.71 mm marker RMS and 5.18 mm mean joint RMS with the circles against
  // 2.67 mm and 5.95 mm held fixed (seeds 5, 31, 53 and 77: marker RMS 0.23-0.26 times the fixed
  // one, joints 0.75-0.81 mm nearer the truth).
  const fs::path directory = scratchDirectory("solve-sliding");
  GymOptions options;
  options.seed = 12;
  options.durationSeconds = 15.0;
  options.noiseMm = 0.3;
  options.slideDegrees = 10.0;
  const GymTrial gym = generateGym(options);
  options.take = 1;
  options.motion = GymMotion::kWalk;
  options.durationSeconds = 10.0;
  const GymTrial walk = generateGym(options);
  writeC3d(gym.trial, directory / "gym.c3d");
  writeC3d(walk.trial, directory / "walk.c3d");
  const fs::path project = directory / "actor.skelfit";
  const CommandResult fit =
      runSkelfit({"fit", (directory / "gym.c3d").string(), "--sliding-markers", "noisy",
                  "--project", project.string(), "--out", (directory / "fit").string()});
  ASSERT_EQ(fit.exitCode, 0) << fit.standardError;

  // The fitted skeleton in the project keeps the circles the fit reports.
  const auto fitReport = nlohmann::json::parse(readFileBytes(directory / "fit" / "report.json"));
  std::set<std::string> fitCircles;
  for (const auto& [label, marker] : fitReport["markers"].items()) {
    if (marker["model"] == "circle") fitCircles.insert(label);
  }
  EXPECT_EQ(fitCircles, (std::set<std::string>{"LTHI", "RTHI", "LSHN", "RSHN", "LUPA", "RUPA",
                                               "LFRM", "RFRM"}));
  Project stripped = loadProject(project);
  ASSERT_TRUE(stripped.results && stripped.results->skeleton);
  std::set<std::string> projectCircles;
  SkeletonTemplate& skeleton = *stripped.results->skeleton;
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    for (MarkerAttachment& m : skeleton.articulation(i).markers) {
      if (!m.circle) continue;
      projectCircles.insert(m.label);
      const auto& circle = fitReport["markers"][m.label]["circle"];
      EXPECT_NEAR(m.circle->radius, circle["radius"].get<double>(), 1e-9) << m.label;
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(m.circle->centre[c], circle["centre"][c].get<double>(), 1e-9) << m.label;
        EXPECT_NEAR(m.circle->axis[c], circle["axis"][c].get<double>(), 1e-12) << m.label;
      }
      EXPECT_LT((m.circle->restPoint() - *m.localPosition).norm(), 1e-9) << m.label;
      m.circle.reset();
    }
  }
  EXPECT_EQ(projectCircles, fitCircles);
  saveProject(stripped, directory / "stripped.skelfit");

  const CommandResult withCircles =
      runSkelfit({"solve", "--project", project.string(), (directory / "walk.c3d").string(),
                  "--out", (directory / "circles").string()});
  ASSERT_EQ(withCircles.exitCode, 0) << withCircles.standardError;
  const CommandResult withFixed =
      runSkelfit({"solve", "--project", (directory / "stripped.skelfit").string(),
                  (directory / "walk.c3d").string(), "--out", (directory / "fixed").string()});
  ASSERT_EQ(withFixed.exitCode, 0) << withFixed.standardError;
  const auto circles =
      nlohmann::json::parse(readFileBytes(directory / "circles" / "walk" / "report.json"));
  const auto fixed =
      nlohmann::json::parse(readFileBytes(directory / "fixed" / "walk" / "report.json"));
  for (const auto& [label, marker] : circles["markers"].items()) {
    EXPECT_EQ(marker["model"], fitCircles.count(label) ? "circle" : "fixed") << label;
    EXPECT_EQ(fixed["markers"][label]["model"], "fixed") << label;
    if (fitCircles.count(label)) {
      EXPECT_EQ(marker["circle"], fitReport["markers"][label]["circle"]) << label;
    }
  }
  const double circleRms = circles["residuals"]["rms"].get<double>();
  const double fixedRms = fixed["residuals"]["rms"].get<double>();
  const double circleJoints = jointRms(directory / "circles" / "walk" / "joints.csv", walk);
  const double fixedJoints = jointRms(directory / "fixed" / "walk" / "joints.csv", walk);
  std::printf(
      "walk with circles: marker RMS %.3f mm, joint RMS %.3f mm; held fixed: %.3f mm, "
      "%.3f mm\n",
      circleRms, circleJoints, fixedRms, fixedJoints);
  EXPECT_LT(circleRms, 0.4 * fixedRms);
  EXPECT_LT(circleJoints, fixedJoints - 0.4);
}

// The reports judge the fit and each solve good / check / bad as the studio does (one
// implementation: skelfit/core/FitQuality.h), against the project's thresholds.
TEST(SolveTrials, TheReportsJudgeTheFitAndEachSolveAsTheStudioDoes) {
  const Session& s = session();
  ASSERT_EQ(s.fit.exitCode, 0) << s.fit.standardError;
  ASSERT_EQ(s.solve.exitCode, 0) << s.solve.standardError;
  const QualityThresholds defaults;
  const nlohmann::json limits = nlohmann::json::parse(qualityThresholdsToJson(defaults));
  auto reasonsOf = [](const QualityAssessment& assessment) {
    return nlohmann::json(assessment.reasons);
  };

  // The gym's fit: good, and what the project's saved results are judged (the studio's bar).
  const auto fitReport = nlohmann::json::parse(readFileBytes(s.directory / "fit" / "report.json"));
  const Project project = loadProject(s.project);
  ASSERT_TRUE(project.results && project.skeletonTemplate);
  const QualityAssessment fitted =
      judgeFit(*project.results, &project.skeletonTemplate->value, defaults);
  EXPECT_EQ(fitReport["quality"]["state"], "good") << fitReport["quality"].dump();
  EXPECT_EQ(fitReport["quality"]["state"], qualityName(fitted.quality));
  EXPECT_EQ(fitReport["quality"]["reasons"], reasonsOf(fitted));
  EXPECT_EQ(fitReport["quality"]["headline"], fitted.headline);
  EXPECT_FALSE(fitReport["quality"].contains("advice"));
  EXPECT_EQ(fitReport["quality"]["thresholds"], limits);

  // A take of the same actor is not bad; its state is the one of its figures.
  const auto walk =
      nlohmann::json::parse(readFileBytes(s.directory / "solved" / "walk" / "report.json"));
  const QualityAssessment walkJudged = judgeTrialSolve(
      walk["residuals"]["rms"].get<double>(),
      static_cast<int>(walk["residuals"]["flagged_frames"].size()), walk["frames"].get<int>(),
      defaults);
  EXPECT_NE(walkJudged.quality, Quality::kBad);
  EXPECT_EQ(walk["quality"]["state"], qualityName(walkJudged.quality));
  EXPECT_EQ(walk["quality"]["reasons"], reasonsOf(walkJudged));

  // A take of another, larger actor solved with this actor's skeleton: bad, saying why.
  GymOptions otherActor = takeOptions(GymMotion::kWalk, 0, 4.0);
  otherActor.seed = 97;
  otherActor.scale = 1.25;
  writeC3d(generateGym(otherActor).trial, s.directory / "other-actor.c3d");
  const CommandResult other =
      runSkelfit({"solve", "--project", s.project.string(),
                  (s.directory / "other-actor.c3d").string(), "--out",
                  (s.directory / "other").string()});
  ASSERT_EQ(other.exitCode, 0) << other.standardError;
  const auto otherReport =
      nlohmann::json::parse(readFileBytes(s.directory / "other" / "other-actor" / "report.json"));
  const double otherRms = otherReport["residuals"]["rms"].get<double>();
  std::printf("quality: walk %s (%.2f mm), another actor %s (%.2f mm)\n",
              walk["quality"]["state"].get<std::string>().c_str(),
              walk["residuals"]["rms"].get<double>(),
              otherReport["quality"]["state"].get<std::string>().c_str(), otherRms);
  EXPECT_EQ(otherReport["quality"]["state"], "bad");
  char reason[96];
  std::snprintf(reason, sizeof reason, "marker RMS %.1f mm (bad above 10.0 mm)", otherRms);
  ASSERT_FALSE(otherReport["quality"]["reasons"].empty());
  EXPECT_EQ(otherReport["quality"]["reasons"][0], reason);
  EXPECT_NE(otherReport["quality"]["advice"].get<std::string>().find("same actor"),
            std::string::npos);

  // The project's thresholds are the ones used and echoed; wrong ones are a bad input.
  Project strict = project;
  strict.solver.quality = R"({"markerRmsCheckMm": 0.05, "markerRmsBadMm": 0.1})";
  saveProject(strict, s.directory / "strict.skelfit");
  const CommandResult judged =
      runSkelfit({"solve", "--project", (s.directory / "strict.skelfit").string(), "walk",
                  "--out", (s.directory / "strict").string()});
  ASSERT_EQ(judged.exitCode, 0) << judged.standardError;
  const auto strictReport =
      nlohmann::json::parse(readFileBytes(s.directory / "strict" / "walk" / "report.json"));
  EXPECT_EQ(strictReport["quality"]["state"], "bad");
  EXPECT_EQ(strictReport["quality"]["thresholds"]["markerRmsBadMm"], 0.1);
  strict.solver.quality = R"({"markerRmsBadMm": "high"})";
  saveProject(strict, s.directory / "strict.skelfit");
  const CommandResult refused =
      runSkelfit({"solve", "--project", (s.directory / "strict.skelfit").string(), "walk",
                  "--out", (s.directory / "strict").string()});
  EXPECT_EQ(refused.exitCode, 2);
  EXPECT_EQ(refused.standardError, "skelfit: " + (s.directory / "strict.skelfit").string() +
                                       ": solver.quality.markerRmsBadMm: must be a number\n");
}

// A gym whose left and right wrist labels are swapped: the fit runs but is bad, and says so.
TEST(SolveTrials, AFitOfMislabelledMarkersIsReportedBad) {
  const fs::path directory = scratchDirectory("quality-bad-fit");
  GymTrial gym = generateGym(takeOptions(GymMotion::kRangeOfMotion, 3, 8.0));
  std::vector<std::string> labels = gym.trial.labels();
  int swapped = 0;
  for (size_t i = 0; i < labels.size() && swapped < 2; ++i) {
    if (labels[i].size() < 2 || labels[i][0] != 'L') continue;
    const auto mirror = std::find(labels.begin(), labels.end(), "R" + labels[i].substr(1));
    if (mirror == labels.end() || labels[i].find("WR") == std::string::npos) continue;
    gym.trial.setLabel(static_cast<int>(i), *mirror);
    gym.trial.setLabel(static_cast<int>(mirror - labels.begin()), labels[i]);
    ++swapped;
  }
  ASSERT_EQ(swapped, 2);
  writeC3d(gym.trial, directory / "swapped.c3d");
  const CommandResult fit = runSkelfit(
      {"fit", (directory / "swapped.c3d").string(), "--out", (directory / "fit").string()});
  ASSERT_EQ(fit.exitCode, 0) << fit.standardError;
  const auto report = nlohmann::json::parse(readFileBytes(directory / "fit" / "report.json"));
  std::printf("quality of a fit with swapped wrist labels: %s\n", report["quality"].dump().c_str());
  EXPECT_EQ(report["quality"]["state"], "bad");
  EXPECT_NE(report["quality"]["advice"].get<std::string>().find("What to do"), std::string::npos);
}
