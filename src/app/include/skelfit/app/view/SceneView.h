#pragma once
// The studio's 3D view: the markers of the current frame, the selected marker's trajectory, the
// floor grid and lab axes, with camera presets. VTK stays inside the implementation.

#include <QImage>
#include <QPointF>
#include <QWidget>
#include <memory>
#include <optional>
#include <vector>

#include "skelfit/viz/Camera.h"
#include "skelfit/viz/Color.h"
#include "skelfit/viz/LabFrame.h"
#include "skelfit/viz/RotationFitActor.h"

namespace skelfit {
struct JointEstimate;
}

namespace skelfit::app {

class Document;

/// What the colour of a marker in the 3D view tells.
enum class MarkerColouring {
  kBySegment,   ///< the segment the marker rides on (markerColor())
  kByRigidSet,  ///< the partition's rigid set it belongs to (rigidSetColor())
};

/// A QVTKOpenGLNativeWidget showing a Document. Follows the document's signals; a click on a
/// marker selects it (markerPicked, and the document's selection when a document is set). When
/// the document has a posed skeleton, the skeleton of the current frame is shown.
class SceneView : public QWidget {
  Q_OBJECT

 public:
  explicit SceneView(QWidget* parent = nullptr);
  ~SceneView() override;

  /// The document to show (not owned; may be null).
  void setDocument(Document* document);
  Document* document() const { return document_; }

  /// Points the camera along a preset, framing the markers of the frames within a second of the
  /// current one (or a standing person when there is no trial).
  void applyCameraPreset(viz::CameraPreset preset);
  /// Keeps the direction, frames the whole trial.
  void fitAll();

  /// The lab's vertical axis (guessed from the data when a trial is opened).
  void setUpAxis(viz::UpAxis up);
  viz::UpAxis upAxis() const;

  void setLabelsVisible(bool visible);
  bool labelsVisible() const;
  void setTrajectoryVisible(bool visible);
  bool trajectoryVisible() const;
  void setGridVisible(bool visible);
  /// Colours the markers by segment (the default) or by rigid set.
  void setMarkerColouring(MarkerColouring colouring);
  MarkerColouring markerColouring() const;
  /// The colour of every trial marker as drawn now.
  std::vector<viz::Color> markerColors() const;
  /// Seconds of trajectory drawn before and after the current frame (default 1.5).
  void setTrajectoryWindow(double seconds);

  /// Shows a posed skeleton (joint positions in lab mm, parent indices as in SkeletonTemplate),
  /// coloured like the markers of each segment. Replaces any skeleton shown.
  void showSkeleton(const std::vector<Eigen::Vector3d>& joints, const std::vector<int>& parents);
  /// Hides the skeleton.
  void hideSkeleton();
  /// Number of bones drawn (0 when the skeleton is hidden).
  int skeletonBoneCount() const;
  /// The text in the view's upper left corner: what is shown (the trial, or a session trial of
  /// the project viewed in the gym's place), the frame, the markers seen, the selection.
  QString annotationText() const;

  // Envelope ---------------------------------------------------------------------------------

  /// Whether the document's envelope is drawn (when there is one and the frame is solved).
  void setEnvelopeVisible(bool visible);
  bool envelopeVisible() const;
  /// Opacity of the envelope, 0..1 (default 0.6).
  void setEnvelopeOpacity(double opacity);
  double envelopeOpacity() const;
  /// True when the envelope is drawn now.
  bool isEnvelopeShown() const;
  /// Number of vertices of the envelope mesh given to VTK (0 without one).
  int envelopeVertexCount() const;
  /// The envelope's vertices as drawn in the current frame (lab mm); empty when not shown.
  std::vector<Eigen::Vector3f> envelopeVertices() const;

