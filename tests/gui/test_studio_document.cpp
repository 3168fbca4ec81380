// The studio's Document, its trial loader and its marker list model, without windows.

#include <QAbstractItemModelTester>
#include <QFile>
#include <QFont>
#include <QSignalSpy>
#include <QtTest>
#include <memory>

#include "GuiTestSupport.h"
#include "StudioTestTrials.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/app/models/MarkerListModel.h"
#include "skelfit/app/models/MarkerWeightsModel.h"
#include "skelfit/solver/Partition.h"
#include "skelfit/app/view/MissingStrip.h"
#include "skelfit/app/document/TrialLoader.h"
#include "skelfit/core/Resources.h"

using skelfit::MarkerSet;
using skelfit::MarkerSetEntry;
using skelfit::MarkerTrial;
using skelfit::app::Document;
using skelfit::app::LoadedTrial;
using skelfit::app::MarkerListModel;
using skelfit::app::TrialLoader;

namespace {

std::shared_ptr<const MarkerTrial> smallTrial(int frames = 20) {
  auto trial = std::make_shared<MarkerTrial>(
      std::vector<std::string>{"LFHD", "RFHD", "LKNE", "EXTRA", "*3"}, frames, 50.0);
  for (int f = 0; f < frames; ++f) {
    for (int m = 0; m < trial->markerCount(); ++m) {
      if (m == 2 && f >= 5 && f < 8) continue;  // LKNE missing in frames 5-7
      trial->setPosition(f, m, Eigen::Vector3d(100.0 * m, f, 1000.0));
    }
  }
  return trial;
}

MarkerSet headAndKneeSet() {
  MarkerSet set;
  set.setName("test");
  for (const auto& [label, segment] :
       {std::pair{"LFHD", "Head"}, std::pair{"RFHD", "Head"}, std::pair{"LKNE", "LeftLeg"}}) {
    MarkerSetEntry entry;
    entry.label = label;
    entry.segment = segment;
    set.addEntry(entry);
  }
  return set;
}

}  // namespace

class DocumentTest : public QObject {
  Q_OBJECT

 private slots:
  void setTrialEmitsTrialChangedAndGoesToFrameZero() {
    Document document;
    QSignalSpy trialSpy(&document, &Document::trialChanged);
    QSignalSpy frameSpy(&document, &Document::currentFrameChanged);
    document.setTrial(smallTrial(), "/data/walk.c3d");
    QCOMPARE(trialSpy.count(), 1);
    QVERIFY(document.hasTrial());
    QCOMPARE(document.frameCount(), 20);
    QCOMPARE(document.displayName(), QString("walk.c3d"));

    document.setCurrentFrame(7);
    frameSpy.clear();
    document.setTrial(smallTrial(10), "/data/run.c3d");
    QCOMPARE(document.currentFrame(), 0);
    QCOMPARE(frameSpy.count(), 1);
    QCOMPARE(frameSpy.front().front().toInt(), 0);
  }

  void frameChangesEmitOncePerChangeAndClampToTheTrial() {
    Document document;
    document.setTrial(smallTrial());
    QSignalSpy spy(&document, &Document::currentFrameChanged);
    document.setCurrentFrame(5);
    document.setCurrentFrame(5);
    QCOMPARE(spy.count(), 1);
    QCOMPARE(spy.takeFirst().front().toInt(), 5);
    QCOMPARE(document.currentTime(), 0.1);

    document.setCurrentFrame(1000);
    QCOMPARE(document.currentFrame(), 19);
    document.setCurrentFrame(-3);
    QCOMPARE(document.currentFrame(), 0);
    QCOMPARE(spy.count(), 2);
  }

  void frameStaysZeroWithoutTrial() {
    Document document;
    QSignalSpy spy(&document, &Document::currentFrameChanged);
    document.setCurrentFrame(4);
    QCOMPARE(document.currentFrame(), 0);
    QCOMPARE(spy.count(), 0);
  }

