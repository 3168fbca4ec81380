// Project files (.skelfit): round trips, relative paths, trial checks and relinking, atomic
// saves, recovery files, versions and migration, hostile documents.
#include <gtest/gtest.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>

#include "TestSupport.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/Resources.h"
#include "skelfit/core/Sha256.h"

using namespace skelfit;
using Json = nlohmann::ordered_json;
namespace fs = std::filesystem;

namespace {

/// Writes a small stand-in trial file (the project never parses trials).
fs::path writeTrial(const fs::path& file, const std::string& content) {
  fs::create_directories(file.parent_path());
  test::writeFileBytes(file, content);
  return file;
}

/// A project using every part of the format; trials live in `directory`/trials.
Project fullProject(const fs::path& directory) {
  Project project;
  project.actor = "A07";
  project.gym = referenceTrialFile(writeTrial(directory / "trials" / "gym.trc", "gym content"));
  SessionTrial walk;
  walk.id = "walk1";
  walk.name = "Walk 1";
  walk.file = referenceTrialFile(writeTrial(directory / "trials" / "walk1.trc", "walk content"));
  SessionTrial jump;
  jump.id = "jump";
  jump.name = "Jump [high]";
  jump.file = referenceTrialFile(writeTrial(directory / "trials" / "jump.trc", "jump content"));
  jump.solve.status = SolveStatus::kFailed;
  jump.solve.message = "too few markers in 80% of the frames";
  project.trials = {walk, jump};

  project.skeletonTemplate = templateResource("humanoid");
  project.markerSet = markerSetResource("cmu41");
  project.partition.threshold = 12.5;
  project.partition.robustSpread = false;
  project.partition.expectedSetCount = 14;
  project.partition.sets = {{{"LFHD", "RFHD", "LBHD", "RBHD"}, "Head"}, {{"LKNE", "LTHI"}, ""}};
  project.associations = {{"LTHI", "LeftUpLeg", 0.5, true},
                          {"RBAC", "", std::nullopt, std::nullopt},
                          {"LSHO", "LeftShoulder", std::nullopt, false}};
  project.solver.local = R"({"threshold":12.5,"passes":2,"overrides":[]})";
  project.solver.global = R"({"huberMm":8.0,"symmetric":true})";

  ProjectResults results;
  results.stage = "global";
  SkeletonTemplate fitted = loadTemplate("humanoid");
  attachMarkerSet(loadMarkerSet("cmu41"), &fitted);
  fitted.articulation(1).lengthScale = 1.0734;
  fitted.articulation(fitted.find("LeftLeg")).markers.at(0).localPosition =
      Eigen::Vector3d(12.25, -301.5, 40.125);
  for (MarkerAttachment& marker : fitted.articulation(fitted.find("LeftUpLeg")).markers) {
    if (marker.label != "LTHI") continue;
    marker.circle = SlidingCircle{Eigen::Vector3d(0, -1, 0), Eigen::Vector3d(0, -187.5, 0), 65.0,
                                  Eigen::Vector3d(0.8, 0, 0.6)};
    marker.localPosition = marker.circle->restPoint();
  }
  results.skeleton = fitted;
  results.bones["Hips-LeftUpLeg"] = {91.25, 0.75};
  results.bones["LeftUpLeg-LeftLeg"] = {431.0, std::numeric_limits<double>::quiet_NaN()};
  results.joints["LeftLeg"] = {1.5, 0.98, 2.25, 95.0, true};
  results.joints["Hips"] = JointRecord{};
  results.markerRms["LKNE"] = 2.5;
  results.markerRms["RBAC"] = std::numeric_limits<double>::quiet_NaN();
  results.residualRms = 3.125;
  project.results = results;
  project.trials[0].solve.status = SolveStatus::kSolved;
  project.trials[0].solve.skeletonSha256 = skeletonSha256(fitted);
  project.notes = "Session 2026-12-14.\nLeft knee marker re-taped after trial 3.";
  return project;
}

/// Loads a document and returns the error it raises; fails the test when it raises none.
InputError loadError(const fs::path& file) {
  try {
    loadProject(file);
  } catch (const InputError& error) {
    return error;
  }
  ADD_FAILURE() << "no error for " << file;
  return InputError(ErrorKind::kIo, "", "");
}

/// The error of a project document made from `document` (written to `file`).
InputError documentError(const fs::path& file, const Json& document) {
  test::writeFileBytes(file, document.dump(2));
  return loadError(file);
}

/// A minimal valid version 1 document.
Json minimalDocument() {
  return Json::parse(R"({"format": "skelfit-project", "version": 1,
    "trials": [{"id": "a", "path": "a.trc", "sha256": null, "size": null},
               {"id": "b", "path": "b.trc"}],
    "results": {"stage": "local", "residualRms": null, "bones": {"Hips-Spine": {"length": 100}}}})");
}

}  // namespace

