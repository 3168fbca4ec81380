#pragma once
// The solver settings dock: the main settings of the local and global stages the next fit runs
// with, each edit an undo command on the document (SolverSettingsEditCommand).

#include <QString>
#include <QWidget>
#include <functional>
#include <vector>

#include "skelfit/app/document/SolverSettings.h"

class QFormLayout;

namespace skelfit::app {

class Document;

/// A form over Document::solverSettings(). Each editor is named after the setting it edits
/// (objectName "huberMm", "smoothnessWeight", "jointLimits", "slidingMarkers", "symmetric",
/// "calibrationFrames", "polishIterations", "centreWeighting", "noisyWeight", "centreOutlierMm",
/// "templateHinges", "minArcDegrees", "maxPrecisionMm"); a changed value pushes one command, and
/// the form follows the document (undo, redo, an opened project). The partition's threshold,
/// spread kind and expected set count are edited in the partition panel.
class SolverSettingsPanel : public QWidget {
  Q_OBJECT

 public:
  explicit SolverSettingsPanel(QWidget* parent = nullptr);
  ~SolverSettingsPanel() override;

  /// The document to edit (not owned; may be null).
  void setDocument(Document* document);

 signals:
  /// Something to tell the user (a refused edit), for the status bar.
  void message(const QString& text);

 private:
  /// One editor and how it shows the document's settings.
  struct Field {
    QWidget* editor = nullptr;
    std::function<void(const SolverSettings&)> show;
  };

  void addDouble(QFormLayout* form, const char* name, const QString& label, const QString& tip,
                 double minimum, double maximum, int decimals,
                 std::function<double&(SolverSettings&)> value);
  void addInteger(QFormLayout* form, const char* name, const QString& label, const QString& tip,
                  int minimum, int maximum, std::function<int&(SolverSettings&)> value);
  void addFlag(QFormLayout* form, const char* name, const QString& label, const QString& tip,
               std::function<void(SolverSettings&, bool)> set,
               std::function<bool(const SolverSettings&)> get);
  void addChoice(QFormLayout* form, const char* name, const QString& label, const QString& tip,
                 const QStringList& items, std::function<void(SolverSettings&, int)> set,
                 std::function<int(const SolverSettings&)> get);
  /// Pushes the edit `change` of the document's settings, named after `label`.
  void edit(const QString& label, const std::function<void(SolverSettings&)>& change);
  void refresh();

  Document* document_ = nullptr;
  std::vector<Field> fields_;
};

}  // namespace skelfit::app