  void selectionRejectsOutOfRangeMarkersAndClearsOnNewTrial() {
    Document document;
    document.setTrial(smallTrial());
    QSignalSpy spy(&document, &Document::selectedMarkerChanged);
    document.setSelectedMarker(2);
    QCOMPARE(document.selectedMarker(), 2);
    document.setSelectedMarker(99);
    QCOMPARE(document.selectedMarker(), -1);
    QCOMPARE(spy.count(), 2);
    document.setSelectedMarker(1);
    document.setTrial(smallTrial());
    QCOMPARE(document.selectedMarker(), -1);
  }

  void markersTakeTheTemplateIndexOfTheirSegment() {
    Document document;
    document.setTrial(smallTrial());
    QSignalSpy spy(&document, &Document::assignmentChanged);
    const skelfit::SkeletonTemplate skeleton = skelfit::loadTemplate("humanoid");
    document.setSkeletonTemplate(skeleton);
    document.setMarkerSet(headAndKneeSet());
    QCOMPARE(spy.count(), 2);
    QCOMPARE(document.segmentOfMarker(0), skeleton.find("Head"));
    QCOMPARE(document.segmentOfMarker(1), skeleton.find("Head"));
    QCOMPARE(document.segmentOfMarker(2), skeleton.find("LeftLeg"));
    QCOMPARE(document.segmentNameOfMarker(2), QString("LeftLeg"));
    QCOMPARE(document.segmentOfMarker(3), -1);  // label the set does not know
    QCOMPARE(document.segmentOfMarker(4), -1);  // unlabelled point
    QCOMPARE(document.segmentNameOfMarker(3), QString());
    QCOMPARE(document.assignedMarkerCount(), 3);
    QCOMPARE(document.segmentCount(), skeleton.articulationCount());
  }

  void withoutTemplateSegmentsAreNumberedInTheSetsOrder() {
    Document document;
    document.setTrial(smallTrial());
    document.setMarkerSet(headAndKneeSet());
    QCOMPARE(document.segmentOfMarker(0), 0);
    QCOMPARE(document.segmentOfMarker(2), 1);
    QCOMPARE(document.segmentCount(), 2);
    document.setMarkerSet(std::nullopt);
    QCOMPARE(document.segmentOfMarker(0), -1);
    QCOMPARE(document.assignedMarkerCount(), 0);
  }

  void modifiedFlagEmitsOnlyOnChangeAndClearsOnNewTrial() {
    Document document;
    document.setTrial(smallTrial());
    QSignalSpy spy(&document, &Document::modifiedChanged);
    document.setModified(true);
    document.setModified(true);
    QCOMPARE(spy.count(), 1);
    QVERIFY(document.isModified());
    document.setTrial(smallTrial());
    QVERIFY(!document.isModified());
    QCOMPARE(spy.count(), 2);
  }

  void aFitSetsResultsSkeletonAndModifiedAndANewTrialDropsThem() {
    Document document;
    document.setTrial(smallTrial());
    auto fit = std::make_shared<skelfit::app::FitSolution>();
    fit->results.stage = "local";
    fit->results.bones["Hips-Spine"].length = 123.0;
    auto motion = std::make_shared<skelfit::app::SkeletonMotion>();
    motion->parents = {-1};
    motion->joints.assign(static_cast<size_t>(document.frameCount()), {Eigen::Vector3d(1, 2, 3)});
    fit->motion = motion;
    QSignalSpy fitChanged(&document, &Document::fitSolutionChanged);
    QSignalSpy resultsChanged(&document, &Document::resultsChanged);
    QSignalSpy skeletonChanged(&document, &Document::skeletonChanged);
    document.setFitSolution(fit);
    QCOMPARE(fitChanged.count(), 1);
    QCOMPARE(resultsChanged.count(), 1);
    QCOMPARE(skeletonChanged.count(), 1);
    QVERIFY(document.isModified());
    QCOMPARE(document.results()->bones.at("Hips-Spine").length, 123.0);
    QCOMPARE(document.skeletonJoints(0).front(), Eigen::Vector3d(1, 2, 3));

    document.setTrial(smallTrial());
    QVERIFY(document.fitSolution() == nullptr);
    QVERIFY(!document.results().has_value());
    QVERIFY(document.skeletonMotion() == nullptr);
    QCOMPARE(fitChanged.count(), 2);
    QCOMPARE(resultsChanged.count(), 2);
  }