TEST(ProjectRoundTrip, EverySectionSurvivesSaveAndLoad) {
  const fs::path directory = test::scratchDirectory("project-round-trip");
  const Project original = fullProject(directory);
  const fs::path file = directory / "actor.skelfit";
  saveProject(original, file);
  const Project loaded = loadProject(file);

  EXPECT_EQ(loaded.file, file);
  EXPECT_EQ(loaded.actor, "A07");
  ASSERT_TRUE(loaded.gym.has_value());
  EXPECT_EQ(loaded.gym->path, original.gym->path);
  EXPECT_EQ(loaded.gym->sha256, sha256Hex("gym content"));
  EXPECT_EQ(loaded.gym->size, std::string("gym content").size());
  ASSERT_EQ(loaded.trials.size(), 2u);
  EXPECT_EQ(loaded.trials[1].name, "Jump [high]");
  EXPECT_EQ(loaded.trials[1].solve.status, SolveStatus::kFailed);
  EXPECT_EQ(loaded.trials[1].solve.message, original.trials[1].solve.message);
  EXPECT_EQ(loaded.trials[0].file.path, original.trials[0].file.path);
  EXPECT_EQ(trialState(loaded, loaded.trials[0]), TrialState::kSolved);

  ASSERT_TRUE(loaded.skeletonTemplate && loaded.markerSet);
  EXPECT_EQ(loaded.skeletonTemplate->origin, ResourceOrigin::kBundled);
  EXPECT_EQ(loaded.skeletonTemplate->bundledName, "humanoid");
  EXPECT_EQ(templateToJson(loaded.skeletonTemplate->value),
            templateToJson(original.skeletonTemplate->value));
  EXPECT_EQ(markerSetToJson(loaded.markerSet->value), markerSetToJson(original.markerSet->value));

  EXPECT_EQ(loaded.partition.threshold, 12.5);
  EXPECT_FALSE(loaded.partition.robustSpread);
  EXPECT_EQ(loaded.partition.expectedSetCount, 14);
  ASSERT_EQ(loaded.partition.sets.size(), 2u);
  EXPECT_EQ(loaded.partition.sets[0].labels, original.partition.sets[0].labels);
  EXPECT_EQ(loaded.partition.sets[0].segment, "Head");
  EXPECT_EQ(loaded.partition.sets[1].segment, "");

  ASSERT_EQ(loaded.associations.size(), 3u);
  EXPECT_EQ(loaded.associations[0].weight, 0.5);
  EXPECT_EQ(loaded.associations[0].noisy, true);
  EXPECT_EQ(loaded.associations[1].segment, "");
  EXPECT_FALSE(loaded.associations[1].weight.has_value());
  EXPECT_FALSE(loaded.associations[1].noisy.has_value());
  EXPECT_EQ(loaded.associations[2].noisy, false);

  EXPECT_EQ(Json::parse(loaded.solver.local), Json::parse(original.solver.local));
  EXPECT_EQ(Json::parse(loaded.solver.global), Json::parse(original.solver.global));

  ASSERT_TRUE(loaded.results && loaded.results->skeleton);
  const ProjectResults& results = *loaded.results;
  EXPECT_EQ(results.stage, "global");
  EXPECT_EQ(results.residualRms, 3.125);
  EXPECT_EQ(templateToJson(*results.skeleton), templateToJson(*original.results->skeleton));
  EXPECT_DOUBLE_EQ(results.skeleton->articulation(1).lengthScale, 1.0734);
  EXPECT_EQ(results.skeleton->articulation(results.skeleton->find("LeftLeg"))
                .markers.at(0)
                .localPosition->y(),
            -301.5);
  // The sliding marker keeps its circle; the others have none.
  int circles = 0;
  for (const Articulation& a : results.skeleton->articulations()) {
    for (const MarkerAttachment& m : a.markers) {
      if (!m.circle) continue;
      ++circles;
      EXPECT_EQ(m.label, "LTHI");
      EXPECT_EQ(m.circle->axis, Eigen::Vector3d(0, -1, 0));
      EXPECT_EQ(m.circle->centre, Eigen::Vector3d(0, -187.5, 0));
      EXPECT_EQ(m.circle->radius, 65.0);
      EXPECT_EQ(m.circle->reference, Eigen::Vector3d(0.8, 0, 0.6));
      EXPECT_EQ(*m.localPosition, Eigen::Vector3d(52.0, -187.5, 39.0));
    }
  }
  EXPECT_EQ(circles, 1);
  EXPECT_EQ(results.bones.at("Hips-LeftUpLeg").length, 91.25);
  EXPECT_EQ(results.bones.at("Hips-LeftUpLeg").standardDeviation, 0.75);
  EXPECT_TRUE(std::isnan(results.bones.at("LeftUpLeg-LeftLeg").standardDeviation));
  EXPECT_TRUE(results.joints.at("LeftLeg").hinge);
  EXPECT_EQ(results.joints.at("LeftLeg").arcDegrees, 95.0);
  EXPECT_TRUE(std::isnan(results.joints.at("Hips").precision));
  EXPECT_TRUE(std::isnan(results.markerRms.at("RBAC")));
  EXPECT_EQ(loaded.notes, original.notes);

  // Saving what was loaded writes the same document.
  EXPECT_EQ(projectToJson(loaded), projectToJson(original, file));
  EXPECT_EQ(projectToJson(loaded), test::readFileBytes(file));
}

