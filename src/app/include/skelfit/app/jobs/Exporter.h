#pragma once
// File > Export: the fitted motion as BVH (with the CLI's unit and lab up-axis options), the
// fitted model as C3D, the calibrated subject as a Vicon skeleton (.vsk), the envelope mesh
// (.obj, .ply, .stl) and the rigged, animated envelope as glTF binary (.glb). Every file is
// written atomically.

#include <QObject>
#include <QString>
#include <optional>

#include "skelfit/core/Bvh.h"

class QAction;
class QMenu;
class QWidget;

namespace skelfit::app {

class Document;

/// The Export menu over a Document. Each export is enabled only when what it writes exists:
/// BVH with a fit, the fitted C3D after the global stage, the mesh and glTF with an envelope.
/// Failures name the file and the problem (a message box when interactive).
class Exporter : public QObject {
  Q_OBJECT

 public:
  /// `window` parents the dialogs.
  Exporter(Document* document, QWidget* window);
  ~Exporter() override;

  /// The "Export" submenu (owned by the exporter).
  QMenu* menu() const { return menu_; }
  QAction* bvhAction() const { return bvhAction_; }
  QAction* fittedC3dAction() const { return c3dAction_; }
  QAction* vskAction() const { return vskAction_; }
  QAction* envelopeMeshAction() const { return meshAction_; }
  QAction* gltfAction() const { return gltfAction_; }

  /// Where an export dialog starts: the project's folder (else the folder of the last export,
  /// else the trial's), when it can be written to (else the home folder), with a file name made
  /// from the actor and the trial ("Actor_trial.bvh"; the trial's name alone without an actor).
  QString suggestedPath(const QString& suffix) const;

  /// When false, errors are not shown in message boxes (tests); true by default.
  void setInteractive(bool interactive) { interactive_ = interactive; }

  /// Writes the fitted motion as BVH; labUp empty: detected from the motion (as the CLI does).
  bool exportBvh(const QString& path, BvhUnits units, std::optional<LabUpAxis> labUp,
                 QString* why = nullptr);
  /// Writes the global stage's fitted model (joint centres and fitted markers) as C3D.
  bool exportFittedC3d(const QString& path, QString* why = nullptr);
  /// Writes the fitted skeleton and its markers as a calibrated Vicon subject, as `skelfit fit
  /// --vsk` does: the structure of the subject file (.vsk, .vst) the project's template, else its
  /// marker set, was read from while the document still uses it; else a VSK built from the
  /// skeleton. A subject file that cannot be read any more fails the export, naming it.
  bool exportVsk(const QString& path, QString* why = nullptr);
  /// Writes the envelope's rest-pose mesh; the format follows the extension.
  bool exportEnvelopeMesh(const QString& path, QString* why = nullptr);
  /// Writes the rigged envelope, its skeleton and the fitted motion as glTF binary.
  bool exportGltf(const QString& path, QString* why = nullptr);

 signals:
  /// A file was written ("Exported FILE"), or an export failed ("FILE: problem").
  void statusMessage(const QString& message);

 private:
  void updateActions();
  void chooseBvh();
  /// Asks for a file name with the given filter and default suffix; empty when cancelled.
  QString chooseFile(const QString& title, const QString& filter, const QString& suffix);
  void report(bool ok, const QString& path, const QString& why);

  Document* document_ = nullptr;
  QWidget* window_ = nullptr;
  QMenu* menu_ = nullptr;
  QAction* bvhAction_ = nullptr;
  QAction* c3dAction_ = nullptr;
  QAction* vskAction_ = nullptr;
  QAction* meshAction_ = nullptr;
  QAction* gltfAction_ = nullptr;
  bool interactive_ = true;
};

}  // namespace skelfit::app
