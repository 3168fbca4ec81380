#include "skelfit/app/view/SceneView.h"

#include <QVTKOpenGLNativeWidget.h>
#include <vtkAxesActor.h>
#include <vtkCamera.h>
#include <vtkCornerAnnotation.h>
#include <vtkGenericOpenGLRenderWindow.h>
#include <vtkInteractorStyleTrackballCamera.h>
#include <vtkNew.h>
#include <vtkOrientationMarkerWidget.h>
#include <vtkRenderWindowInteractor.h>
#include <vtkRenderer.h>
#include <vtkTextProperty.h>
#include <vtkVersion.h>

#include <QEvent>
#include <QFileInfo>
#include <QSurfaceFormat>
#include <QVBoxLayout>
#include <algorithm>
#include <cmath>

#include "detail/ViewSupport.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/view/ReferentialTrajectory.h"
#include "skelfit/app/view/SceneColors.h"
#include "skelfit/envelope/Envelope.h"
#include "skelfit/viz/MarkersActor.h"
#include "skelfit/viz/MeshActor.h"
#include "skelfit/viz/SkeletonActor.h"
#include "skelfit/viz/TrajectoryActor.h"

namespace skelfit::app {

namespace {

// A click selects only if the mouse moved less than this between press and release (pixels);
// more is a camera drag.
constexpr int kClickSlop = 4;
// How far from a marker's centre a click still picks it, in device pixels.
constexpr double kPickTolerance = 14.0;
// Camera presets frame the markers within this many seconds of the current frame.
constexpr double kPresetWindowSeconds = 1.0;
// The centres of rotation: white spheres this large (mm; no segment is white, and the selection
// is yellow) drawn over the scene (the skeleton's 18 mm joint spheres and the envelope would hide
// them), so that a few millimetres of move after a weight edit show.
constexpr double kCentreRadiusMm = 12.0;

}  // namespace

struct SceneView::Impl {
  QVTKOpenGLNativeWidget* widget = nullptr;
  vtkNew<vtkGenericOpenGLRenderWindow> window;
  vtkNew<vtkRenderer> renderer;
  // Drawn over `renderer` with its camera: the centres of rotation.
  vtkNew<vtkRenderer> overlay;
  vtkNew<vtkCornerAnnotation> annotation;
  vtkNew<vtkAxesActor> orientationAxes;
  vtkNew<vtkOrientationMarkerWidget> orientation;
  viz::MarkersActor markers;
  viz::TrajectoryActor trajectory;
  viz::LabFrameActor lab;
  viz::SkeletonActor skeleton;
  viz::MeshActor envelope;
  bool envelopeVisible = true;
  viz::SkeletonActor centres;
  bool centresVisible = true;
  bool skeletonOfDocument = false;  // the skeleton shown is the document's posed one
  viz::CameraPreset preset = viz::CameraPreset::kPerspective;
  MarkerColouring colouring = MarkerColouring::kBySegment;
  double trajectoryWindow = 1.5;
  bool trajectoryVisible = true;
  // The trajectory in a segment's referential.
  int referentialSegment = -1;
  std::optional<ReferentialTrajectory> referential;
  QString referentialProblem;
  viz::RotationFitActor referentialActor;
  std::shared_ptr<const std::vector<JointEstimate>> previewJoints;
  std::vector<Eigen::Vector3d> drawnCentres;
  QString annotationText;
  detail::ClickTracker clicks{kClickSlop};
  std::unique_ptr<detail::RenderScheduler> render;

