#pragma once
// The effect of an edited marker weight or noisy flag, shown at once (paper Fig. 11-12): the
// joints are re-estimated in the background with the local stage's joint estimation
// (estimateJoints) for the last fit's marker assignment with the document's weights and flags,
// without running the whole fit again.

#include <QObject>
#include <memory>
#include <vector>

#include "skelfit/solver/LocalStage.h"

template <typename T>
class QFutureWatcher;

namespace skelfit::app {

class Document;
struct FitSolution;

/// Follows a Document: when its manual associations change while it has a fit, the fit's marker
/// assignment gets the document's weight and noisy flag of every marker (segments stay the
/// fit's), and estimateJoints() runs on a worker thread with the fit's local settings. The
/// result replaces the previous one (previewChanged); edits made while it runs start one more
/// estimation when it is done. A new fit or trial drops the preview.
class JointPreview : public QObject {
  Q_OBJECT

 public:
  explicit JointPreview(QObject* parent = nullptr);
  /// Waits for a running estimation.
  ~JointPreview() override;

  /// The document to follow (not owned; may be null).
  void setDocument(Document* document);

  /// The fit's assignment with the document's weights and noisy flags (empty without a fit).
  static std::vector<MarkerAssignment> previewAssignments(const Document& document);

  /// The last estimated joints (template order), or null when there is nothing to preview (no
  /// fit, or the weights and flags are the fit's).
  const std::shared_ptr<const std::vector<JointEstimate>>& joints() const { return joints_; }
  /// Articulations whose joint has a centre fit of a marker whose weight or flag differs from
  /// the fit's (the joints the edit affects).
  const std::vector<int>& affectedJoints() const { return affected_; }
  bool isRunning() const { return running_; }
  /// Blocks until no estimation runs and the last result has been reported.
  void waitForFinished();

 signals:
  /// joints() changed (a new estimate, or the preview was dropped).
  void previewChanged();

 private:
  void schedule();
  void start();
  void onFinished();
  void drop();

  Document* document_ = nullptr;
  QFutureWatcher<std::vector<JointEstimate>>* watcher_ = nullptr;
  bool running_ = false;
  bool pending_ = false;
  /// The fit the running estimation started from (its result is dropped for another fit).
  std::shared_ptr<const FitSolution> fit_;
  std::vector<int> runningAffected_;
  std::shared_ptr<const std::vector<JointEstimate>> joints_;
  std::vector<int> affected_;
};

}  // namespace skelfit::app