TEST(ProjectRoundTrip, AFittedSkeletonWithoutCirclesLoadsWithFixedMarkers) {
  // A project saved before sliding circles were stored: no marker of its skeleton has one.
  const fs::path directory = test::scratchDirectory("project-no-circles");
  Json document = Json::parse(projectToJson(fullProject(directory), directory / "old.skelfit"));
  int erased = 0;
  for (Json& articulation : document["results"]["skeleton"]["articulations"]) {
    if (!articulation.contains("markers")) continue;
    for (Json& marker : articulation["markers"]) erased += marker.erase("circle");
  }
  ASSERT_EQ(erased, 1);
  test::writeFileBytes(directory / "old.skelfit", document.dump(2));
  const Project loaded = loadProject(directory / "old.skelfit");
  ASSERT_TRUE(loaded.results && loaded.results->skeleton);
  const SkeletonTemplate& skeleton = *loaded.results->skeleton;
  for (const Articulation& a : skeleton.articulations()) {
    for (const MarkerAttachment& m : a.markers) EXPECT_FALSE(m.circle.has_value()) << m.label;
  }
  const int thigh = skeleton.segmentOfMarker("LTHI");
  ASSERT_GE(thigh, 0);
  for (const MarkerAttachment& m : skeleton.articulation(thigh).markers) {
    if (m.label == "LTHI") {
      EXPECT_EQ(*m.localPosition, Eigen::Vector3d(52.0, -187.5, 39.0));
    }
  }
}

TEST(ProjectHostile, ABadCircleNamesTheProjectAndTheMarker) {
  const fs::path directory = test::scratchDirectory("project-bad-circle");
  Json document = Json::parse(projectToJson(fullProject(directory), directory / "bad.skelfit"));
  for (Json& articulation : document["results"]["skeleton"]["articulations"]) {
    if (!articulation.contains("markers")) continue;
    for (Json& marker : articulation["markers"]) {
      if (marker.contains("circle")) marker["circle"]["radius"] = -65.0;
    }
  }
  const InputError error = documentError(directory / "bad.skelfit", document);
  EXPECT_EQ(error.kind(), ErrorKind::kInvalid);
  EXPECT_EQ(error.file(), (directory / "bad.skelfit").string());
  EXPECT_EQ(error.problem(),
            "results.skeleton: articulations[13] \"LeftUpLeg\": markers[0] \"LTHI\": "
            "\"circle\": \"radius\" must be positive");
}

TEST(ProjectRoundTrip, UnknownNumbersAreWrittenAsNull) {
  const fs::path directory = test::scratchDirectory("project-null");
  Project project;
  project.results = ProjectResults{};
  project.results->bones["Hips-Spine"] = {std::numeric_limits<double>::infinity(),
                                          std::numeric_limits<double>::quiet_NaN()};
  const Json document = Json::parse(projectToJson(project, directory / "p.skelfit"));
  EXPECT_TRUE(document["results"]["residualRms"].is_null());
  EXPECT_TRUE(document["results"]["bones"]["Hips-Spine"]["length"].is_null());
  EXPECT_TRUE(document["results"]["bones"]["Hips-Spine"]["sd"].is_null());
}