  /// Whether the local stage's centres of rotation of the document's fit are drawn (white
  /// spheres, the current frame's estimate of every joint, drawn over the skeleton and the
  /// envelope; default true).
  void setCentresVisible(bool visible);
  /// Number of centres of rotation drawn now.
  int drawnCentreCount() const;
  /// Radius of the centres' spheres, and of the skeleton's joint spheres, mm.
  double centreRadius() const;
  double skeletonJointRadius() const;
  /// True when the centres are drawn over the rest of the scene (a renderer of a higher layer).
  bool centresDrawnOver() const;

  // Trajectories in a segment's referential and live joint estimates ---------------------

  /// Draws the selected marker's trajectory in the referential of a template segment (an
  /// articulation index), carried by the segment as it stands in the current frame, with the
  /// sphere or circle the last local fit fitted to it there, that fit's centre and the joint
  /// centre (see ReferentialTrajectory); -1 draws the trajectory in the lab (the default).
  void setTrajectoryReferential(int segment);
  int trajectoryReferential() const;
  /// Why the trajectory in the chosen referential is not drawn now (empty when it is, or when
  /// the trajectory is drawn in the lab).
  QString referentialProblem() const;
  /// What is drawn of the trajectory in a segment's referential.
  const viz::RotationFitActor& referentialActor() const;

  /// Joint estimates to draw as the centres of rotation instead of the fit's (the effect of an
  /// edited weight, see JointPreview), also as the joint of the trajectory in a segment's
  /// referential; null goes back to the fit's. A new fit or trial drops them.
  void setPreviewJoints(std::shared_ptr<const std::vector<JointEstimate>> joints);
  /// The centres of rotation drawn now, lab mm, in template order of the joints that have one.
  std::vector<Eigen::Vector3d> drawnCentres() const;

  /// Renders the scene now (normally done on the next event-loop pass after a change).
  void renderNow();
  /// The last rendered picture of the 3D view, read back from the render window, in device
  /// pixels.
  QImage grabView();

  /// The widget VTK draws into (for event filters and tests).
  QWidget* renderWidget() const;
  /// Where a marker of the current frame appears in renderWidget() coordinates (logical
  /// pixels), or nothing when it is missing in this frame or out of range.
  std::optional<QPointF> projectedMarkerPosition(int marker) const;
  /// Number of markers drawn in the current frame.
  int drawnMarkerCount() const;
  /// Number of trajectory samples drawn.
  int trajectorySampleCount() const;

  /// Sets the OpenGL surface format VTK needs as the application default. Call before the
  /// QApplication is created.
  static void installDefaultSurfaceFormat();

  /// "VTK x.y.z" for the About box.
  static QString vtkVersionText();

 signals:
  /// A click landed on a marker (its trial index).
  void markerPicked(int marker);

 protected:
  bool eventFilter(QObject* watched, QEvent* event) override;

 private:
  void onTrialChanged();
  void onAssignmentChanged();
  void onFrameChanged();
  void onSelectionChanged();
  /// Shows the document's posed skeleton at the current frame, or hides it.
  void updateSkeleton();
  void updateTrajectory();
  void updateAnnotation();
  /// Gives the document's envelope to VTK, then poses it.
  void onEnvelopeChanged();
  /// Moves the envelope to the current frame's pose by linear-blend skinning, or hides it.
  void updateEnvelope();
  /// Shows the fit's centres of rotation of the current frame, or hides them.
  void updateCentres();
  /// Recomputes the trajectory in the chosen referential (selection, segment, fit changed).
  void updateReferential();
  /// Places the trajectory in the chosen referential at the current frame.
  void placeReferential();
  void scheduleRender();
  /// Marker positions sampled over frames within `windowSeconds` of the current frame (the
  /// whole trial when negative).
  std::vector<Eigen::Vector3d> framedPoints(double windowSeconds) const;
  void frame(viz::CameraPreset preset, const std::vector<Eigen::Vector3d>& points);

  struct Impl;
  std::unique_ptr<Impl> impl_;
  Document* document_ = nullptr;
};

}  // namespace skelfit::app