  double aspect() const {
    return widget->height() > 0 ? static_cast<double>(widget->width()) / widget->height() : 0.0;
  }
};

SceneView::SceneView(QWidget* parent) : QWidget(parent), impl_(std::make_unique<Impl>()) {
  auto* layout = new QVBoxLayout(this);
  layout->setContentsMargins(0, 0, 0, 0);
  impl_->widget = new QVTKOpenGLNativeWidget(this);
  impl_->widget->setObjectName("renderWidget");
  impl_->widget->setRenderWindow(impl_->window);
  layout->addWidget(impl_->widget);
  setMinimumSize(320, 240);

  vtkRenderer* renderer = impl_->renderer;
  renderer->GradientBackgroundOn();
  renderer->SetBackground(0.075, 0.082, 0.098);
  renderer->SetBackground2(0.19, 0.21, 0.25);
  // No FXAA: with Mesa in software it leaves the 3D layer black in VTK 9.1.
  impl_->window->AddRenderer(renderer);
  impl_->window->SetNumberOfLayers(2);
  impl_->overlay->SetLayer(1);
  impl_->overlay->SetActiveCamera(renderer->GetActiveCamera());
  impl_->overlay->InteractiveOff();
  impl_->window->AddRenderer(impl_->overlay);

  vtkNew<vtkInteractorStyleTrackballCamera> style;
  impl_->window->GetInteractor()->SetInteractorStyle(style);

  impl_->lab.addTo(renderer);
  impl_->trajectory.addTo(renderer);
  impl_->skeleton.addTo(renderer);
  impl_->skeleton.setVisible(false);
  impl_->envelope.addTo(renderer);
  impl_->centres.addTo(impl_->overlay);
  impl_->centres.setUniformColor({1.0, 1.0, 1.0});
  impl_->centres.setJointRadius(kCentreRadiusMm);
  impl_->centres.setVisible(false);
  impl_->referentialActor.addTo(renderer);
  impl_->referentialActor.setVisible(false);
  impl_->markers.addTo(renderer);
  impl_->markers.setLabelsVisible(true);

  vtkTextProperty* text = impl_->annotation->GetTextProperty();
  text->SetFontFamilyToArial();
  text->SetColor(0.85, 0.87, 0.90);
  text->ShadowOn();
  impl_->annotation->SetMaximumFontSize(15);
  impl_->annotation->SetLinearFontScaleFactor(2);
  impl_->annotation->SetNonlinearFontScaleFactor(1);
  renderer->AddViewProp(impl_->annotation);

  impl_->orientation->SetOrientationMarker(impl_->orientationAxes);
  impl_->orientation->SetInteractor(impl_->window->GetInteractor());
  impl_->orientation->SetViewport(0.0, 0.0, 0.14, 0.22);
  impl_->orientation->SetEnabled(1);
  impl_->orientation->InteractiveOff();

  impl_->render = std::make_unique<detail::RenderScheduler>(this, [this] { renderNow(); });
  impl_->widget->installEventFilter(this);
  viz::applyCameraPreset(renderer, impl_->preset, impl_->lab.upAxis(),
                         viz::defaultBounds(impl_->lab.upAxis()), 4.0 / 3.0);
  updateAnnotation();
}

SceneView::~SceneView() {
  // The orientation widget holds the interactor; release it before the render window goes.
  impl_->orientation->SetEnabled(0);
}

void SceneView::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::trialChanged, this, &SceneView::onTrialChanged);
    connect(document_, &Document::assignmentChanged, this, &SceneView::onAssignmentChanged);
    connect(document_, &Document::partitionChanged, this, &SceneView::onAssignmentChanged);
    connect(document_, &Document::currentFrameChanged, this, &SceneView::onFrameChanged);
    connect(document_, &Document::selectedMarkerChanged, this, &SceneView::onSelectionChanged);
    connect(document_, &Document::skeletonChanged, this, [this] {
      updateSkeleton();
      scheduleRender();
    });
    connect(document_, &Document::envelopeChanged, this, &SceneView::onEnvelopeChanged);
    connect(document_, &Document::fitSolutionChanged, this, [this] {
      impl_->previewJoints.reset();
      updateCentres();
      updateReferential();
      scheduleRender();
    });
    connect(document_, &QObject::destroyed, this, [this] { document_ = nullptr; });
  }
  onTrialChanged();
  onEnvelopeChanged();
}