TEST(ProjectPaths, TrialPathsAreRelativeAndFollowTheProjectMovedWithItsTrials) {
  const fs::path root = test::scratchDirectory("project-move");
  const fs::path before = root / "before";
  saveProject(fullProject(before), before / "actor.skelfit");
  const Json stored = Json::parse(test::readFileBytes(before / "actor.skelfit"));
  EXPECT_EQ(stored["gym"]["path"], "trials/gym.trc");
  EXPECT_EQ(stored["trials"][0]["path"], "trials/walk1.trc");

  fs::rename(before, root / "after");
  const Project moved = loadProject(root / "after" / "actor.skelfit");
  EXPECT_EQ(moved.gym->path, root / "after" / "trials" / "gym.trc");
  for (const TrialCheck& check : checkTrials(moved)) {
    EXPECT_EQ(check.status, TrialStatus::kOk) << check.message;
  }
}

TEST(ProjectPaths, ResolveAndStoreAreInverse) {
  const fs::path project = "/data/actors/a07/a07.skelfit";
  EXPECT_EQ(storedTrialPath(project, "/data/actors/a07/trials/gym.c3d"), "trials/gym.c3d");
  EXPECT_EQ(storedTrialPath(project, "/data/shared/walk.c3d"), "../../shared/walk.c3d");
  EXPECT_EQ(resolveTrialPath(project, "../../shared/walk.c3d"), "/data/shared/walk.c3d");
  EXPECT_EQ(resolveTrialPath(project, "/elsewhere/x.c3d"), "/elsewhere/x.c3d");
  EXPECT_EQ(storedTrialPath("", "/data/shared/walk.c3d"), "/data/shared/walk.c3d");
}

TEST(ProjectTrialCheck, ReportsChangedMovedAndMissingTrials) {
  const fs::path directory = test::scratchDirectory("project-check");
  const fs::path file = directory / "actor.skelfit";
  saveProject(fullProject(directory), file);

  // Changed: same path, other content (same size too, so only the digest tells).
  test::writeFileBytes(directory / "trials" / "gym.trc", "GYM CONTENT");
  // Moved: the walk now lives in an archive folder of the project.
  fs::create_directories(directory / "archive" / "2026");
  fs::rename(directory / "trials" / "walk1.trc", directory / "archive" / "2026" / "walk1.trc");
  // Missing: the jump is gone.
  fs::remove(directory / "trials" / "jump.trc");

  const Project project = loadProject(file);
  const std::vector<TrialCheck> checks = checkTrials(project);
  ASSERT_EQ(checks.size(), 3u);
  EXPECT_EQ(checks[0].id, "gym");
  EXPECT_EQ(checks[0].status, TrialStatus::kChanged);
  EXPECT_NE(checks[0].message.find("changed"), std::string::npos) << checks[0].message;
  EXPECT_EQ(checks[1].id, "walk1");
  EXPECT_EQ(checks[1].status, TrialStatus::kMoved);
  ASSERT_EQ(checks[1].candidates.size(), 1u);
  EXPECT_EQ(checks[1].candidates[0], directory / "archive" / "2026" / "walk1.trc");
  EXPECT_EQ(checks[2].id, "jump");
  EXPECT_EQ(checks[2].status, TrialStatus::kMissing);
  EXPECT_NE(checks[2].message.find("jump.trc"), std::string::npos) << checks[2].message;
}

TEST(ProjectTrialCheck, CandidatesWithTheRecordedDigestComeFirst) {
  const fs::path directory = test::scratchDirectory("project-candidates");
  const TrialReference reference =
      referenceTrialFile(writeTrial(directory / "walk.trc", "the walk"));
  fs::remove(directory / "walk.trc");
  writeTrial(directory / "a" / "walk.trc", "another walk");
  writeTrial(directory / "b" / "walk.trc", "the walk");
  const std::vector<fs::path> candidates = findTrialCandidates(reference, directory);
  ASSERT_EQ(candidates.size(), 2u);
  EXPECT_EQ(candidates[0], directory / "b" / "walk.trc");
  EXPECT_EQ(candidates[1], directory / "a" / "walk.trc");
}