  void loaderReadsAC3dOffTheGuiThreadWithItsMarkerSet() {
    const QString directory = skelfit::test::guiScratchDirectory("document-load");
    const QString path = directory + "/sway.c3d";
    skelfit::test::StudioTrialOptions options;
    options.frames = 40;
    skelfit::test::writeStudioTrial(path.toStdString(), options);

    TrialLoader loader;
    QSignalSpy finished(&loader, &TrialLoader::finished);
    QSignalSpy busy(&loader, &TrialLoader::busyChanged);
    loader.load(path);
    QVERIFY(loader.isBusy());
    QVERIFY(finished.wait(30000));
    QVERIFY(!loader.isBusy());
    QCOMPARE(busy.count(), 2);
    const auto result = finished.front().front().value<LoadedTrial>();
    QVERIFY2(result.ok(), qPrintable(result.error));
    QCOMPARE(result.trial->frameCount(), 40);
    QCOMPARE(result.trial->markerCount(), 41);
    QVERIFY(!result.trial->isMissing(25, 3));
    QVERIFY(result.trial->isMissing(31, 3));
    QVERIFY(result.markerSet.has_value());
    QCOMPARE(QString::fromStdString(result.markerSet->name()), QString("cmu41"));
    QVERIFY(result.skeletonTemplate.has_value());
    QCOMPARE(QString::fromStdString(result.skeletonTemplate->name()), QString("humanoid"));
  }

  void loaderMatchesLabelsWithASubjectPrefix() {
    const QString directory = skelfit::test::guiScratchDirectory("document-prefix");
    const QString path = directory + "/actor.c3d";
    skelfit::test::StudioTrialOptions options;
    options.frames = 5;
    options.labelPrefix = "Actor:";
    skelfit::test::writeStudioTrial(path.toStdString(), options);
    const LoadedTrial result = skelfit::app::loadTrialFile(path);
    QVERIFY2(result.ok(), qPrintable(result.error));
    QVERIFY(result.markerSet.has_value());
    QCOMPARE(QString::fromStdString(result.markerSet->name()), QString("cmu41"));
  }

  void loaderReportsACorruptFileByName() {
    const QString directory = skelfit::test::guiScratchDirectory("document-corrupt");
    const QString path = directory + "/broken.c3d";
    QFile file(path);
    QVERIFY(file.open(QIODevice::WriteOnly));
    file.write(QByteArray(700, '\x07'));
    file.close();

    TrialLoader loader;
    QSignalSpy finished(&loader, &TrialLoader::finished);
    loader.load(path);
    QVERIFY(finished.wait(30000));
    const auto result = finished.front().front().value<LoadedTrial>();
    QVERIFY(!result.ok());
    QVERIFY(result.trial == nullptr);
    QVERIFY2(result.error.contains("broken.c3d"), qPrintable(result.error));
    QVERIFY(result.error.size() > path.size() + 2);  // the problem follows the file name
  }

  void loaderReportsAMissingFileByName() {
    const LoadedTrial result = skelfit::app::loadTrialFile("/nonexistent/dir/nothing.trc");
    QVERIFY(!result.ok());
    QVERIFY2(result.error.contains("nothing.trc"), qPrintable(result.error));
  }

