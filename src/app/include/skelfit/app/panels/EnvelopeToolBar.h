#pragma once
// The envelope's controls: show or hide it in the 3D view, its opacity, and building it again.

#include <QToolBar>

class QAction;
class QSlider;

namespace skelfit::app {

class Document;
class EnvelopeBuilder;
class SceneView;

/// A toolbar over a Document and the SceneView that draws it. The envelope of every new fit is
/// built in the background (EnvelopeBuilder) unless automatic building is off.
class EnvelopeToolBar : public QToolBar {
  Q_OBJECT

 public:
  EnvelopeToolBar(Document* document, SceneView* view, QWidget* parent = nullptr);
  ~EnvelopeToolBar() override;

  /// Checkable: the envelope is drawn.
  QAction* showAction() const { return showAction_; }
  /// Builds the envelope of the current fit (enabled with a fit, while no build runs).
  QAction* buildAction() const { return buildAction_; }
  /// Opacity in percent, 5..100.
  QSlider* opacitySlider() const { return opacity_; }
  EnvelopeBuilder* builder() const { return builder_; }

  /// Whether each new fit's envelope is built at once (default true).
  void setAutoBuild(bool autoBuild) { autoBuild_ = autoBuild; }

 signals:
  void statusMessage(const QString& message);

 private:
  void updateActions();

  Document* document_ = nullptr;
  SceneView* view_ = nullptr;
  EnvelopeBuilder* builder_ = nullptr;
  QAction* showAction_ = nullptr;
  QAction* buildAction_ = nullptr;
  QSlider* opacity_ = nullptr;
  bool autoBuild_ = true;
};

}  // namespace skelfit::app