TEST(ProjectRelink, RecomputesTheDigestAndTheRelativePath) {
  const fs::path directory = test::scratchDirectory("project-relink");
  const fs::path file = directory / "actor.skelfit";
  Project project = fullProject(directory);
  project.file = file;
  const fs::path replacement =
      writeTrial(directory / "retake" / "walk1-fixed.trc", "the retaken walk");
  relinkTrial(&project, "walk1", replacement);
  EXPECT_EQ(project.trials[0].file.path, replacement);
  EXPECT_EQ(project.trials[0].file.sha256, sha256Hex("the retaken walk"));
  EXPECT_EQ(project.trials[0].file.size, std::string("the retaken walk").size());
  relinkTrial(&project, kGymTrialId, replacement);
  EXPECT_EQ(project.gym->sha256, sha256Hex("the retaken walk"));

  saveProject(project, file);
  const Json stored = Json::parse(test::readFileBytes(file));
  EXPECT_EQ(stored["trials"][0]["path"], "retake/walk1-fixed.trc");
  EXPECT_EQ(stored["trials"][0]["sha256"], sha256Hex("the retaken walk"));

  try {
    relinkTrial(&project, "no-such-trial", replacement);
    ADD_FAILURE() << "no error for an unknown id";
  } catch (const InputError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::kInvalid);
    EXPECT_NE(error.problem().find("no-such-trial"), std::string::npos);
  }
  EXPECT_THROW(relinkTrial(&project, "walk1", directory / "absent.trc"), InputError);
  EXPECT_EQ(project.trials[0].file.path, replacement);
}

TEST(ProjectSolveState, ATrialSolvedWithAnotherSkeletonIsStale) {
  const fs::path directory = test::scratchDirectory("project-stale");
  Project project = fullProject(directory);
  EXPECT_EQ(trialState(project, project.trials[0]), TrialState::kSolved);
  EXPECT_EQ(trialState(project, project.trials[1]), TrialState::kFailed);
  project.results->skeleton->articulation(1).lengthScale = 1.08;
  EXPECT_EQ(trialState(project, project.trials[0]), TrialState::kStale);
  project.results.reset();
  EXPECT_EQ(trialState(project, project.trials[0]), TrialState::kStale);
  project.trials[0].solve = {};
  EXPECT_EQ(trialState(project, project.trials[0]), TrialState::kNotSolved);
}

TEST(ProjectAtomicSave, AFailedWriteKeepsThePreviousFile) {
  const fs::path directory = test::scratchDirectory("project-atomic");
  const fs::path file = directory / "actor.skelfit";
  Project project;
  project.notes = "first";
  saveProject(project, file);
  const std::string previous = test::readFileBytes(file);

  // Files may not grow past 4 KiB: writing the bigger project fails half way.
  project.notes = std::string(64 * 1024, 'x');
  struct rlimit saved {};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &saved), 0);
  const auto oldHandler = signal(SIGXFSZ, SIG_IGN);
  struct rlimit limited = saved;
  limited.rlim_cur = 4096;
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &limited), 0);
  bool failed = false;
  try {
    saveProject(project, file);
  } catch (const InputError& error) {
    failed = true;
    EXPECT_EQ(error.kind(), ErrorKind::kIo);
    EXPECT_EQ(error.file(), file.string());
  }
  setrlimit(RLIMIT_FSIZE, &saved);
  signal(SIGXFSZ, oldHandler);
  EXPECT_TRUE(failed);
  EXPECT_EQ(test::readFileBytes(file), previous);
  EXPECT_EQ(loadProject(file).notes, "first");
  int entries = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(directory)) ++entries;
  EXPECT_EQ(entries, 1) << "the temporary file was left behind";
}

TEST(ProjectAtomicSave, AReadOnlyDirectoryKeepsThePreviousFile) {
  const fs::path directory = test::scratchDirectory("project-read-only");
  const fs::path file = directory / "actor.skelfit";
  Project project;
  project.notes = "first";
  saveProject(project, file);
  fs::permissions(directory, fs::perms::owner_read | fs::perms::owner_exec);
  if (::access(directory.c_str(), W_OK) == 0) {
    fs::permissions(directory, fs::perms::owner_all);
    GTEST_SKIP() << "permissions do not apply to this user (root)";
  }
  project.notes = "second";
  EXPECT_THROW(saveProject(project, file), InputError);
  fs::permissions(directory, fs::perms::owner_all);
  EXPECT_EQ(loadProject(file).notes, "first");
}

TEST(ProjectAtomicSave, AnInvalidProjectIsRefusedBeforeWriting) {
  const fs::path directory = test::scratchDirectory("project-invalid-save");
  const fs::path file = directory / "actor.skelfit";
  Project project;
  project.notes = "first";
  saveProject(project, file);
  project.partition.threshold = std::numeric_limits<double>::quiet_NaN();
  try {
    saveProject(project, file);
    ADD_FAILURE() << "a NaN threshold was saved";
  } catch (const InputError& error) {
    EXPECT_EQ(error.kind(), ErrorKind::kInvalid);
    EXPECT_NE(error.problem().find("threshold"), std::string::npos) << error.what();
  }
  project.partition.threshold = 15.0;
  project.solver.local = "{not json";
  EXPECT_THROW(saveProject(project, file), InputError);
  project.solver.local.clear();
  project.trials = {SessionTrial{"gym", "", {"/x.trc", "", 0}, {}}};
  EXPECT_THROW(saveProject(project, file), InputError);
  EXPECT_EQ(loadProject(file).notes, "first");
}

