#include "skelfit/app/document/SolverSettings.h"

#include "skelfit/app/document/Document.h"

namespace skelfit::app {

bool SolverSettings::isValid(std::string* why) const {
  std::string problem;
  if (!local.isValid(&problem)) {
    if (why) *why = "local stage: " + problem;
    return false;
  }
  if (!global.isValid(&problem)) {
    if (why) *why = "global stage: " + problem;
    return false;
  }
  if (!quality.isValid(&problem)) {
    if (why) *why = "quality thresholds: " + problem;
    return false;
  }
  return true;
}

SolverSettings solverSettingsOf(const Project& project) {
  SolverSettings settings;
  const std::string source = project.file.string();
  if (!project.solver.local.empty()) {
    settings.local = localSettingsFromProject(project.solver.local, source);
  }
  if (!project.solver.global.empty()) {
    settings.global = globalSettingsFromProject(project.solver.global, source);
  }
  if (!project.solver.quality.empty()) {
    settings.quality = qualityThresholdsFromJson(project.solver.quality, source);
  }
  return settings;
}

LocalSettings effectiveLocalSettings(const LocalSettings& base, const PartitionRecord& partition,
                                     const std::vector<MarkerAssociation>& associations) {
  LocalSettings settings = base;
  settings.threshold = partition.threshold;
  settings.robustSpread = partition.robustSpread;
  settings.expectedSetCount = partition.expectedSetCount;
  settings.overrides.clear();
  for (const MarkerAssociation& association : associations) {
    MarkerOverride override;
    override.label = association.label;
    override.segment = association.segment;
    if (association.weight) override.weight = *association.weight;
    if (association.noisy) override.noisy = *association.noisy ? 1 : 0;
    settings.overrides.push_back(std::move(override));
  }
  return settings;
}

void storeSolverSettings(const LocalSettings& local, const GlobalSettings& global,
                         const QualityThresholds& quality, Project* project) {
  project->solver.local = localSettingsToJson(local);
  project->solver.global = globalSettingsToJson(global);
  project->solver.quality =
      quality == QualityThresholds() ? std::string() : qualityThresholdsToJson(quality);
}

SolverSettingsEditCommand::SolverSettingsEditCommand(Document* document, SolverSettings after,
                                                     const QString& text, QUndoCommand* parent)
    : DocumentValueCommand(document, document->solverSettings(), std::move(after), text, parent) {}

void SolverSettingsEditCommand::apply(const SolverSettings& value) {
  document_->setSolverSettings(value);
}

}  // namespace skelfit::app
