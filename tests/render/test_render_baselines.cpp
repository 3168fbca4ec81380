// What the viz layer draws, against reviewed pictures: each scene is drawn by VTK into an
// off-screen window of fixed size with a fixed camera and compared with its PNG baseline in
// tests/render/baselines. A pixel differs when no pixel of the baseline within one pixel of it
// is within kChannelTolerance on every channel (software rasterisers may round an edge a pixel
// either way); a scene fails when more than kDifferingShare of its pixels differ. A failure
// writes the picture it got and a difference image (differing pixels red) into the build's
// tests/render/output and names them. SKELFIT_UPDATE_RENDER_BASELINES=1 writes the pictures as
// the new baselines instead.

#include <gtest/gtest.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGReader.h>
#include <vtkPNGWriter.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkSmartPointer.h>
#include <vtkWindowToImageFilter.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "GymGenerator.h"
#include "skelfit/core/Resources.h"
#include "skelfit/envelope/Envelope.h"
#include "skelfit/viz/Camera.h"
#include "skelfit/viz/Color.h"
#include "skelfit/viz/LabFrame.h"
#include "skelfit/viz/MarkersActor.h"
#include "skelfit/viz/MeshActor.h"
#include "skelfit/viz/RotationFitActor.h"
#include "skelfit/viz/SkeletonActor.h"
#include "skelfit/viz/TrajectoryActor.h"