TEST(ProjectRecovery, FoundWhenNewerThanTheProjectAndDiscarded) {
  const fs::path directory = test::scratchDirectory("project-recovery");
  const fs::path file = directory / "actor.skelfit";
  EXPECT_EQ(recoveryPathFor(file), directory / ".actor.skelfit.recovery");
  Project project = fullProject(directory);
  project.file = file;
  saveProject(project, file);
  EXPECT_FALSE(findRecovery(file).has_value());

  project.notes = "edited, not saved";
  saveRecovery(project);
  const auto now = fs::last_write_time(file);
  fs::last_write_time(recoveryPathFor(file), now + std::chrono::seconds(5));
  ASSERT_TRUE(findRecovery(file).has_value());
  EXPECT_EQ(*findRecovery(file), recoveryPathFor(file));
  const Project recovered = loadRecovery(file);
  EXPECT_EQ(recovered.file, file);
  EXPECT_EQ(recovered.notes, "edited, not saved");
  EXPECT_EQ(recovered.gym->path, project.gym->path);

  // Saved again since: the recovery file is older and not offered.
  fs::last_write_time(recoveryPathFor(file), now - std::chrono::seconds(5));
  EXPECT_FALSE(findRecovery(file).has_value());
  discardRecovery(file);
  EXPECT_FALSE(fs::exists(recoveryPathFor(file)));
  discardRecovery(file);  // nothing to remove is not an error
}

TEST(ProjectRecovery, UntitledProjectsRecoverFromTheUserDirectory) {
  const fs::path directory = test::scratchDirectory("project-recovery-untitled");
  const char* previous = std::getenv("XDG_STATE_HOME");
  const std::string saved = previous == nullptr ? "" : previous;
  ::setenv("XDG_STATE_HOME", (directory / "state").c_str(), 1);
  const fs::path recovery = recoveryPathFor("");
  EXPECT_EQ(recovery, directory / "state" / "skelfit" / "recovery" / "untitled.skelfit.recovery");
  Project project = fullProject(directory / "session");
  saveRecovery(project);
  ASSERT_TRUE(findRecovery("").has_value());
  const Project recovered = loadRecovery("");
  EXPECT_TRUE(recovered.file.empty());
  EXPECT_EQ(recovered.trials[1].file.path, project.trials[1].file.path);
  discardRecovery("");
  EXPECT_FALSE(findRecovery("").has_value());
  if (previous == nullptr) {
    ::unsetenv("XDG_STATE_HOME");
  } else {
    ::setenv("XDG_STATE_HOME", saved.c_str(), 1);
  }
}

TEST(ProjectVersion, ANewerVersionIsRefusedSayingWhichVersionIsRead) {
  const fs::path directory = test::scratchDirectory("project-newer");
  const fs::path file = directory / "future.skelfit";
  Json document = minimalDocument();
  document["version"] = 2;
  document["hologram"] = true;  // unknown to this version: the version is reported first
  const InputError error = documentError(file, document);
  EXPECT_EQ(error.kind(), ErrorKind::kVersion);
  EXPECT_EQ(std::string(error.what()),
            file.string() +
                ": project version 2 was written by a newer SkelFit; this program reads project "
                "versions up to 1");
}

