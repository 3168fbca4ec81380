// The VTK actors and camera framing of skelfit_viz, without a window.

#include <vtkActor.h>
#include <vtkCamera.h>
#include <vtkMatrix4x4.h>
#include <vtkNew.h>
#include <vtkRenderer.h>

#include <QtTest>
#include <cmath>
#include <limits>

#include "StudioTestTrials.h"
#include "skelfit/core/Resources.h"
#include "skelfit/viz/Camera.h"
#include "skelfit/viz/Color.h"
#include "skelfit/viz/LabFrame.h"
#include "skelfit/viz/MarkersActor.h"
#include "skelfit/viz/SkeletonActor.h"
#include "skelfit/viz/TrajectoryActor.h"

using skelfit::MarkerTrial;
namespace viz = skelfit::viz;

namespace {

// Normalised device coordinates of a point through the renderer's camera.
Eigen::Vector3d project(vtkRenderer* renderer, double aspect, const Eigen::Vector3d& point) {
  vtkMatrix4x4* matrix =
      renderer->GetActiveCamera()->GetCompositeProjectionTransformMatrix(aspect, -1.0, 1.0);
  const double in[4] = {point.x(), point.y(), point.z(), 1.0};
  double out[4];
  matrix->MultiplyPoint(in, out);
  return Eigen::Vector3d(out[0] / out[3], out[1] / out[3], out[2] / out[3]);
}

// Swaps a Z-up trial to Y up (a proper rotation: X->Z, Y->X, Z->Y).
MarkerTrial toYUp(const MarkerTrial& trial) {
  MarkerTrial out(trial.labels(), trial.frameCount(), trial.rate());
  for (int f = 0; f < trial.frameCount(); ++f) {
    for (int m = 0; m < trial.markerCount(); ++m) {
      if (trial.isMissing(f, m)) continue;
      const Eigen::Vector3d& p = trial.position(f, m);
      out.setPosition(f, m, Eigen::Vector3d(p.y(), p.z(), p.x()));
    }
  }
  return out;
}

}  // namespace

class VizTest : public QObject {
  Q_OBJECT

 private slots:
  void markersActorDrawsOnlySeenMarkers() {
    skelfit::test::StudioTrialOptions options;
    options.frames = 60;
    auto trial = std::make_shared<const MarkerTrial>(skelfit::test::makeStudioTrial(options));
    viz::MarkersActor markers;
    QCOMPARE(markers.drawnCount(), 0);
    markers.setTrial(trial);
    QCOMPARE(markers.drawnCount(), 41);
    markers.setFrame(options.gapBegin);
    QCOMPARE(markers.drawnCount(), 40);
    markers.setFrame(1000);
    QCOMPARE(markers.drawnCount(), 0);
    markers.setFrame(0);
    markers.setVisible(false);
    QVERIFY(!markers.sphereActor()->GetVisibility());
    markers.setVisible(true);
    QVERIFY(markers.sphereActor()->GetVisibility());
  }

  void trajectoryBreaksAtGaps() {
    auto trial = std::make_shared<MarkerTrial>(std::vector<std::string>{"A", "B"}, 30, 100.0);
    for (int f = 0; f < 30; ++f) {
      if (f >= 10 && f < 15) continue;  // gap
      if (f == 20) continue;            // one-frame gap
      trial->setPosition(f, 0, Eigen::Vector3d(f, 0, 0));
    }
    trial->setPosition(3, 1, Eigen::Vector3d::Zero());  // B: a single sample, no line
    viz::TrajectoryActor trajectory;
    trajectory.setTrial(trial);
    trajectory.setMarker(0);
    trajectory.setFrameRange(0, 30);
    QCOMPARE(trajectory.pieceCount(), 3);
    QCOMPARE(trajectory.sampleCount(), 24);
    trajectory.setFrameRange(-100, 12);  // clamped
    QCOMPARE(trajectory.pieceCount(), 1);
    QCOMPARE(trajectory.sampleCount(), 10);
    trajectory.setMarker(1);
    trajectory.setFrameRange(0, 30);
    QCOMPARE(trajectory.pieceCount(), 0);
    QVERIFY(!trajectory.actor()->GetVisibility());
  }

  void skeletonSkipsBonesOfMissingJointsAndBadParents() {
    const skelfit::SkeletonTemplate skeleton = skelfit::loadTemplate("humanoid");
    std::vector<Eigen::Vector3d> joints = skelfit::jointPositions(
        skeleton, skelfit::Pose{Eigen::Vector3d(0, 900, 0), Eigen::Quaterniond::Identity(),
                                skeleton.restDofValues()});
    std::vector<int> parents;
    for (const auto& articulation : skeleton.articulations()) {
      parents.push_back(articulation.parent);
    }
    viz::SkeletonActor actor;
    actor.setSkeleton(joints, parents);
    QCOMPARE(actor.jointCount(), skeleton.articulationCount());
    QCOMPARE(actor.boneCount(), skeleton.articulationCount() - 1);

    const int head = skeleton.find("Head");
    joints[head] = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
    actor.setJointPositions(joints);
    // The head has no child in the template, so only its own bone goes.
    QCOMPARE(actor.boneCount(), skeleton.articulationCount() - 2);

    std::vector<int> loops = parents;
    loops[1] = 5;  // a parent after its child is treated as a root
    actor.setSkeleton(joints, loops);
    QCOMPARE(actor.boneCount(), skeleton.articulationCount() - 3);
    QVERIFY_EXCEPTION_THROWN(actor.setSkeleton(joints, {0, -1}), std::invalid_argument);
  }