namespace skelfit {
namespace {

namespace fs = std::filesystem;

constexpr int kWidth = 480;
constexpr int kHeight = 360;
constexpr int kChannelTolerance = 16;      // of 255
constexpr double kDifferingShare = 0.002;  // of the pixels

/// An RGB picture, row 0 at the bottom (VTK's order).
struct Picture {
  int width = 0;
  int height = 0;
  std::vector<unsigned char> rgb;
  const unsigned char* at(int x, int y) const { return &rgb[3 * (y * width + x)]; }
};

Picture fromImage(vtkImageData* image) {
  Picture picture;
  int dimensions[3];
  image->GetDimensions(dimensions);
  picture.width = dimensions[0];
  picture.height = dimensions[1];
  const int components = image->GetNumberOfScalarComponents();
  picture.rgb.resize(3 * static_cast<size_t>(picture.width) * picture.height);
  const auto* data = static_cast<const unsigned char*>(image->GetScalarPointer());
  for (size_t p = 0; p < static_cast<size_t>(picture.width) * picture.height; ++p) {
    for (int c = 0; c < 3; ++c) picture.rgb[3 * p + c] = data[components * p + c];
  }
  return picture;
}

void writePng(const Picture& picture, const fs::path& file) {
  vtkNew<vtkImageData> image;
  image->SetDimensions(picture.width, picture.height, 1);
  image->AllocateScalars(VTK_UNSIGNED_CHAR, 3);
  std::copy(picture.rgb.begin(), picture.rgb.end(),
            static_cast<unsigned char*>(image->GetScalarPointer()));
  fs::create_directories(file.parent_path());
  vtkNew<vtkPNGWriter> writer;
  writer->SetFileName(file.string().c_str());
  writer->SetInputData(image);
  writer->Write();
}

Picture readPng(const fs::path& file) {
  vtkNew<vtkPNGReader> reader;
  reader->SetFileName(file.string().c_str());
  reader->Update();
  return fromImage(reader->GetOutput());
}

/// Draws what `scene` adds to a renderer with the studio's background.
Picture render(const std::function<void(vtkRenderer*)>& scene) {
  vtkNew<vtkRenderWindow> window;
  window->SetOffScreenRendering(1);
  window->SetMultiSamples(0);
  window->SetSize(kWidth, kHeight);
  vtkNew<vtkRenderer> renderer;
  renderer->GradientBackgroundOn();
  renderer->SetBackground(0.075, 0.082, 0.098);
  renderer->SetBackground2(0.19, 0.21, 0.25);
  window->AddRenderer(renderer);
  scene(renderer);
  window->Render();
  vtkNew<vtkWindowToImageFilter> grab;
  grab->SetInput(window);
  grab->SetInputBufferTypeToRGB();
  grab->ReadFrontBufferOff();
  grab->Update();
  return fromImage(grab->GetOutput());
}

struct Comparison {
  int differing = 0;
  Picture difference;  // the picture greyed, its differing pixels red
};

Comparison compare(const Picture& got, const Picture& baseline) {
  Comparison out;
  out.difference = got;
  for (int y = 0; y < got.height; ++y) {
    for (int x = 0; x < got.width; ++x) {
      const unsigned char* p = got.at(x, y);
      bool matched = false;
      for (int dy = -1; dy <= 1 && !matched; ++dy) {
        for (int dx = -1; dx <= 1 && !matched; ++dx) {
          const int bx = x + dx, by = y + dy;
          if (bx < 0 || by < 0 || bx >= baseline.width || by >= baseline.height) continue;
          const unsigned char* q = baseline.at(bx, by);
          matched = std::abs(p[0] - q[0]) <= kChannelTolerance &&
                    std::abs(p[1] - q[1]) <= kChannelTolerance &&
                    std::abs(p[2] - q[2]) <= kChannelTolerance;
        }
      }
      unsigned char* d = &out.difference.rgb[3 * (y * got.width + x)];
      if (matched) {
        const unsigned char grey = static_cast<unsigned char>((p[0] + p[1] + p[2]) / 9);
        d[0] = d[1] = d[2] = grey;
      } else {
        ++out.differing;
        d[0] = 255;
        d[1] = d[2] = 0;
      }
    }
  }
  return out;
}

bool updatingBaselines() {
  const char* update = std::getenv("SKELFIT_UPDATE_RENDER_BASELINES");
  return update != nullptr && std::string(update) == "1";
}

/// Holds the picture against baselines/<name>.png (see the top of the file).
::testing::AssertionResult matchesBaseline(const std::string& name, const Picture& got) {
  const fs::path baseline = fs::path(SKELFIT_RENDER_BASELINE_DIR) / (name + ".png");
  const fs::path output = fs::path(SKELFIT_RENDER_OUTPUT_DIR) / (name + ".png");
  const fs::path difference = fs::path(SKELFIT_RENDER_OUTPUT_DIR) / (name + "-difference.png");
  if (updatingBaselines()) {
    writePng(got, baseline);
    std::printf("render: wrote the baseline %s\n", baseline.string().c_str());
    return ::testing::AssertionSuccess();
  }
  if (!fs::exists(baseline)) {
    writePng(got, output);
    return ::testing::AssertionFailure()
           << "no baseline " << baseline << "; the picture drawn is " << output
           << " (SKELFIT_UPDATE_RENDER_BASELINES=1 writes it as the baseline)";
  }
  const Picture expected = readPng(baseline);
  if (expected.width != got.width || expected.height != got.height) {
    writePng(got, output);
    return ::testing::AssertionFailure()
           << baseline << " is " << expected.width << "x" << expected.height << ", the picture "
           << got.width << "x" << got.height << " (" << output << ")";
  }
  const Comparison comparison = compare(got, expected);
  const double share = static_cast<double>(comparison.differing) / (got.width * got.height);
  std::printf("render %s: %d of %d pixels differ from the baseline\n", name.c_str(),
              comparison.differing, got.width * got.height);
  if (share > kDifferingShare) {
    writePng(got, output);
    writePng(comparison.difference, difference);
    return ::testing::AssertionFailure()
           << comparison.differing << " pixels (" << 100.0 * share << " %) differ from "
           << baseline << "; the picture drawn is " << output << ", the differences " << difference;
  }
  return ::testing::AssertionSuccess();
}

bool haveDisplay() {
  const char* display = std::getenv("DISPLAY");
  return display != nullptr && *display != '\0';
}

#define SKIP_WITHOUT_DISPLAY()                                                          \
  if (!haveDisplay()) {                                                                 \
    GTEST_SKIP() << "VTK's OpenGL needs an X display here (ctest runs this under xvfb-run)"; \
  }

/// A short gym of the template actor: markers, their true joints and the template's tree.
const test::GymTrial& gym() {
  static const test::GymTrial trial = [] {
    test::GymOptions options;
    options.seed = 31;
    options.durationSeconds = 1.0;
    options.noiseMm = 0.0;
    return test::generateGym(options);
  }();
  return trial;
}

std::vector<int> parentsOf(const SkeletonTemplate& skeleton) {
  std::vector<int> parents;
  for (int i = 0; i < skeleton.articulationCount(); ++i) {
    parents.push_back(skeleton.articulation(i).parent);
  }
  return parents;
}

std::vector<viz::Color> segmentColours(const MarkerTrial& trial, const SkeletonTemplate& skeleton,
                                       const MarkerSet& markerSet) {
  std::vector<viz::Color> colours;
  for (int m = 0; m < trial.markerCount(); ++m) {
    const int entry = markerSet.find(trial.labels()[m]);
    const int segment = entry >= 0 ? skeleton.find(markerSet.entries()[entry].segment) : -1;
    colours.push_back(segment >= 0 ? viz::segmentColor(segment) : viz::unassignedColor());
  }
  return colours;
}

// The markers of gym frame 60 in their segments' colours, the skeleton's joints and bones in the
// same colours (or all in `uniform`), and the Z-up lab's floor grid and axes, seen in perspective.
Picture renderGymFrame(const std::optional<viz::Color>& uniform = std::nullopt) {
  const test::GymTrial& trial = gym();
  const int frame = 60;
  auto markers = std::make_shared<MarkerTrial>(trial.trial);
  viz::MarkersActor markersActor;
  viz::SkeletonActor skeletonActor;
  viz::LabFrameActor lab;
  return render([&](vtkRenderer* renderer) {
    markersActor.setTrial(markers);
    markersActor.setFrame(frame);
    markersActor.setMarkerColors(
        segmentColours(trial.trial, trial.truth.skeleton, trial.truth.markerSet));
    markersActor.setLabelsVisible(false);
    markersActor.addTo(renderer);
    skeletonActor.setSkeleton(trial.truth.joints[frame], parentsOf(trial.truth.skeleton));
    if (uniform) skeletonActor.setUniformColor(*uniform);
    skeletonActor.addTo(renderer);
    lab.setUpAxis(viz::UpAxis::kZ);
    lab.setGrid(Eigen::Vector3d::Zero(), 3000.0, 250.0);
    lab.addTo(renderer);
    viz::applyCameraPreset(renderer, viz::CameraPreset::kPerspective, viz::UpAxis::kZ,
                           trial.truth.joints[frame], double(kWidth) / kHeight);
  });
}

TEST(RenderBaselines, MarkersSkeletonAndLabFrameOfAGymFrame) {
  SKIP_WITHOUT_DISPLAY();
  EXPECT_TRUE(matchesBaseline("markers-skeleton-lab", renderGymFrame()));
}

// The envelope (muscles and skin) over the humanoid template at rest, seen from the front.
TEST(RenderBaselines, EnvelopeOfTheTemplateAtRest) {
  SKIP_WITHOUT_DISPLAY();
  const SkeletonTemplate humanoid = loadTemplate("humanoid");
  const envelope::Envelope envelope = envelope::buildEnvelope(humanoid);
  ASSERT_FALSE(envelope.vertices.empty());
  viz::MeshActor mesh;
  std::vector<Eigen::Vector3d> points;
  for (const Eigen::Vector3f& v : envelope.vertices) points.push_back(v.cast<double>());
  const Picture got = render([&](vtkRenderer* renderer) {
    mesh.setMesh(envelope.vertices, envelope.triangles);
    mesh.setOpacity(1.0);
    mesh.addTo(renderer);
    viz::applyCameraPreset(renderer, viz::CameraPreset::kFront, viz::UpAxis::kY, points,
                           double(kWidth) / kHeight);
  });
  EXPECT_TRUE(matchesBaseline("envelope-template-rest", got));
}

// A marker's path about a joint in the parent's frame (paper Fig. 6): the arc, the fitted sphere
// in wireframe, its centre and the joint, seen from the side; beside it a marker's trajectory
// over a stretch of the trial, broken where the marker is missing.
TEST(RenderBaselines, RotationFitAndATrajectoryWithAGap) {
  SKIP_WITHOUT_DISPLAY();
  std::vector<Eigen::Vector3d> arc;
  const Eigen::Vector3d centre(0.0, 0.0, 1000.0);
  for (int i = 0; i <= 60; ++i) {
    const double a = -1.0 + 2.0 * i / 60.0, b = 0.4 * std::sin(3.0 * a);
    arc.push_back(centre + 250.0 * Eigen::Vector3d(std::sin(a) * std::cos(b), std::sin(b),
                                                   -std::cos(a) * std::cos(b)));
  }
  viz::RotationFitActor fit;
  MarkerTrial path(std::vector<std::string>{"P"}, 100, 100.0);
  for (int f = 0; f < 100; ++f) {
    const double t = f / 100.0;
    path.setPosition(f, 0, Eigen::Vector3d(600.0 * t - 300.0, 400.0, 800.0 + 300.0 * t * t));
  }
  for (int f = 40; f < 55; ++f) path.setMissing(f, 0);
  auto trial = std::make_shared<MarkerTrial>(path);
  viz::TrajectoryActor trajectory;
  std::vector<Eigen::Vector3d> points = arc;
  points.push_back(centre);
  points.push_back(Eigen::Vector3d(-300.0, 400.0, 800.0));
  points.push_back(Eigen::Vector3d(300.0, 400.0, 1100.0));
  const Picture got = render([&](vtkRenderer* renderer) {
    fit.setPath(arc);
    fit.setSphere(centre, 250.0);
    fit.setJoint(centre + Eigen::Vector3d(4.0, -3.0, 2.0));
    fit.addTo(renderer);
    trajectory.setTrial(trial);
    trajectory.setMarker(0);
    trajectory.setFrameRange(0, 100);
    trajectory.addTo(renderer);
    viz::applyCameraPreset(renderer, viz::CameraPreset::kSide, viz::UpAxis::kZ, points,
                           double(kWidth) / kHeight);
  });
  EXPECT_TRUE(matchesBaseline("rotation-fit-trajectory", got));
}

// The comparison can fail: the gym frame's skeleton drawn in white instead of its segments'
// colours is not the baseline's picture.
TEST(RenderBaselines, ASkeletonInOtherColoursDiffersFromTheBaseline) {
  SKIP_WITHOUT_DISPLAY();
  if (updatingBaselines()) GTEST_SKIP() << "writing baselines";
  const Picture got = renderGymFrame(viz::Color{1.0, 1.0, 1.0});
  const fs::path baseline = fs::path(SKELFIT_RENDER_BASELINE_DIR) / "markers-skeleton-lab.png";
  ASSERT_TRUE(fs::exists(baseline)) << baseline;
  const Comparison comparison = compare(got, readPng(baseline));
  std::printf("white skeleton: %d pixels differ from the baseline\n", comparison.differing);
  EXPECT_GT(comparison.differing, kDifferingShare * kWidth * kHeight * 5);
}

}  // namespace
}  // namespace skelfit