  void loaderReportsOnlyTheLatestOfTwoLoads() {
    const QString directory = skelfit::test::guiScratchDirectory("document-supersede");
    skelfit::test::StudioTrialOptions first;
    first.frames = 30;
    skelfit::test::writeStudioTrial((directory + "/first.c3d").toStdString(), first);
    skelfit::test::StudioTrialOptions second;
    second.frames = 12;
    skelfit::test::writeStudioTrial((directory + "/second.c3d").toStdString(), second);

    TrialLoader loader;
    QSignalSpy finished(&loader, &TrialLoader::finished);
    loader.load(directory + "/first.c3d");
    loader.load(directory + "/second.c3d");
    loader.waitForFinished();
    QCOMPARE(finished.count(), 1);
    const auto result = finished.front().front().value<LoadedTrial>();
    QVERIFY(result.ok());
    QCOMPARE(result.trial->frameCount(), 12);
  }

  void markerListModelFollowsTheDocument() {
    Document document;
    MarkerListModel model;
    QAbstractItemModelTester tester(&model, QAbstractItemModelTester::FailureReportingMode::QtTest);
    model.setDocument(&document);
    QCOMPARE(model.rowCount(), 0);
    document.setTrial(smallTrial());
    QCOMPARE(model.rowCount(), 5);
    // Label, segment, seen, weight, noisy.
    QCOMPARE(model.columnCount(), 5);
    QCOMPARE(model.index(2, MarkerListModel::kLabelColumn).data().toString(), QString("LKNE"));
    QCOMPARE(model.index(2, 0).data(MarkerListModel::kMarkerIndexRole).toInt(), 2);
    QCOMPARE(model.index(2, 0).data(MarkerListModel::kSeenFractionRole).toDouble(), 17.0 / 20.0);
    QCOMPARE(model.index(2, MarkerListModel::kSeenColumn).data().toString(), QString("85.0%"));
    QCOMPARE(model.index(2, MarkerListModel::kSegmentColumn).data().toString(),
             QString("unassigned"));

    document.setMarkerSet(headAndKneeSet());
    QCOMPARE(model.index(2, MarkerListModel::kSegmentColumn).data().toString(), QString("LeftLeg"));

    document.setCurrentFrame(6);
    QCOMPARE(model.index(2, 0).data(MarkerListModel::kSeenNowRole).toBool(), false);
    QCOMPARE(model.index(1, 0).data(MarkerListModel::kSeenNowRole).toBool(), true);
    document.setTrial(nullptr);
    QCOMPARE(model.rowCount(), 0);
  }