  void upAxisIsGuessedForZUpAndYUpLabs() {
    const MarkerTrial zUp = skelfit::test::makeStudioTrial();
    QCOMPARE(viz::guessUpAxis(zUp), viz::UpAxis::kZ);
    QCOMPARE(viz::guessUpAxis(toYUp(zUp)), viz::UpAxis::kY);
    QCOMPARE(viz::guessUpAxis(MarkerTrial({"A"}, 4, 10.0)), viz::UpAxis::kZ);  // no data
  }

  void presetsFrameEveryPointInsideTheView() {
    const MarkerTrial trial = skelfit::test::makeStudioTrial();
    const std::vector<Eigen::Vector3d> points = viz::trialSamplePoints(trial);
    QVERIFY(points.size() > 41 * 10);
    for (double aspect : {0.6, 1.0, 1.6, 2.4}) {
      for (auto preset : {viz::CameraPreset::kFront, viz::CameraPreset::kSide,
                          viz::CameraPreset::kTop, viz::CameraPreset::kPerspective}) {
        vtkNew<vtkRenderer> renderer;
        viz::applyCameraPreset(renderer, preset, viz::UpAxis::kZ, points, aspect);
        double reach = 0.0;
        for (const Eigen::Vector3d& p : points) {
          const Eigen::Vector3d ndc = project(renderer, aspect, p);
          QVERIFY(std::abs(ndc.x()) <= 1.0 && std::abs(ndc.y()) <= 1.0);
          reach = std::max({reach, std::abs(ndc.x()), std::abs(ndc.y())});
        }
        // Tight: the farthest point comes close to an edge of the view.
        QVERIFY2(reach > 0.75, qPrintable(QString::number(reach)));
      }
    }
  }

  void presetsLookFromTheNamedSide() {
    vtkNew<vtkRenderer> renderer;
    const Eigen::AlignedBox3d box = viz::defaultBounds(viz::UpAxis::kZ);
    const auto direction = [&] {
      double position[3], focal[3];
      renderer->GetActiveCamera()->GetPosition(position);
      renderer->GetActiveCamera()->GetFocalPoint(focal);
      return (Eigen::Vector3d(position) - Eigen::Vector3d(focal)).normalized();
    };
    viz::applyCameraPreset(renderer, viz::CameraPreset::kFront, viz::UpAxis::kZ, box, 1.5);
    QVERIFY(direction().isApprox(Eigen::Vector3d::UnitX(), 1e-9));
    viz::applyCameraPreset(renderer, viz::CameraPreset::kSide, viz::UpAxis::kZ, box, 1.5);
    QVERIFY(direction().isApprox(Eigen::Vector3d::UnitY(), 1e-9));
    viz::applyCameraPreset(renderer, viz::CameraPreset::kTop, viz::UpAxis::kY, box, 1.5);
    QVERIFY(direction().isApprox(Eigen::Vector3d::UnitY(), 1e-9));
    viz::applyCameraPreset(renderer, viz::CameraPreset::kFront, viz::UpAxis::kY, box, 1.5);
    QVERIFY(direction().isApprox(Eigen::Vector3d::UnitZ(), 1e-9));
  }

  void paletteColoursAreDistinctAndUnassignedIsGrey() {
    for (int i = 0; i < viz::paletteSize(); ++i) {
      for (int j = i + 1; j < viz::paletteSize(); ++j) {
        QVERIFY(!(viz::segmentColor(i) == viz::segmentColor(j)));
      }
      QVERIFY(!(viz::segmentColor(i) == viz::unassignedColor()));
    }
    QVERIFY(viz::segmentColor(-1) == viz::unassignedColor());
    QVERIFY(viz::segmentColor(viz::paletteSize()) == viz::segmentColor(0));
    unsigned char bytes[3];
    viz::toBytes(viz::Color{1.0, 0.0, 0.5}, bytes);
    QCOMPARE(int(bytes[0]), 255);
    QCOMPARE(int(bytes[1]), 0);
    QCOMPARE(int(bytes[2]), 128);
  }

  void labFrameGridFollowsTheUpAxis() {
    viz::LabFrameActor lab;
    QCOMPARE(lab.upAxis(), viz::UpAxis::kZ);
    lab.setUpAxis(viz::UpAxis::kY);
    QCOMPARE(lab.upAxis(), viz::UpAxis::kY);
    lab.setGrid(Eigen::Vector3d(1234, 0, -987), 5000, 100);
    QCOMPARE(lab.gridSpacing(), 100.0);
    QVERIFY(viz::leftVector(viz::UpAxis::kY).isApprox(Eigen::Vector3d::UnitX()));
    QVERIFY(viz::leftVector(viz::UpAxis::kZ).isApprox(Eigen::Vector3d::UnitY()));
  }
};

QTEST_GUILESS_MAIN(VizTest)
#include "test_studio_viz.moc"