void SceneView::onTrialChanged() {
  const std::shared_ptr<const MarkerTrial> trial =
      document_ ? document_->trial() : std::shared_ptr<const MarkerTrial>();
  impl_->markers.setTrial(trial);
  impl_->trajectory.setTrial(trial);
  impl_->previewJoints.reset();
  if (trial) {
    const viz::UpAxis up = viz::guessUpAxis(*trial);
    impl_->lab.setUpAxis(up);
    const Eigen::AlignedBox3d bounds = viz::trialBounds(*trial);
    if (!bounds.isEmpty()) {
      const Eigen::Vector3d horizontal = Eigen::Vector3d::Ones() - viz::upVector(up);
      const double extent = bounds.sizes().cwiseProduct(horizontal).maxCoeff();
      const double size = std::max(4000.0, 1.6 * extent);
      // Lines every 10 cm on a room-sized floor; every 50 cm on a long walkway, where 10 cm
      // lines would blur into a flat grey far from the camera.
      impl_->lab.setGrid(bounds.center(), size, size > 9000.0 ? 500.0 : 100.0);
    }
  }
  onAssignmentChanged();
  onFrameChanged();
  onSelectionChanged();
  impl_->preset = viz::CameraPreset::kPerspective;
  applyCameraPreset(impl_->preset);
}

void SceneView::onAssignmentChanged() {
  std::vector<viz::Color> colors;
  if (document_ && document_->hasTrial()) {
    for (int m = 0; m < document_->trial()->markerCount(); ++m) {
      colors.push_back(impl_->colouring == MarkerColouring::kByRigidSet
                           ? rigidSetColor(*document_, m)
                           : markerColor(*document_, m));
    }
  }
  impl_->markers.setMarkerColors(std::move(colors));
  onSelectionChanged();
  updateReferential();
}

void SceneView::setMarkerColouring(MarkerColouring colouring) {
  if (colouring == impl_->colouring) return;
  impl_->colouring = colouring;
  onAssignmentChanged();
  scheduleRender();
}

MarkerColouring SceneView::markerColouring() const { return impl_->colouring; }

std::vector<viz::Color> SceneView::markerColors() const { return impl_->markers.markerColors(); }

void SceneView::onFrameChanged() {
  impl_->markers.setFrame(document_ ? document_->currentFrame() : 0);
  updateSkeleton();
  updateEnvelope();
  updateCentres();
  updateTrajectory();
  placeReferential();
  updateAnnotation();
  scheduleRender();
}

void SceneView::onSelectionChanged() {
  const int selected = document_ ? document_->selectedMarker() : -1;
  impl_->markers.setSelectedMarker(selected);
  impl_->trajectory.setMarker(selected);
  if (document_ && selected >= 0) {
    impl_->trajectory.setColor(markerColor(*document_, selected));
    impl_->referentialActor.setPathColor(markerColor(*document_, selected));
  }
  updateReferential();
  updateTrajectory();
  updateAnnotation();
  scheduleRender();
}

void SceneView::updateTrajectory() {
  if (!document_ || !document_->hasTrial()) {
    impl_->trajectory.setFrameRange(0, 0);
    return;
  }
  const double rate = document_->trial()->rate() > 0.0 ? document_->trial()->rate() : 100.0;
  const int half = std::max(1, static_cast<int>(std::lround(impl_->trajectoryWindow * rate)));
  const int frame = document_->currentFrame();
  impl_->trajectory.setFrameRange(frame - half, frame + half + 1);
  impl_->trajectory.setVisible(impl_->trajectoryVisible && impl_->referentialSegment < 0);
}