TEST(ProjectMigration, Version0LayoutIsMigrated) {
  const fs::path directory = test::scratchDirectory("project-v0");
  writeTrial(directory / "takes" / "gym.trc", "old gym");
  const fs::path file = directory / "old.skelfit";
  test::writeFileBytes(file, R"({"format": "skelfit-project", "version": 0,
    "trial": "takes/gym.trc", "template": "humanoid", "markerset": "cmu41",
    "threshold": 12.5, "notes": "from the first release"})");
  const Project project = loadProject(file);
  ASSERT_TRUE(project.gym.has_value());
  EXPECT_EQ(project.gym->path, directory / "takes" / "gym.trc");
  EXPECT_EQ(project.gym->sha256, sha256Hex("old gym"));  // recorded from the file found
  ASSERT_TRUE(project.skeletonTemplate && project.markerSet);
  EXPECT_EQ(project.skeletonTemplate->origin, ResourceOrigin::kBundled);
  EXPECT_EQ(templateToJson(project.skeletonTemplate->value),
            templateToJson(loadTemplate("humanoid")));
  EXPECT_EQ(project.markerSet->bundledName, "cmu41");
  EXPECT_EQ(project.partition.threshold, 12.5);
  EXPECT_EQ(project.notes, "from the first release");

  // Saved again, it is a version 1 document with everything embedded.
  saveProject(project, file);
  const Json stored = Json::parse(test::readFileBytes(file));
  EXPECT_EQ(stored["version"], 1);
  EXPECT_EQ(stored["gym"]["path"], "takes/gym.trc");
  EXPECT_TRUE(stored["template"]["document"].is_object());
  EXPECT_EQ(loadProject(file).gym->sha256, sha256Hex("old gym"));

  test::writeFileBytes(file, R"({"format": "skelfit-project", "version": 0, "trial": 7})");
  const InputError error = loadError(file);
  EXPECT_NE(error.problem().find("trial: must be a string"), std::string::npos) << error.what();
}

TEST(ProjectHostile, TruncatedAndNonJsonDocuments) {
  const fs::path directory = test::scratchDirectory("project-truncated");
  const fs::path file = directory / "actor.skelfit";
  saveProject(fullProject(directory), file);
  const std::string whole = test::readFileBytes(file);
  test::writeFileBytes(file, whole.substr(0, whole.size() / 2));
  InputError error = loadError(file);
  EXPECT_EQ(error.kind(), ErrorKind::kTruncated) << error.what();
  EXPECT_EQ(error.file(), file.string());

  test::writeFileBytes(file, "");
  EXPECT_EQ(loadError(file).kind(), ErrorKind::kTruncated);
  test::writeFileBytes(file, "PK\x03\x04 not a project");
  error = loadError(file);
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_NE(error.problem().find("not valid JSON"), std::string::npos) << error.what();
  test::writeFileBytes(file, "[1, 2, 3]");
  EXPECT_EQ(loadError(file).kind(), ErrorKind::kCorrupt);
  test::writeFileBytes(file, std::string(100000, '[') + std::string(100000, ']'));
  error = loadError(file);
  EXPECT_EQ(error.kind(), ErrorKind::kCorrupt);
  EXPECT_NE(error.problem().find("nested"), std::string::npos) << error.what();
  test::writeFileBytes(file, R"({"format": "skelfit-project", "version": 1, "notes": "a",
    "notes": "b"})");
  EXPECT_NE(loadError(file).problem().find("duplicate key \"notes\""), std::string::npos);
  EXPECT_EQ(loadError(directory / "absent.skelfit").kind(), ErrorKind::kIo);
  EXPECT_EQ(loadError(directory).kind(), ErrorKind::kIo);
}

TEST(ProjectHostile, WrongTypesNameTheirPlaceInTheDocument) {
  const fs::path directory = test::scratchDirectory("project-types");
  const fs::path file = directory / "bad.skelfit";
  const auto problemOf = [&](const std::function<void(Json&)>& spoil) {
    Json document = minimalDocument();
    spoil(document);
    const InputError error = documentError(file, document);
    EXPECT_EQ(error.file(), file.string());
    return error.problem();
  };
  EXPECT_EQ(problemOf([](Json& d) { d["trials"][1]["sha256"] = 42; }),
            "trials[1].sha256: must be a string, not a number");
  EXPECT_EQ(problemOf([](Json& d) { d["trials"][1]["sha256"] = "abc"; }),
            "trials[1].sha256: must be 64 lower-case hexadecimal digits");
  EXPECT_EQ(problemOf([](Json& d) { d["trials"][0]["id"] = "b"; }), "trials[1].id: repeats \"b\"");
  EXPECT_EQ(problemOf([](Json& d) {
              d["trials"][0]["solve"] = {{"status", "done"}};
            }),
            "trials[0].solve.status: \"done\" is not one of \"not-solved\", \"solved\", "
            "\"failed\"");
  EXPECT_EQ(problemOf([](Json& d) {
              d["partition"] = {{"threshold", "15"}};
            }),
            "partition.threshold: must be a number, not a string");
  EXPECT_EQ(problemOf([](Json& d) {
              d["partition"] = {{"threshold", -1}};
            }),
            "partition.threshold: must be positive");
  EXPECT_EQ(problemOf([](Json& d) { d["results"]["bones"]["Hips-Spine"]["length"] = "long"; }),
            "results.bones.Hips-Spine.length: must be a number, not a string");
  EXPECT_EQ(problemOf([](Json& d) {
              d["solver"] = {{"local", "threshold=15"}};
            }),
            "solver.local: must be an object, not a string");
  EXPECT_EQ(problemOf([](Json& d) { d["trials"] = Json::object(); }),
            "trials: must be an array, not an object");
  EXPECT_EQ(problemOf([](Json& d) { d["trials"][0]["paht"] = "x"; }).substr(0, 32),
            "trials[0]: unknown field \"paht\" ");
  EXPECT_EQ(problemOf([](Json& d) { d["format"] = "skelfit-template"; }),
            "format: is \"skelfit-template\", expected \"skelfit-project\"");
  EXPECT_EQ(problemOf([](Json& d) { d["trials"][0]["size"] = -4; }),
            "trials[0].size: must be between 0 and 9223372036854775807");
  EXPECT_EQ(problemOf([](Json& d) { d["associations"] = Json::parse(R"([{"label": "LKNE"}])"); }),
            "associations[0]: missing field \"segment\"");

  // An embedded document's own errors come with its place in the project.
  const std::string problem = problemOf([](Json& d) {
    d["template"] = Json::parse(R"({"document": {"format": "skelfit-template", "version": 1,
      "articulations": [{"name": "Hips", "parent": null, "offset": [0, 0]}]}})");
  });
  EXPECT_EQ(problem.rfind("template.document: articulations[0]", 0), 0u) << problem;
}