  // Issue 16: the list showed markers unassigned that the fit put on a segment through their
  // rigid set; it now shows them as such, and editing the segment makes it the document's.
  void theListShowsTheMarkersTheLastFitAssignedThroughTheirRigidSets() {
    Document document;
    MarkerListModel model;
    model.setDocument(&document);
    document.setTrial(smallTrial());
    document.setSkeletonTemplate(skelfit::loadTemplate("humanoid"));
    document.setMarkerSet(headAndKneeSet());
    const int head = document.skeletonTemplate()->find("Head");
    auto fit = std::make_shared<skelfit::app::FitSolution>();
    fit->stages = skelfit::app::FitStages::kLocal;
    fit->local.adjustment.skeleton = *document.skeletonTemplate();
    fit->local.assignments.resize(5);
    fit->local.assignments[0] = {head, 1.0, false, "label"};
    fit->local.assignments[3] = {head, 1.0, false, "partition"};  // EXTRA, by its rigid set
    document.setFitSolution(fit);
    const QModelIndex extra = model.index(3, MarkerListModel::kSegmentColumn);
    QCOMPARE(extra.data().toString(), QStringLiteral("Head (rigid set)"));
    QVERIFY(extra.data(Qt::FontRole).value<QFont>().italic());
    QVERIFY(extra.data(Qt::ToolTipRole).toString().contains("through its rigid set"));
    QCOMPARE(model.index(4, MarkerListModel::kSegmentColumn).data().toString(),
             QStringLiteral("unassigned"));
    QCOMPARE(model.segmentByRigidSet(0), QString());  // by its label: the document's own
    {
      // A point the file lists as a model output says so, and why it is left out.
      Document outputs;
      MarkerListModel list;
      list.setDocument(&outputs);
      auto trial = std::make_shared<MarkerTrial>(*smallTrial());
      trial->setPointGroup(4, "ANGLES");
      outputs.setTrial(trial);
      outputs.setSkeletonTemplate(skelfit::loadTemplate("humanoid"));
      outputs.setMarkerSet(headAndKneeSet());
      const QModelIndex output = list.index(4, MarkerListModel::kSegmentColumn);
      QCOMPARE(output.data().toString(), QStringLiteral("model output (ANGLES)"));
      QVERIFY(output.data(Qt::ToolTipRole).toString().contains("in POINT:ANGLES"));
    }
    {
      // A point the marker set lists as its protocol's derived point says so too.
      Document derived;
      MarkerListModel list;
      list.setDocument(&derived);
      derived.setTrial(smallTrial());
      derived.setSkeletonTemplate(skelfit::loadTemplate("humanoid"));
      MarkerSet set = headAndKneeSet();
      set.addDerivedPoint("EXTRA");
      derived.setMarkerSet(set);
      QVERIFY(derived.isDerivedPoint(3));
      QVERIFY(!derived.isDerivedPoint(0));
      const QModelIndex point = list.index(3, MarkerListModel::kSegmentColumn);
      QCOMPARE(point.data().toString(), QStringLiteral("derived point"));
      QVERIFY(point.data(Qt::ToolTipRole).toString().contains("Marker set test lists EXTRA"));
      QCOMPARE(list.index(4, MarkerListModel::kSegmentColumn).data().toString(),
               QStringLiteral("unassigned"));
    }
    // Choosing its segment makes it the document's (what the next fit runs with).
    QVERIFY(model.setData(extra, QStringLiteral("Head")));
    QCOMPARE(extra.data().toString(), QStringLiteral("Head"));
    QVERIFY(!extra.data(Qt::FontRole).value<QFont>().italic());
    QCOMPARE(document.associations().size(), size_t{1});
    QCOMPARE(document.associations().front().label, std::string("EXTRA"));
    QCOMPARE(document.associations().front().segment, std::string("Head"));
  }