void SceneView::updateAnnotation() {
  QString upperLeft;
  if (document_ && document_->hasTrial()) {
    const MarkerTrial& trial = *document_->trial();
    const int frame = document_->currentFrame();
    // A session trial viewed in the gym's place is named, with the project it belongs to.
    const QString shown =
        document_->viewedSessionTrial().empty()
            ? document_->displayName()
            : tr("%1 (session trial of %2)")
                  .arg(QFileInfo(document_->trialPath()).fileName(), document_->displayName());
    upperLeft = tr("%1\nFrame %2 of %3   %4 s   %5 of %6 markers seen")
                    .arg(shown)
                    .arg(trial.firstFrame() + frame)
                    .arg(trial.firstFrame() + trial.frameCount() - 1)
                    .arg(document_->currentTime(), 0, 'f', 3)
                    .arg(impl_->markers.drawnCount())
                    .arg(trial.markerCount());
    const int selected = document_->selectedMarker();
    if (selected >= 0) {
      const QString segment = document_->segmentNameOfMarker(selected);
      upperLeft += tr("\nSelected: %1").arg(QString::fromStdString(trial.labels()[selected]));
      if (!segment.isEmpty()) upperLeft += tr(" (%1)").arg(segment);
      if (frame < trial.frameCount() && trial.isMissing(frame, selected)) {
        upperLeft += tr(", missing in this frame");
      }
    }
  } else {
    upperLeft = tr("No trial open");
  }
  impl_->annotation->SetText(vtkCornerAnnotation::UpperLeft, upperLeft.toUtf8().constData());
  impl_->annotationText = upperLeft;
  const QString upText = impl_->lab.upAxis() == viz::UpAxis::kY ? tr("Y up") : tr("Z up");
  impl_->annotation->SetText(vtkCornerAnnotation::LowerRight, upText.toUtf8().constData());
}

void SceneView::applyCameraPreset(viz::CameraPreset preset) {
  impl_->preset = preset;
  frame(preset, framedPoints(kPresetWindowSeconds));
}

void SceneView::fitAll() {
  const std::vector<Eigen::Vector3d> points = framedPoints(-1.0);
  if (points.empty()) {
    viz::fitCamera(impl_->renderer, viz::defaultBounds(impl_->lab.upAxis()), impl_->aspect());
  } else {
    viz::fitCamera(impl_->renderer, points, impl_->aspect());
  }
  scheduleRender();
}

void SceneView::frame(viz::CameraPreset preset, const std::vector<Eigen::Vector3d>& points) {
  if (points.empty()) {
    viz::applyCameraPreset(impl_->renderer, preset, impl_->lab.upAxis(),
                           viz::defaultBounds(impl_->lab.upAxis()), impl_->aspect());
  } else {
    viz::applyCameraPreset(impl_->renderer, preset, impl_->lab.upAxis(), points, impl_->aspect());
  }
  scheduleRender();
}

std::vector<Eigen::Vector3d> SceneView::framedPoints(double windowSeconds) const {
  if (!document_ || !document_->hasTrial()) return {};
  const MarkerTrial& trial = *document_->trial();
  if (windowSeconds < 0.0) return viz::trialSamplePoints(trial);
  // The frames around the current one: a preset follows the actor where it is now, so that a
  // walk across the lab does not shrink it to a dot.
  const double rate = trial.rate() > 0.0 ? trial.rate() : 100.0;
  const int half = static_cast<int>(std::lround(windowSeconds * rate));
  const int begin = std::max(0, document_->currentFrame() - half);
  const int end = std::min(trial.frameCount(), document_->currentFrame() + half + 1);
  std::vector<Eigen::Vector3d> points = viz::trialSamplePoints(trial.sliceFrames(begin, end));
  // A window in which nothing is seen falls back to the whole trial.
  return points.empty() ? viz::trialSamplePoints(trial) : points;
}

void SceneView::setUpAxis(viz::UpAxis up) {
  if (up == impl_->lab.upAxis()) return;
  impl_->lab.setUpAxis(up);
  updateAnnotation();
  applyCameraPreset(impl_->preset);
}

viz::UpAxis SceneView::upAxis() const { return impl_->lab.upAxis(); }

void SceneView::setLabelsVisible(bool visible) {
  impl_->markers.setLabelsVisible(visible);
  scheduleRender();
}

