// The capture faults the studio's fit finds (solveFit, as `skelfit fit` finds them) on the
// timeline's strip of the selected marker: their stretches, their colours and the readout.

#include <QLabel>
#include <QtTest>
#include <memory>

#include "FaultInjection.h"
#include "StudioTestTrials.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/view/MissingStrip.h"
#include "skelfit/app/view/TimelineWidget.h"
#include "skelfit/core/Resources.h"

using skelfit::FaultKind;
using skelfit::MarkerTrial;
namespace app = skelfit::app;

class FaultsTest : public QObject {
  Q_OBJECT

 private slots:
  void initTestCase() {
    // The studio's short gym (8 s at 60 Hz) with LKNE and LTHI swapped for 2 s and 10 ghosts on
    // LFWT (and LUPA coming off, RFIN hidden in alternate seconds).
    const skelfit::test::GymTrial gym =
        skelfit::test::generateGym(skelfit::test::studioGymOptions());
    skelfit::test::FaultInjection injection;
    injection.swapSeconds = 2.0;
    injection.ghostFrames = 10;
    trial_ = std::make_shared<const MarkerTrial>(
        skelfit::test::injectFaults(gym.trial, injection, &injected_));
    app::FitRequest request;
    request.stages = app::FitStages::kLocal;
    auto solution = app::solveFit(*trial_, skelfit::loadTemplate("humanoid"),
                                  skelfit::loadMarkerSet("cmu41"), request, nullptr, {});
    QVERIFY(solution.has_value());
    solution_ = std::make_shared<const app::FitSolution>(std::move(*solution));
  }

  void theFitsWarningsNameTheFaults() {
    const std::vector<std::string> warnings = solution_->warnings();
    QVERIFY(warnings.size() >= 5);
    QCOMPARE(QString::fromStdString(warnings[0]).left(30),
             QString("marker LUPA: came off its segm"));
    int swaps = 0;
    for (const std::string& w : warnings) {
      swaps += w.find("label swapped with") != std::string::npos;
    }
    QCOMPARE(swaps, 2);
  }

  void stripShowsTheSelectedMarkersFaults() {
    app::Document document;
    document.setTrial(trial_);
    app::TimelineWidget timeline;
    timeline.setDocument(&document);
    timeline.resize(800, 60);
    timeline.show();
    QVERIFY(QTest::qWaitForWindowExposed(&timeline));
    app::MissingStrip* strip = timeline.missingStrip();
    const int ghostMarker = trial_->markerIndex("LFWT");
    const int swapMarker = trial_->markerIndex("LKNE");
    document.setSelectedMarker(ghostMarker);
    QVERIFY(strip->faultRuns().empty());  // no fit yet
    document.setFitSolution(solution_);
    // The ghosts: one single-frame run each, at the injected frames.
    QCOMPARE(strip->faultRuns().size(), injected_.ghostFrames.size());
    for (size_t i = 0; i < injected_.ghostFrames.size(); ++i) {
      QCOMPARE(strip->faultRuns()[i].first, injected_.ghostFrames[i]);
      QCOMPARE(strip->faultRuns()[i].last, injected_.ghostFrames[i]);
      QCOMPARE(strip->faultRuns()[i].kind, FaultKind::kGhost);
    }
    QVERIFY2(timeline.gapLabel()->text().contains(
                 QString("%1 frames faulted (ghost), left out of the fit")
                     .arg(injected_.ghostFrames.size())),
             qPrintable(timeline.gapLabel()->text()));
    // The swap: one run, its frames, its partner, painted violet over the strip's lower half
    // while the upper half shows the marker seen.
    document.setSelectedMarker(swapMarker);
    QCOMPARE(strip->faultRuns().size(), size_t{1});
    const app::FaultRun run = strip->faultRuns()[0];
    QCOMPARE(run.kind, FaultKind::kSwap);
    QCOMPARE(run.partner, QString("LTHI"));
    QCOMPARE(run.first, injected_.swap[0].first);
    QCOMPARE(run.last, injected_.swap[0].last);
    // Its samples given to the partner, not left out.
    QVERIFY2(timeline.gapLabel()->text().endsWith(
                 QString("; %1 frames swapped, samples given to LTHI").arg(run.last - run.first + 1)),
             qPrintable(timeline.gapLabel()->text()));
    QVERIFY(!timeline.gapLabel()->text().contains("left out"));
    const QImage image = strip->grab().toImage();
    const int x = strip->positionOf((run.first + run.last) / 2);
    const QRect area = strip->contentsRect();
    QCOMPARE(image.pixelColor(x, area.bottom() - 3), app::faultColor(FaultKind::kSwap));
    QCOMPARE(image.pixelColor(x, area.top() + 3), QColor(70, 120, 90));
    const int outside = strip->positionOf(run.first / 2);
    QCOMPARE(image.pixelColor(outside, area.bottom() - 3), QColor(70, 120, 90));
    // No fit, no faults.
    document.setFitSolution(nullptr);
    QVERIFY(strip->faultRuns().empty());
    QVERIFY(!timeline.gapLabel()->text().contains("faulted"));
  }

  void aReopenedProjectsFitShowsTheFaultsToo() {
    // A project reopened poses its trial with the saved skeleton (restoredFitSolution, as
    // `skelfit solve` does), which finds the capture faults again: the strip shows the ghosts.
    app::FitRequest request;
    request.stages = app::FitStages::kLocalAndGlobal;
    auto fit = app::solveFit(*trial_, skelfit::loadTemplate("humanoid"),
                             skelfit::loadMarkerSet("cmu41"), request, nullptr, {});
    QVERIFY(fit.has_value());
    auto restored = app::restoredFitSolution(*trial_, fit->results, {});
    QVERIFY(restored.has_value());
    QVERIFY(restored->restored);
    app::Document document;
    document.setTrial(trial_);
    app::TimelineWidget timeline;
    timeline.setDocument(&document);
    document.setSelectedMarker(trial_->markerIndex("LFWT"));
    document.setFitSolution(std::make_shared<const app::FitSolution>(std::move(*restored)));
    const app::MissingStrip* strip = timeline.missingStrip();
    QCOMPARE(strip->faultRuns().size(), injected_.ghostFrames.size());
    for (size_t i = 0; i < injected_.ghostFrames.size(); ++i) {
      QCOMPARE(strip->faultRuns()[i].first, injected_.ghostFrames[i]);
      QCOMPARE(strip->faultRuns()[i].kind, FaultKind::kGhost);
    }
    document.setSelectedMarker(trial_->markerIndex("LKNE"));
    QCOMPARE(strip->faultRuns().size(), size_t{1});
    QCOMPARE(strip->faultRuns()[0].kind, FaultKind::kSwap);
  }

 private:
  std::shared_ptr<const MarkerTrial> trial_;
  skelfit::test::InjectedFaults injected_;
  std::shared_ptr<const app::FitSolution> solution_;
};

QTEST_MAIN(FaultsTest)
#include "test_studio_faults.moc"