  // Issue 16: the lists showed markers unassigned that the fit then put on segments through
  // their rigid sets. Before any fit, the Markers and Weights lists show what the solver's rule
  // (assignMarkers) gives for the partition's sets and the manual associations as they are.
  void theListsShowWhatTheNextFitAssignsThroughTheRigidSets() {
    Document document;
    MarkerListModel list;
    list.setDocument(&document);
    skelfit::app::MarkerWeightsModel weights;
    weights.setDocument(&document);
    document.setTrial(smallTrial());
    document.setSkeletonTemplate(skelfit::loadTemplate("humanoid"));
    document.setMarkerSet(headAndKneeSet());
    const MarkerTrial& trial = *document.trial();
    const int extra = 3, star = 4;  // "EXTRA" and "*3": in no marker set
    auto segmentShown = [&](int marker) {
      const QString inList = list.index(marker, MarkerListModel::kSegmentColumn).data().toString();
      const QString inWeights =
          weights.index(marker, skelfit::app::MarkerWeightsModel::kSegmentColumn)
              .data()
              .toString();
      return inList == inWeights || (inList == "unassigned" && inWeights.isEmpty())
                 ? inList
                 : QStringLiteral("lists disagree: %1 / %2").arg(inList, inWeights);
    };
    // What the solver gives for the same sets and overrides.
    auto solverSegment = [&](int marker) {
      skelfit::PartitionResult sets;
      for (const skelfit::RigidSetRecord& record : document.partition().sets) {
        std::vector<int> members;
        for (const std::string& label : record.labels) {
          members.push_back(document.markerOfLabel(label));
        }
        std::sort(members.begin(), members.end());
        sets.sets.push_back(members);
      }
      const auto assignments = skelfit::assignMarkers(
          trial, *document.markerSet(), *document.skeletonTemplate(), sets,
          skelfit::app::effectiveLocalSettings({}, document.partition(), document.associations())
              .overrides);
      const skelfit::MarkerAssignment& a = assignments[static_cast<size_t>(marker)];
      if (a.segment < 0) return QStringLiteral("unassigned");
      const QString name =
          QString::fromStdString(document.skeletonTemplate()->articulation(a.segment).name);
      return a.source == "partition" ? name + " (rigid set)" : name;
    };
    QCOMPARE(segmentShown(extra), QStringLiteral("unassigned"));

    // EXTRA rides with the head's markers, "*3" with the knee's.
    skelfit::PartitionRecord partition;
    partition.sets = {{{"LFHD", "RFHD", "EXTRA"}, "Head"}, {{"LKNE", "*3"}, "LeftLeg"}};
    document.setPartition(partition);
    QCOMPARE(segmentShown(extra), QStringLiteral("Head (rigid set)"));
    QCOMPARE(segmentShown(star), QStringLiteral("LeftLeg (rigid set)"));
    for (int m = 0; m < trial.markerCount(); ++m) QCOMPARE(segmentShown(m), solverSegment(m));
    QVERIFY(list.index(extra, MarkerListModel::kSegmentColumn).data(Qt::FontRole).value<QFont>()
                .italic());
    QVERIFY(weights.index(extra, skelfit::app::MarkerWeightsModel::kSegmentColumn)
                .data(Qt::FontRole)
                .value<QFont>()
                .italic());
    // With the extra points left out of the fit (the local setting fitExtras), the lists show
    // them unassigned, as the solver leaves them.
    skelfit::app::SolverSettings settings = document.solverSettings();
    settings.local.fitExtras = false;
    document.setSolverSettings(settings);
    QCOMPARE(segmentShown(extra), QStringLiteral("unassigned"));
    QCOMPARE(segmentShown(star), QStringLiteral("unassigned"));
    QCOMPARE(segmentShown(0), solverSegment(0));
    settings.local.fitExtras = true;
    document.setSolverSettings(settings);
    QCOMPARE(segmentShown(extra), QStringLiteral("Head (rigid set)"));

    // In a head set and a knee set, EXTRA's sets disagree: the solver leaves it out, so do the
    // lists.
    partition.sets[1].labels.push_back("EXTRA");
    document.setPartition(partition);
    QCOMPARE(segmentShown(extra), QStringLiteral("unassigned"));
    QCOMPARE(solverSegment(extra), QStringLiteral("unassigned"));

    // A manual association decides, and an "unassigned" one leaves "*3" out of the fit.
    skelfit::MarkerAssociation byHand;
    byHand.label = "*3";
    document.setAssociations({byHand});
    QCOMPARE(segmentShown(star), QStringLiteral("unassigned"));
    QCOMPARE(solverSegment(star), QStringLiteral("unassigned"));
    byHand.segment = "Head";
    document.setAssociations({byHand});
    QCOMPARE(segmentShown(star), QStringLiteral("Head"));
    QCOMPARE(solverSegment(star), QStringLiteral("Head"));
  }

  void missingRunsAreTheGapsOfOneMarker() {
    const auto trial = smallTrial();
    const auto runs = skelfit::app::missingRuns(*trial, 2);
    QCOMPARE(runs.size(), size_t{1});
    QCOMPARE(runs.front().first, 5);
    QCOMPARE(runs.front().second, 7);
    QVERIFY(skelfit::app::missingRuns(*trial, 0).empty());
    QVERIFY(skelfit::app::missingRuns(*trial, 42).empty());

    MarkerTrial edges({"A"}, 6, 10.0);
    edges.setPosition(2, 0, Eigen::Vector3d::Zero());
    edges.setPosition(3, 0, Eigen::Vector3d::Zero());
    const auto edgeRuns = skelfit::app::missingRuns(edges, 0);
    QCOMPARE(edgeRuns.size(), size_t{2});
    QCOMPARE(edgeRuns[0], std::make_pair(0, 1));
    QCOMPARE(edgeRuns[1], std::make_pair(4, 5));
  }
};

QTEST_MAIN(DocumentTest)
#include "test_studio_document.moc"