bool SceneView::labelsVisible() const { return impl_->markers.labelsVisible(); }

void SceneView::setTrajectoryVisible(bool visible) {
  impl_->trajectoryVisible = visible;
  impl_->trajectory.setVisible(visible && impl_->referentialSegment < 0);
  placeReferential();
  scheduleRender();
}

bool SceneView::trajectoryVisible() const { return impl_->trajectoryVisible; }

void SceneView::setGridVisible(bool visible) {
  impl_->lab.setVisible(visible);
  scheduleRender();
}

void SceneView::setTrajectoryWindow(double seconds) {
  impl_->trajectoryWindow = std::max(0.0, seconds);
  updateTrajectory();
  scheduleRender();
}

void SceneView::showSkeleton(const std::vector<Eigen::Vector3d>& joints,
                             const std::vector<int>& parents) {
  impl_->skeletonOfDocument = false;
  impl_->skeleton.setSkeleton(joints, parents);
  std::vector<viz::Color> colors;
  for (size_t joint = 0; joint < joints.size(); ++joint) {
    colors.push_back(viz::segmentColor(static_cast<int>(joint)));
  }
  impl_->skeleton.setJointColors(std::move(colors));
  impl_->skeleton.setVisible(true);
  scheduleRender();
}

void SceneView::updateSkeleton() {
  const std::shared_ptr<const SkeletonMotion> motion =
      document_ ? document_->skeletonMotion() : nullptr;
  const std::vector<Eigen::Vector3d> joints =
      motion ? document_->skeletonJoints(document_->currentFrame())
             : std::vector<Eigen::Vector3d>();
  if (joints.empty()) {
    // A skeleton shown through showSkeleton() stays.
    if (impl_->skeletonOfDocument) hideSkeleton();
    return;
  }
  if (impl_->skeletonOfDocument && impl_->skeleton.isVisible() &&
      impl_->skeleton.jointCount() == static_cast<int>(joints.size())) {
    impl_->skeleton.setJointPositions(joints);
  } else {
    showSkeleton(joints, motion->parents);
    impl_->skeletonOfDocument = true;
  }
}

void SceneView::hideSkeleton() {
  impl_->skeletonOfDocument = false;
  impl_->skeleton.setVisible(false);
  scheduleRender();
}

int SceneView::skeletonBoneCount() const {
  return impl_->skeleton.isVisible() ? impl_->skeleton.boneCount() : 0;
}

// Envelope -----------------------------------------------------------------------------------

void SceneView::onEnvelopeChanged() {
  const std::shared_ptr<const envelope::Envelope> skin =
      document_ ? document_->envelope() : nullptr;
  if (skin) {
    impl_->envelope.setMesh(skin->vertices, skin->triangles);
  } else {
    impl_->envelope.clear();
  }
  updateEnvelope();
  scheduleRender();
}

void SceneView::updateEnvelope() {
  const std::shared_ptr<const envelope::Envelope> skin =
      document_ ? document_->envelope() : nullptr;
  const std::shared_ptr<const FitSolution> fit = document_ ? document_->fitSolution() : nullptr;
  const int frame = document_ ? document_->currentFrame() : 0;
  bool shown = false;
  if (impl_->envelopeVisible && skin && fit && impl_->envelope.vertexCount() > 0 &&
      frame < static_cast<int>(fit->poses().size()) &&
      frame < static_cast<int>(fit->posed().size()) && fit->posed()[frame]) {
    try {
      impl_->envelope.setVertexPositions(
          envelope::deform(*skin, fit->skeleton(), fit->poses()[frame]));
      shown = true;
    } catch (const std::exception&) {
      // An envelope of another skeleton is not drawn.
      shown = false;
    }
  }
  impl_->envelope.setVisible(shown);
}

