#include "skelfit/app/panels/EnvelopeToolBar.h"

#include <QAction>
#include <QLabel>
#include <QSlider>
#include <cmath>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/EnvelopeBuilder.h"
#include "skelfit/app/view/SceneView.h"

namespace skelfit::app {

EnvelopeToolBar::EnvelopeToolBar(Document* document, SceneView* view, QWidget* parent)
    : QToolBar(tr("Envelope"), parent),
      document_(document),
      view_(view),
      builder_(new EnvelopeBuilder(document, this)) {
  setObjectName("envelopeToolBar");
  showAction_ = addAction(tr("&Envelope"));
  showAction_->setObjectName("actionShowEnvelope");
  showAction_->setCheckable(true);
  showAction_->setChecked(view_->envelopeVisible());
  showAction_->setShortcut(QKeySequence(tr("E")));
  showAction_->setStatusTip(tr("Show the envelope over the fitted skeleton"));
  addWidget(new QLabel(tr(" Opacity "), this));
  opacity_ = new QSlider(Qt::Horizontal, this);
  opacity_->setObjectName("envelopeOpacity");
  opacity_->setRange(5, 100);
  opacity_->setValue(static_cast<int>(std::lround(100.0 * view_->envelopeOpacity())));
  opacity_->setMaximumWidth(140);
  opacity_->setToolTip(tr("Opacity of the envelope"));
  addWidget(opacity_);
  buildAction_ = addAction(tr("&Build Envelope"));
  buildAction_->setObjectName("actionBuildEnvelope");
  buildAction_->setStatusTip(tr("Build the envelope over the fitted skeleton again"));

  connect(showAction_, &QAction::toggled, view_, &SceneView::setEnvelopeVisible);
  connect(opacity_, &QSlider::valueChanged, this,
          [this](int percent) { view_->setEnvelopeOpacity(percent / 100.0); });
  connect(buildAction_, &QAction::triggered, this, [this] {
    if (builder_->build()) emit statusMessage(tr("Building the envelope…"));
  });
  connect(document_, &Document::fitSolutionChanged, this, [this] {
    if (autoBuild_ && document_->fitSolution() && builder_->build()) {
      emit statusMessage(tr("Building the envelope…"));
    }
    updateActions();
  });
  connect(builder_, &EnvelopeBuilder::busyChanged, this, &EnvelopeToolBar::updateActions);
  connect(builder_, &EnvelopeBuilder::finished, this,
          [this](bool, const QString& message) { emit statusMessage(message); });
  updateActions();
}

EnvelopeToolBar::~EnvelopeToolBar() = default;

void EnvelopeToolBar::updateActions() {
  buildAction_->setEnabled(document_->fitSolution() && !builder_->isBusy());
}

}  // namespace skelfit::app
