#pragma once
// The solver settings a document holds for its next fit: both stages' settings, as the project
// file stores them (Project::solver), and the undo command that edits them. No widgets here.

#include <QString>
#include <vector>

#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/document/FitQuality.h"
#include "skelfit/core/Project.h"
#include "skelfit/solver/GlobalStage.h"
#include "skelfit/solver/LocalStage.h"

namespace skelfit::app {

class Document;

/// The settings of the local and the global stage, and the limits a fit's quality is judged by.
struct SolverSettings {
  LocalSettings local;
  GlobalSettings global;
  QualityThresholds quality;

  /// Both stages' and the thresholds' isValid(); says which is wrong.
  bool isValid(std::string* why) const;
};

/// The settings a project records (defaults for an empty text). Throws InputError (kInvalid)
/// naming the project's file when a text is not valid settings.
SolverSettings solverSettingsOf(const Project& project);

/// The local settings a fit runs with: `base` with the partition's threshold, spread kind and
/// expected set count, and the manual associations as marker overrides (segment, weight, noisy
/// flag), which replace any overrides `base` carries.
LocalSettings effectiveLocalSettings(const LocalSettings& base, const PartitionRecord& partition,
                                     const std::vector<MarkerAssociation>& associations);

/// Writes the settings into the project's solver record (as localSettingsToJson /
/// globalSettingsToJson / qualityThresholdsToJson; the thresholds only when they are not the
/// defaults, so projects without them stay as they were).
void storeSolverSettings(const LocalSettings& local, const GlobalSettings& global,
                         const QualityThresholds& quality, Project* project);

/// An edit of the solver settings (one value of either stage, or several at once).
class SolverSettingsEditCommand : public DocumentValueCommand<SolverSettings> {
 public:
  /// `before` is the document's settings now.
  SolverSettingsEditCommand(Document* document, SolverSettings after, const QString& text,
                            QUndoCommand* parent = nullptr);

 protected:
  void apply(const SolverSettings& value) override;
};

}  // namespace skelfit::app