void SceneView::updateCentres() {
  const std::shared_ptr<const FitSolution> fit = document_ ? document_->fitSolution() : nullptr;
  const size_t frame = document_ ? static_cast<size_t>(document_->currentFrame()) : 0;
  std::vector<Eigen::Vector3d> centres;
  if (impl_->centresVisible && fit) {
    const std::vector<JointEstimate>& joints =
        impl_->previewJoints ? *impl_->previewJoints : fit->local.joints;
    for (const JointEstimate& joint : joints) {
      if (frame < joint.positions.size() && joint.positions[frame].allFinite()) {
        centres.push_back(joint.positions[frame]);
      }
    }
  }
  impl_->drawnCentres = centres;
  if (centres.empty()) {
    impl_->centres.setVisible(false);
    return;
  }
  impl_->centres.setSkeleton(centres, std::vector<int>(centres.size(), -1));
  impl_->centres.setVisible(true);
}

double SceneView::centreRadius() const { return impl_->centres.jointRadius(); }

double SceneView::skeletonJointRadius() const { return impl_->skeleton.jointRadius(); }

bool SceneView::centresDrawnOver() const {
  return impl_->centres.jointActor() && impl_->overlay->HasViewProp(impl_->centres.jointActor()) &&
         impl_->overlay->GetLayer() > impl_->renderer->GetLayer();
}

void SceneView::setCentresVisible(bool visible) {
  impl_->centresVisible = visible;
  updateCentres();
  scheduleRender();
}

// Trajectories in a segment's referential and live joint estimates -------------------------

void SceneView::setTrajectoryReferential(int segment) {
  impl_->referentialSegment = std::max(-1, segment);
  updateReferential();
  updateTrajectory();
  scheduleRender();
}

int SceneView::trajectoryReferential() const { return impl_->referentialSegment; }

QString SceneView::referentialProblem() const { return impl_->referentialProblem; }

const viz::RotationFitActor& SceneView::referentialActor() const { return impl_->referentialActor; }

void SceneView::updateReferential() {
  impl_->referential.reset();
  impl_->referentialProblem.clear();
  const int marker = document_ ? document_->selectedMarker() : -1;
  if (impl_->referentialSegment >= 0 && marker >= 0) {
    std::string why;
    impl_->referential = referentialTrajectory(*document_, marker, impl_->referentialSegment, &why);
    if (!impl_->referential) impl_->referentialProblem = QString::fromStdString(why);
  } else if (impl_->referentialSegment >= 0) {
    impl_->referentialProblem = tr("no marker is selected");
  }
  placeReferential();
}

void SceneView::placeReferential() {
  viz::RotationFitActor& actor = impl_->referentialActor;
  const int frame = document_ ? document_->currentFrame() : 0;
  const std::optional<Eigen::Isometry3d> pose =
      impl_->referential ? impl_->referential->poseAt(frame) : std::nullopt;
  if (!pose) {
    actor.setPath({});
    actor.clearFit();
    actor.setJoint(std::nullopt);
    actor.setVisible(false);
    return;
  }
  const ReferentialTrajectory& referential = *impl_->referential;
  actor.setPath(referential.placedAt(frame));
  if (referential.fit && referential.fit->circle) {
    actor.setCircle(*pose * referential.fit->centre, pose->linear() * referential.fit->axis,
                    referential.fit->radius);
  } else if (referential.fit) {
    actor.setSphere(*pose * referential.fit->centre, referential.fit->radius);
  } else {
    actor.clearFit();
  }
  // The joint as last estimated: the re-estimate for edited weights when there is one.
  std::optional<Eigen::Vector3d> joint = referential.jointLocal;
  if (joint && impl_->previewJoints &&
      referential.joint < static_cast<int>(impl_->previewJoints->size())) {
    for (const JointDirection& direction : (*impl_->previewJoints)[referential.joint].directions) {
      if (direction.referential == referential.segment) joint = direction.local;
    }
  }
  actor.setJoint(joint ? std::optional<Eigen::Vector3d>(*pose * *joint) : std::nullopt);
  actor.setVisible(impl_->trajectoryVisible);
}

