#pragma once
// Building the envelope of a fit's skeleton off the GUI thread.

#include <QObject>
#include <QString>
#include <memory>

#include "skelfit/envelope/Envelope.h"

template <typename T>
class QFutureWatcher;

namespace skelfit::app {

class Document;
struct FitSolution;

/// Builds the envelope (envelope::buildEnvelope) over the fitted skeleton of a Document's fit on
/// a worker thread and gives it to the document, unless the document's fit changed meanwhile.
/// A build asked for while one runs starts when it is done (only the latest is kept).
class EnvelopeBuilder : public QObject {
  Q_OBJECT

 public:
  explicit EnvelopeBuilder(Document* document, QObject* parent = nullptr);
  ~EnvelopeBuilder() override;

  void setSettings(const envelope::EnvelopeSettings& settings) { settings_ = settings; }
  const envelope::EnvelopeSettings& settings() const { return settings_; }

  /// Starts building the envelope of the document's current fit; false without a fit.
  bool build();
  bool isBusy() const { return busy_; }
  /// Blocks until the builds asked for have finished and reported.
  void waitForFinished();

 signals:
  void busyChanged(bool busy);
  /// A build finished: ok (and the envelope went to the document), or why not.
  void finished(bool ok, const QString& message);

 private:
  struct Outcome {
    std::shared_ptr<const envelope::Envelope> envelope;
    std::shared_ptr<const FitSolution> solution;
    QString error;
    double seconds = 0.0;
  };
  void start(std::shared_ptr<const FitSolution> solution);
  void onFinished();

  Document* document_ = nullptr;
  envelope::EnvelopeSettings settings_;
  QFutureWatcher<Outcome>* watcher_ = nullptr;
  std::shared_ptr<const FitSolution> pending_;
  bool busy_ = false;
};

}  // namespace skelfit::app