TEST(ProjectHostile, NullReadsBackAsAnUnknownNumber) {
  const fs::path directory = test::scratchDirectory("project-null-read");
  const fs::path file = directory / "p.skelfit";
  test::writeFileBytes(file, minimalDocument().dump());
  const Project project = loadProject(file);
  ASSERT_TRUE(project.results.has_value());
  EXPECT_TRUE(std::isnan(project.results->residualRms));
  EXPECT_EQ(project.results->bones.at("Hips-Spine").length, 100.0);
  EXPECT_TRUE(std::isnan(project.results->bones.at("Hips-Spine").standardDeviation));
  EXPECT_TRUE(project.trials[0].file.sha256.empty());  // no file there to take a digest of
}

TEST(ProjectHostile, FilesOver64MiBAreRefusedUnread) {
  const fs::path directory = test::scratchDirectory("project-large");
  const fs::path file = directory / "huge.skelfit";
  test::writeFileBytes(file, "{");
  fs::resize_file(file, kMaxProjectBytes + 1);  // sparse: no disk used
  const InputError error = loadError(file);
  EXPECT_EQ(error.kind(), ErrorKind::kInvalid);
  EXPECT_EQ(error.file(), file.string());
  EXPECT_NE(error.problem().find("too large"), std::string::npos) << error.what();
}

TEST(ProjectResources, EmbeddedDocumentsKeepTheProjectWhenTheSourceFileChanges) {
  const fs::path directory = test::scratchDirectory("project-embedded");
  SkeletonTemplate tall = loadTemplate("humanoid");
  tall.setName("tall");
  tall.articulation(1).lengthScale = 1.2;
  const fs::path source = directory / "templates" / "tall.json";
  fs::create_directories(source.parent_path());
  test::writeFileBytes(source, templateToJson(tall));

  Project project;
  project.skeletonTemplate = templateResource(source.string());
  EXPECT_EQ(project.skeletonTemplate->origin, ResourceOrigin::kFile);
  const fs::path file = directory / "projects" / "actor.skelfit";
  fs::create_directories(file.parent_path());
  saveProject(project, file);
  EXPECT_EQ(Json::parse(test::readFileBytes(file))["template"]["file"], "../templates/tall.json");

  test::writeFileBytes(source, "not a template any more");
  const Project loaded = loadProject(file);
  ASSERT_TRUE(loaded.skeletonTemplate.has_value());
  EXPECT_EQ(loaded.skeletonTemplate->file, source);
  EXPECT_EQ(loaded.skeletonTemplate->value.name(), "tall");
  EXPECT_EQ(templateToJson(loaded.skeletonTemplate->value), templateToJson(tall));

  // Without the embedded document the file is read, and its errors name the project's field.
  Json document = Json::parse(test::readFileBytes(file));
  document["template"].erase("document");
  test::writeFileBytes(file, document.dump());
  const InputError error = loadError(file);
  EXPECT_EQ(error.file(), file.string());
  EXPECT_EQ(error.problem().rfind("template.file: ", 0), 0u) << error.what();
}