void SceneView::setPreviewJoints(std::shared_ptr<const std::vector<JointEstimate>> joints) {
  impl_->previewJoints = std::move(joints);
  updateCentres();
  placeReferential();
  scheduleRender();
}

std::vector<Eigen::Vector3d> SceneView::drawnCentres() const { return impl_->drawnCentres; }

QString SceneView::annotationText() const { return impl_->annotationText; }

int SceneView::drawnCentreCount() const {
  return impl_->centres.isVisible() ? impl_->centres.jointCount() : 0;
}

void SceneView::setEnvelopeVisible(bool visible) {
  impl_->envelopeVisible = visible;
  updateEnvelope();
  scheduleRender();
}

bool SceneView::envelopeVisible() const { return impl_->envelopeVisible; }

void SceneView::setEnvelopeOpacity(double opacity) {
  impl_->envelope.setOpacity(opacity);
  scheduleRender();
}

double SceneView::envelopeOpacity() const { return impl_->envelope.opacity(); }

bool SceneView::isEnvelopeShown() const { return impl_->envelope.isVisible(); }

int SceneView::envelopeVertexCount() const { return impl_->envelope.vertexCount(); }

std::vector<Eigen::Vector3f> SceneView::envelopeVertices() const {
  return isEnvelopeShown() ? impl_->envelope.vertexPositions() : std::vector<Eigen::Vector3f>();
}

void SceneView::scheduleRender() { impl_->render->schedule(); }

void SceneView::renderNow() { detail::renderVtkWidget(impl_->widget, impl_->window); }

QImage SceneView::grabView() { return impl_->widget->grabFramebuffer(); }

QWidget* SceneView::renderWidget() const { return impl_->widget; }

std::optional<QPointF> SceneView::projectedMarkerPosition(int marker) const {
  if (!document_ || !document_->hasTrial()) return std::nullopt;
  const MarkerTrial& trial = *document_->trial();
  const int frame = document_->currentFrame();
  if (marker < 0 || marker >= trial.markerCount() || frame >= trial.frameCount() ||
      trial.isMissing(frame, marker)) {
    return std::nullopt;
  }
  const Eigen::Vector3d& p = trial.position(frame, marker);
  impl_->renderer->SetWorldPoint(p.x(), p.y(), p.z(), 1.0);
  impl_->renderer->WorldToDisplay();
  double display[3];
  impl_->renderer->GetDisplayPoint(display);
  const double ratio = impl_->widget->devicePixelRatioF();
  const int* size = impl_->window->GetSize();
  return QPointF(display[0] / ratio, (size[1] - 1 - display[1]) / ratio);
}

int SceneView::drawnMarkerCount() const { return impl_->markers.drawnCount(); }

int SceneView::trajectorySampleCount() const {
  return impl_->trajectory.isVisible() ? impl_->trajectory.sampleCount() : 0;
}

void SceneView::installDefaultSurfaceFormat() {
  QSurfaceFormat::setDefaultFormat(QVTKOpenGLNativeWidget::defaultFormat());
}

QString SceneView::vtkVersionText() {
  return QStringLiteral("VTK %1").arg(QString::fromLatin1(vtkVersion::GetVTKVersion()));
}

bool SceneView::eventFilter(QObject* watched, QEvent* event) {
  QPoint click;
  if (watched == impl_->widget && impl_->clicks.isClick(event, &click)) {
    // VTK display coordinates are device pixels from the bottom left.
    const double ratio = impl_->widget->devicePixelRatioF();
    const int* size = impl_->window->GetSize();
    const double x = click.x() * ratio;
    const double y = size[1] - 1 - click.y() * ratio;
    const int marker = impl_->markers.pick(impl_->renderer, x, y, kPickTolerance * ratio);
    if (marker >= 0) {
      emit markerPicked(marker);
      if (document_) document_->setSelectedMarker(marker);
    }
  }
  return QWidget::eventFilter(watched, event);
}

}  // namespace skelfit::app
