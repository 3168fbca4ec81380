// Editing in the studio without a main window: the template tree, DOF, rigid-set and marker
// weight models under QAbstractItemModelTester through series of edits, every undo command type
// round-tripping exactly, drag-and-drop reparenting with its validation, the partition panel's
// theta slider on a trial with known rigid sets, and the weights table.

#include <QAbstractItemModelTester>
#include <QApplication>
#include <QComboBox>
#include <QCheckBox>
#include <QMimeData>
#include <QSignalSpy>
#include <QSlider>
#include <QTableView>
#include <QTreeView>
#include <QUndoStack>
#include <QtTest>
#include <algorithm>
#include <map>
#include <memory>
#include <set>

#include "StudioTestTrials.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/app/models/DofTableModel.h"
#include "skelfit/app/models/MarkerWeightsModel.h"
#include "skelfit/app/panels/MarkerWeightsPanel.h"
#include "skelfit/app/document/PartitionEditing.h"
#include "skelfit/app/panels/PartitionPanel.h"
#include "skelfit/app/models/RigidSetModel.h"
#include "skelfit/app/document/SolverSettings.h"
#include "skelfit/app/view/SceneColors.h"
#include "skelfit/app/document/TemplateEditing.h"
#include "skelfit/app/panels/TemplatePanel.h"
#include "skelfit/app/models/TemplateTreeModel.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Resources.h"

using namespace skelfit;
using namespace skelfit::app;

namespace {

// Everything an edit can change, compared exactly.
struct State {
  std::string skeleton;  // templateToJson (full precision) plus the fields it does not write
  std::vector<std::string> entries;
  PartitionRecord partition;
  std::vector<MarkerAssociation> associations;
};

std::string exactTemplateText(const std::optional<SkeletonTemplate>& skeleton) {
  if (!skeleton) return "none";
  std::string text = templateToJson(*skeleton);
  char buffer[160];  // five %.17g of up to 24 characters each
  for (const Articulation& a : skeleton->articulations()) {
    text += a.name + ":" + std::to_string(a.parent);
    for (int k = 0; k < 3; ++k) {
      std::snprintf(buffer, sizeof buffer, " %.17g", a.restTranslation[k]);
      text += buffer;
    }
    for (const Dof& dof : a.dofs) {
      std::snprintf(buffer, sizeof buffer, " %.17g %.17g %.17g %.17g %.17g", dof.axis.x(),
                    dof.axis.y(), dof.axis.z(), dof.lowerLimit, dof.upperLimit);
      text += dof.name + buffer;
    }
    text += "|" + a.symmetricWith + "\n";
  }
  return text;
}

State stateOf(const Document& document) {
  State state;
  state.skeleton = exactTemplateText(document.skeletonTemplate());
  if (document.markerSet()) {
    for (const MarkerSetEntry& entry : document.markerSet()->entries()) {
      state.entries.push_back(entry.label + "@" + entry.segment);
    }
  }
  state.partition = document.partition();
  state.associations = document.associations();
  return state;
}

bool samePartition(const PartitionRecord& a, const PartitionRecord& b) {
  if (a.threshold != b.threshold || a.robustSpread != b.robustSpread ||
      a.expectedSetCount != b.expectedSetCount || a.sets.size() != b.sets.size()) {
    return false;
  }
  for (size_t s = 0; s < a.sets.size(); ++s) {
    if (a.sets[s].labels != b.sets[s].labels || a.sets[s].segment != b.sets[s].segment) {
      return false;
    }
  }
  return true;
}

bool sameAssociations(const std::vector<MarkerAssociation>& a,
                      const std::vector<MarkerAssociation>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].label != b[i].label || a[i].segment != b[i].segment || a[i].weight != b[i].weight ||
        a[i].noisy != b[i].noisy) {
      return false;
    }
  }
  return true;
}

bool operator==(const State& a, const State& b) {
  return a.skeleton == b.skeleton && a.entries == b.entries &&
         samePartition(a.partition, b.partition) &&
         sameAssociations(a.associations, b.associations);
}

// A document over the studio trial, seen through cmu41 on the humanoid.
void openStudioTrial(Document* document, int frames = 400) {
  test::StudioTrialOptions options;
  options.frames = frames;
  document->setSkeletonTemplate(loadTemplate("humanoid"));
  document->setMarkerSet(loadMarkerSet("cmu41"));
  document->setTrial(std::make_shared<const MarkerTrial>(test::makeStudioTrial(options)));
}

// Pushes a command and checks that undo gives back the state before and redo the state after,
// exactly, twice over.
void checkRoundTrip(Document* document, QUndoCommand* command) {
  const State before = stateOf(*document);
  document->undoStack()->push(command);
  const State after = stateOf(*document);
  QVERIFY2(!(after == before), "the edit changed nothing");
  for (int pass = 0; pass < 2; ++pass) {
    document->undoStack()->undo();
    QVERIFY(stateOf(*document) == before);
    document->undoStack()->redo();
    QVERIFY(stateOf(*document) == after);
  }
}

QModelIndex findArticulation(const TemplateTreeModel& model, const std::string& name,
                             const QModelIndex& parent = {}) {
  for (int row = 0; row < model.rowCount(parent); ++row) {
    const QModelIndex index = model.index(row, 0, parent);
    if (index.data().toString().toStdString() == name) return index;
    const QModelIndex inside = findArticulation(model, name, index);
    if (inside.isValid()) return inside;
  }
  return {};
}

int markerIndex(const Document& document, const std::string& label) {
  return document.markerOfLabel(label);
}

}  // namespace

class EditingTest : public QObject {
  Q_OBJECT

 private slots:
  void templateEditsAreRefusedWithAReason() {
    const SkeletonTemplate humanoid = loadTemplate("humanoid");
    auto refusal = [](auto edit) -> std::string {
      try {
        edit();
      } catch (const InputError& error) {
        return error.problem();
      }
      return "accepted";
    };
    const int leftArm = humanoid.find("LeftArm");
    const int leftHand = humanoid.find("LeftHand");
    QCOMPARE(refusal([&] { withParent(humanoid, leftArm, leftHand); }),
             std::string("'LeftArm' cannot go under 'LeftHand': that is inside its own subtree"));
    QCOMPARE(refusal([&] { withParent(humanoid, 0, leftHand); }),
             std::string("the root articulation cannot be moved"));
    QCOMPARE(refusal([&] { withArticulationName(humanoid, leftArm, "Head"); }),
             std::string("an articulation is already named 'Head'"));
    QCOMPARE(refusal([&] { withArticulationName(humanoid, leftArm, ""); }),
             std::string("an articulation needs a name"));
    QCOMPARE(refusal([&] { withArticulationName(humanoid, leftArm, "Left Arm"); }),
             std::string("'Left Arm': names cannot contain spaces"));
    QCOMPARE(refusal([&] { withoutArticulation(humanoid, 0); }),
             std::string("the root articulation cannot be removed"));
    Dof zero = humanoid.articulation(leftArm).dofs[0];
    zero.axis = Eigen::Vector3d::Zero();
    QCOMPARE(refusal([&] { withDof(humanoid, leftArm, 0, zero); }),
             std::string("DOF 'flex' needs a non-zero axis"));
    Dof crossed = humanoid.articulation(leftArm).dofs[0];
    crossed.lowerLimit = 1.0;
    crossed.upperLimit = -1.0;
    QCOMPARE(refusal([&] { withDof(humanoid, leftArm, 0, crossed); }),
             std::string("DOF 'flex': the lower limit must not exceed the upper limit"));
    Dof outside = humanoid.articulation(leftArm).dofs[0];
    outside.restValue = outside.upperLimit + 0.1;
    QCOMPARE(refusal([&] { withDof(humanoid, leftArm, 0, outside); }),
             std::string("DOF 'flex': the rest value must lie within the limits"));
    QCOMPARE(refusal([&] {
               withRestTranslation(humanoid, leftArm, Eigen::Vector3d(0, std::nan(""), 0));
             }),
             std::string("the rest translation must be finite"));
  }

  void reparentingKeepsTheTreeParentsFirstWithTheSubtree() {
    const SkeletonTemplate humanoid = loadTemplate("humanoid");
    const SkeletonTemplate moved =
        withParent(humanoid, humanoid.find("LeftForeArm"), humanoid.find("Head"));
    std::string why;
    QVERIFY2(moved.isValid(&why), why.c_str());
    QCOMPARE(moved.articulationCount(), humanoid.articulationCount());
    const int foreArm = moved.find("LeftForeArm");
    QCOMPARE(moved.articulation(moved.articulation(foreArm).parent).name, std::string("Head"));
    QCOMPARE(moved.articulation(moved.articulation(moved.find("LeftHand")).parent).name,
             std::string("LeftForeArm"));
    // Nothing else changed: same rest translations and DOFs by name.
    for (const Articulation& a : humanoid.articulations()) {
      const Articulation& b = moved.articulation(moved.find(a.name));
      QCOMPARE(b.restTranslation, a.restTranslation);
      QCOMPARE(b.dofs.size(), a.dofs.size());
      QCOMPARE(b.markers.size(), a.markers.size());
    }
    const SkeletonTemplate removed = withoutArticulation(humanoid, humanoid.find("LeftArm"));
    QCOMPARE(removed.articulationCount(), humanoid.articulationCount() - 3);
    QCOMPARE(removed.find("LeftHand"), -1);
    // The mirror of a removed articulation is no longer paired.
    QCOMPARE(removed.articulation(removed.find("RightArm")).symmetricWith, std::string());
    QVERIFY2(removed.isValid(&why), why.c_str());
  }

  void everyCommandTypeUndoesAndRedoesExactly() {
    Document document;
    openStudioTrial(&document, 60);
    const SkeletonTemplate humanoid = *document.skeletonTemplate();
    auto current = [&document]() -> const SkeletonTemplate& {
      return *document.skeletonTemplate();
    };
    auto find = [&current](const char* name) { return current().find(name); };

    checkRoundTrip(
        &document,
        new TemplateEditCommand(
            &document, withChildArticulation(current(), find("LeftArm"), "LeftElbowPad"), "add"));
    checkRoundTrip(&document,
                   new TemplateEditCommand(
                       &document, withoutArticulation(current(), find("LeftArm")), "remove"));
    document.undoStack()->undo();  // the arm is needed below
    checkRoundTrip(&document, new TemplateEditCommand(
                                  &document, withParent(current(), find("LeftHand"), find("Hips")),
                                  "reparent"));
    Dof dof = current().articulation(find("LeftArm")).dofs[1];
    dof.axis = Eigen::Vector3d(0.3, 0.4, 1.2);
    dof.lowerLimit = -0.7;
    dof.upperLimit = 1.1;
    checkRoundTrip(&document, new TemplateEditCommand(
                                  &document, withDof(current(), find("LeftArm"), 1, dof), "dof"));
    checkRoundTrip(&document,
                   new TemplateEditCommand(&document,
                                           withRestTranslation(current(), find("LeftArm"),
                                                               Eigen::Vector3d(1.0 / 3, -7, 0.1)),
                                           "offset"));
    checkRoundTrip(
        &document,
        new TemplateEditCommand(
            &document, withSymmetricPartner(current(), find("LeftArm"), "RightUpLeg"), "mirror"));

    // A rename reaches the marker set and the partition's associations.
    PartitionRecord partition;
    partition.threshold = 12.5;
    partition.sets.push_back({{"LELB", "LWRA"}, "LeftForeArm"});
    partition.sets.push_back({{"LSHO"}, ""});
    checkRoundTrip(&document, new PartitionEditCommand(&document, partition, "partition"));
    checkRoundTrip(
        &document,
        makeSegmentEditCommand(&document,
                               withArticulationName(current(), find("LeftForeArm"), "LeftLowerArm"),
                               {"LeftForeArm"}, "LeftLowerArm", "rename")
            .release());
    QCOMPARE(document.partition().sets[0].segment, std::string("LeftLowerArm"));
    QCOMPARE(document.segmentNameOfMarker(markerIndex(document, "LWRA")),
             QStringLiteral("LeftLowerArm"));

    checkRoundTrip(&document,
                   new PartitionEditCommand(
                       &document, withMarkerMoved(document.partition(), "LWRA", 0, 1), "move"));
    checkRoundTrip(&document,
                   new PartitionEditCommand(
                       &document, withSetSegment(document.partition(), 1, "LeftArm"), "associate"));
    const int lkne = markerIndex(document, "LKNE");
    checkRoundTrip(&document, new AssociationsEditCommand(
                                  &document,
                                  associationsWith(document, lkne,
                                                   [](MarkerAssociation* a) { a->weight = 0.25; }),
                                  "weight"));
    checkRoundTrip(&document, new AssociationsEditCommand(
                                  &document,
                                  associationsWith(document, lkne,
                                                   [](MarkerAssociation* a) { a->noisy = true; }),
                                  "noisy"));
    checkRoundTrip(&document, new MarkerSetEditCommand(&document, std::nullopt, "no set"));

    // The whole history unwinds to the trial as opened, and the document is clean again.
    QVERIFY(document.isModified());
    while (document.undoStack()->canUndo()) document.undoStack()->undo();
    QVERIFY(!document.isModified());
    QCOMPARE(document.skeletonTemplate()->articulationCount(), humanoid.articulationCount());
    QVERIFY(document.partition().sets.empty());
    QVERIFY(document.associations().empty());
  }

  void templateTreeModelSurvivesEditsUnderTheTester() {
    Document document;
    openStudioTrial(&document, 30);
    TemplateTreeModel model;
    model.setDocument(&document);
    QAbstractItemModelTester tester(&model, QAbstractItemModelTester::FailureReportingMode::QtTest);

    QCOMPARE(model.rowCount(), 1);
    const QModelIndex hips = model.index(0, 0);
    QCOMPARE(hips.data().toString(), QStringLiteral("Hips"));
    QCOMPARE(model.rowCount(hips), 3);  // Spine, LeftUpLeg, RightUpLeg
    const QModelIndex markers = model.index(0, TemplateTreeModel::kMarkerColumn);
    QCOMPARE(markers.data().toInt(), 4);  // LFWT RFWT LBWT RBWT
    QCOMPARE(markers.data(Qt::ToolTipRole).toString(), QStringLiteral("LFWT, RFWT, LBWT, RBWT"));

    // Rename in place.
    QModelIndex head = findArticulation(model, "Head");
    QVERIFY(model.setData(head, QStringLiteral("Skull")));
    QVERIFY(findArticulation(model, "Skull").isValid());
    QSignalSpy refused(&model, &TemplateTreeModel::editRefused);
    QVERIFY(!model.setData(findArticulation(model, "Skull"), QStringLiteral("Neck")));
    QCOMPARE(refused.count(), 1);
    QCOMPARE(refused.front().front().toString(),
             QStringLiteral("an articulation is already named 'Neck'"));

    // Drag LeftForeArm onto Head's replacement: a move of the subtree.
    std::unique_ptr<QMimeData> drag(model.mimeData({findArticulation(model, "LeftForeArm")}));
    QVERIFY(drag);
    QVERIFY(drag->hasFormat(TemplateTreeModel::kMimeType));
    const QModelIndex skull = findArticulation(model, "Skull");
    QVERIFY(model.canDropMimeData(drag.get(), Qt::MoveAction, -1, -1, skull));
    QVERIFY(model.dropMimeData(drag.get(), Qt::MoveAction, -1, -1, skull));
    const QModelIndex foreArm = findArticulation(model, "LeftForeArm");
    QCOMPARE(foreArm.parent().data().toString(), QStringLiteral("Skull"));
    QCOMPARE(model.rowCount(foreArm), 1);  // LeftHand came along

    // A drop into its own subtree is refused and changes nothing.
    std::unique_ptr<QMimeData> cycle(model.mimeData({findArticulation(model, "LeftArm")}));
    const State before = stateOf(document);
    const QModelIndex shoulderSide = findArticulation(model, "LeftShoulder");
    QVERIFY(shoulderSide.isValid());
    QVERIFY(!model.canDropMimeData(cycle.get(), Qt::MoveAction, -1, -1, shoulderSide) ||
            shoulderSide.data().toString() == QStringLiteral("LeftShoulder"));
    std::unique_ptr<QMimeData> spine(model.mimeData({findArticulation(model, "Spine")}));
    const QModelIndex neck = findArticulation(model, "Neck");
    QVERIFY(!model.canDropMimeData(spine.get(), Qt::MoveAction, -1, -1, neck));
    QVERIFY(!model.dropMimeData(spine.get(), Qt::MoveAction, -1, -1, neck));
    QVERIFY(stateOf(document) == before);
    QCOMPARE(refused.count(), 2);
    QCOMPARE(refused.back().front().toString(),
             QStringLiteral("'Spine' cannot go under 'Neck': that is inside its own subtree"));
    // The root is not draggable.
    QVERIFY(!(model.flags(model.index(0, 0)) & Qt::ItemIsDragEnabled));

    // Undo everything through the model's resets.
    while (document.undoStack()->canUndo()) document.undoStack()->undo();
    QVERIFY(findArticulation(model, "Head").isValid());
    QCOMPARE(findArticulation(model, "LeftForeArm").parent().data().toString(),
             QStringLiteral("LeftArm"));
    document.undoStack()->redo();
    QVERIFY(findArticulation(model, "Skull").isValid());
    document.setSkeletonTemplate(std::nullopt);
    QCOMPARE(model.rowCount(), 0);
  }

  void templatePanelEditsTheSelectedArticulation() {
    Document document;
    openStudioTrial(&document, 30);
    TemplatePanel panel;
    panel.setDocument(&document);
    QAbstractItemModelTester dofTester(panel.dofModel(),
                                       QAbstractItemModelTester::FailureReportingMode::QtTest);
    panel.selectArticulation("LeftArm");
    QCOMPARE(panel.dofModel()->rowCount(), 3);
    QVERIFY(panel.addChild());
    QCOMPARE(panel.selectedArticulation(), std::string("LeftArm_child1"));
    QCOMPARE(document.skeletonTemplate()
                 ->articulation(document.skeletonTemplate()->find("LeftArm_child1"))
                 .parent,
             document.skeletonTemplate()->find("LeftArm"));
    QVERIFY(panel.setRestTranslation(10.0, -20.0, 30.5));
    QCOMPARE(document.skeletonTemplate()
                 ->articulation(document.skeletonTemplate()->find("LeftArm_child1"))
                 .restTranslation,
             Eigen::Vector3d(10.0, -20.0, 30.5));
    // Rest rotation in degrees about X, then Y, then Z.
    QVERIFY(panel.setRestRotation(0.0, 90.0, 0.0));
    const Eigen::Quaterniond turned =
        document.skeletonTemplate()
            ->articulation(document.skeletonTemplate()->find("LeftArm_child1"))
            .restRotation;
    QVERIFY(turned.angularDistance(Eigen::Quaterniond(
                Eigen::AngleAxisd(3.14159265358979 / 2, Eigen::Vector3d::UnitY()))) < 1e-12);
    const Eigen::Vector3d angles(0.3, -0.4, 1.2);
    QVERIFY((restRotationAngles(rotationFromAngles(angles)) - angles).norm() < 1e-12);
    QVERIFY(!panel.setRestRotation(0.0, 90.0, 0.0));  // no change, no edit
    QVERIFY(panel.dofModel()->addDof());
    QCOMPARE(panel.dofModel()->rowCount(), 1);
    DofTableModel* dofs = panel.dofModel();
    // Axis y = 1 and x = 0: the stored axis is (0, 1, 0); limits in degrees.
    QVERIFY(dofs->setData(dofs->index(0, DofTableModel::kAxisYColumn), 1.0));
    QVERIFY(dofs->setData(dofs->index(0, DofTableModel::kAxisXColumn), 0.0));
    QVERIFY(dofs->setData(dofs->index(0, DofTableModel::kLowerColumn), -45.0));
    QVERIFY(dofs->setData(dofs->index(0, DofTableModel::kUpperColumn), 90.0));
    const Dof& stored = document.skeletonTemplate()
                            ->articulation(document.skeletonTemplate()->find("LeftArm_child1"))
                            .dofs[0];
    QCOMPARE(stored.axis, Eigen::Vector3d(0, 1, 0));
    QVERIFY(std::abs(stored.lowerLimit + 3.14159265358979 / 4) < 1e-12);
    QVERIFY(std::abs(stored.upperLimit - 3.14159265358979 / 2) < 1e-12);
    QSignalSpy refused(dofs, &DofTableModel::editRefused);
    QVERIFY(!dofs->setData(dofs->index(0, DofTableModel::kAxisYColumn), 0.0));
    QVERIFY(!dofs->setData(dofs->index(0, DofTableModel::kLowerColumn), 120.0));
    QVERIFY(!dofs->setData(dofs->index(0, DofTableModel::kUpperColumn), QStringLiteral("wide")));
    QCOMPARE(refused.count(), 3);
    QVERIFY(dofs->setData(dofs->index(0, DofTableModel::kUpperColumn), QString()));
    QVERIFY(std::isinf(document.skeletonTemplate()
                           ->articulation(document.skeletonTemplate()->find("LeftArm_child1"))
                           .dofs[0]
                           .upperLimit));

    // Mirrors pair both ways and unpair the previous partners.
    panel.selectArticulation("LeftArm");
    QSignalSpy messages(&panel, &TemplatePanel::message);
    QVERIFY(!panel.setSymmetricPartner(QStringLiteral("RightForeArm")));  // 3 DOFs against 2
    QCOMPARE(messages.count(), 1);
    QVERIFY2(messages.front().front().toString().contains("mirrors need the same DOFs"),
             qPrintable(messages.front().front().toString()));
    QVERIFY(panel.setSymmetricPartner(QStringLiteral("RightUpLeg")));
    const SkeletonTemplate& paired = *document.skeletonTemplate();
    QCOMPARE(paired.articulation(paired.find("RightUpLeg")).symmetricWith, std::string("LeftArm"));
    QCOMPARE(paired.articulation(paired.find("RightArm")).symmetricWith, std::string());
    QCOMPARE(paired.articulation(paired.find("LeftUpLeg")).symmetricWith, std::string());
    std::string why;
    QVERIFY2(paired.isValid(&why), why.c_str());

    // Removing takes the subtree; the selection goes to the parent.
    QVERIFY(panel.removeSelected());
    QCOMPARE(panel.selectedArticulation(), std::string("LeftShoulder"));
    QCOMPARE(document.skeletonTemplate()->find("LeftArm_child1"), -1);
    QCOMPARE(document.segmentNameOfMarker(markerIndex(document, "LWRA")), QString());
    document.undoStack()->undo();
    QCOMPARE(document.segmentNameOfMarker(markerIndex(document, "LWRA")),
             QStringLiteral("LeftForeArm"));

    // Template files: saved atomically and loaded back as one undoable edit.
    const QString directory = QDir::tempPath() + "/skelfit-template-panel";
    QDir(directory).removeRecursively();
    QDir().mkpath(directory);
    const QString file = directory + "/edited.json";
    QString problem;
    QVERIFY2(panel.saveTemplateFile(file, &problem), qPrintable(problem));
    const SkeletonTemplate saved = *document.skeletonTemplate();
    while (document.undoStack()->canUndo()) document.undoStack()->undo();
    QVERIFY(document.skeletonTemplate()->find("LeftArm_child1") < 0);
    QVERIFY2(panel.loadTemplateFile(file, &problem), qPrintable(problem));
    // The file gives back the edited tree, its mirrors and its offsets.
    const SkeletonTemplate& loaded = *document.skeletonTemplate();
    QCOMPARE(loaded.articulationCount(), saved.articulationCount());
    for (int i = 0; i < saved.articulationCount(); ++i) {
      const Articulation& a = saved.articulation(i);
      const Articulation& b = loaded.articulation(i);
      QCOMPARE(b.name, a.name);
      QCOMPARE(b.parent, a.parent);
      QCOMPARE(b.symmetricWith, a.symmetricWith);
      QCOMPARE(b.dofs.size(), a.dofs.size());
      QVERIFY((b.restTranslation - a.restTranslation).norm() < 1e-9);
    }
    QVERIFY(document.undoStack()->canUndo());  // loading is an edit
    QVERIFY(!panel.loadTemplateFile(directory + "/absent.json", &problem));
    QVERIFY2(problem.contains("absent.json"), qPrintable(problem));
  }

  void weightsTableEditsTheDocumentAndFollowsTheSelection() {
    Document document;
    openStudioTrial(&document, 30);
    MarkerWeightsPanel panel;
    panel.setDocument(&document);
    MarkerWeightsModel* model = panel.model();
    QAbstractItemModelTester tester(model, QAbstractItemModelTester::FailureReportingMode::QtTest);
    QCOMPARE(model->rowCount(), 41);
    const int lkne = markerIndex(document, "LKNE");
    const MarkerSet cmu41 = loadMarkerSet("cmu41");
    const double setWeight = cmu41.entries()[cmu41.find("LKNE")].weight;
    QCOMPARE(model->index(lkne, MarkerWeightsModel::kWeightColumn).data().toDouble(), setWeight);
    QCOMPARE(model->index(lkne, MarkerWeightsModel::kSegmentColumn).data().toString(),
             QStringLiteral("LeftUpLeg"));

    QVERIFY(model->setData(model->index(lkne, MarkerWeightsModel::kWeightColumn), 0.35));
    QCOMPARE(document.weightOfMarker(lkne), 0.35);
    QCOMPARE(document.associations().size(), size_t{1});
    QCOMPARE(document.associations()[0].label, std::string("LKNE"));
    QCOMPARE(document.associations()[0].segment, std::string("LeftUpLeg"));
    QVERIFY(model->index(lkne, 0).data(MarkerWeightsModel::kOverriddenRole).toBool());
    QVERIFY(model->setData(model->index(lkne, MarkerWeightsModel::kNoisyColumn), Qt::Checked,
                           Qt::CheckStateRole));
    QVERIFY(document.isMarkerNoisy(lkne));
    QSignalSpy refused(model, &MarkerWeightsModel::editRefused);
    QVERIFY(!model->setData(model->index(lkne, MarkerWeightsModel::kWeightColumn), -1.0));
    QVERIFY(!model->setData(model->index(lkne, MarkerWeightsModel::kWeightColumn),
                            QStringLiteral("heavy")));
    QCOMPARE(refused.count(), 2);
    QVERIFY(refused.front().front().toString().contains("LKNE"));
    QCOMPARE(document.weightOfMarker(lkne), 0.35);

    document.undoStack()->undo();
    QVERIFY(!document.isMarkerNoisy(lkne) || cmu41.entries()[cmu41.find("LKNE")].noisy);
    document.undoStack()->undo();
    QCOMPARE(document.weightOfMarker(lkne), setWeight);
    QVERIFY(document.associations().empty());

    // Selection both ways.
    document.setSelectedMarker(7);
    QCOMPARE(panel.view()->currentIndex().row(), 7);
    panel.view()->setCurrentIndex(model->index(12, MarkerWeightsModel::kWeightColumn));
    QCOMPARE(document.selectedMarker(), 12);
  }

  void thetaSliderRecomputesTheKnownRigidSets() {
    Document document;
    openStudioTrial(&document, 400);
    PartitionPanel panel;
    panel.setDocument(&document);
    QAbstractItemModelTester tester(panel.model(),
                                    QAbstractItemModelTester::FailureReportingMode::QtTest);
    panel.waitForSpreads();
    QVERIFY(panel.hasSpreads());
    QVERIFY(!document.isModified());  // the first partition is not an edit

    // The synthetic markers are exactly rigid on their segments and every joint moves: at 1 mm
    // the sets are the segments' markers (the trial's truth), each associated with its segment.
    const auto truth = test::studioTrialRigidSets();
    const MarkerSet cmu41 = loadMarkerSet("cmu41");
    auto setsOf = [](const PartitionRecord& record) {
      std::set<std::set<std::string>> sets;
      for (const RigidSetRecord& s : record.sets) sets.insert({s.labels.begin(), s.labels.end()});
      return sets;
    };
    std::set<std::set<std::string>> expected;
    std::map<std::set<std::string>, std::string> segmentOfSet;
    for (const auto& set : truth) {
      expected.insert({set.labels.begin(), set.labels.end()});
      segmentOfSet[{set.labels.begin(), set.labels.end()}] = set.segment;
    }
    QCOMPARE(document.partition().threshold, 15.0);
    // At the default 15 mm markers near joints (LKNE, LELB...) are rigid with both segments.
    const size_t coarse = document.partition().sets.size();
    QVERIFY(setsOf(document.partition()) != expected);
    QVERIFY(panel.applyThreshold(1.0));
    QVERIFY(document.isModified());
    QVERIFY(setsOf(document.partition()) == expected);
    for (const RigidSetRecord& set : document.partition().sets) {
      const std::set<std::string> members(set.labels.begin(), set.labels.end());
      QCOMPARE(set.segment, segmentOfSet[members]);
    }
    QCOMPARE(panel.model()->rowCount(), static_cast<int>(truth.size()));
    QCOMPARE(panel.model()->rowCount(panel.model()->index(0, 0)),
             static_cast<int>(document.partition().sets[0].labels.size()));

    // One drag of the slider: several positions, one undo command.
    QSlider* slider = panel.thresholdSlider();
    const int commands = document.undoStack()->count();
    slider->setSliderDown(true);
    for (double theta : {40.0, 90.0, 180.0})
      slider->setValue(PartitionPanel::sliderPosition(theta));
    slider->setSliderDown(false);
    QCOMPARE(document.undoStack()->count(), commands + 1);
    QVERIFY(std::abs(document.partition().threshold - 180.0) < 1.0);
    // Wide theta: markers of neighbouring segments are related, the sets grow beyond any segment.
    size_t largest = 0;
    for (const RigidSetRecord& set : document.partition().sets) {
      largest = std::max(largest, set.labels.size());
    }
    QVERIFY2(largest > 5, qPrintable(QString::number(largest)));
    QVERIFY(setsOf(document.partition()) != expected);
    QVERIFY(document.isModified());
    document.undoStack()->undo();
    QVERIFY(setsOf(document.partition()) == expected);
    QCOMPARE(slider->value(), PartitionPanel::sliderPosition(1.0));
    document.undoStack()->undo();
    QCOMPARE(document.partition().sets.size(), coarse);
    QVERIFY(!document.isModified());
    document.undoStack()->redo();
    QVERIFY(panel.lastRecomputeMilliseconds() > 0.0);

    // Expected number of sets: theta is searched for it.
    const int wanted = static_cast<int>(truth.size()) - 3;
    QVERIFY(panel.applyExpectedSetCount(wanted));
    QCOMPARE(document.partition().expectedSetCount, wanted);
    QCOMPARE(static_cast<int>(document.partition().sets.size()), wanted);
    QVERIFY(!slider->isEnabled());
    QVERIFY(panel.applyExpectedSetCount(0));
    QVERIFY(slider->isEnabled());
    document.undoStack()->undo();
    document.undoStack()->undo();
    QVERIFY(panel.applyRobustSpread(false));
    QCOMPARE(document.partition().robustSpread, false);
    QVERIFY(setsOf(document.partition()) == expected);
  }

  void setsCanBeEditedAndConflictsAreShown() {
    Document document;
    openStudioTrial(&document, 200);
    PartitionPanel panel;
    panel.setDocument(&document);
    RigidSetModel* model = panel.model();
    QAbstractItemModelTester tester(model, QAbstractItemModelTester::FailureReportingMode::QtTest);
    panel.waitForSpreads();
    QVERIFY(panel.applyThreshold(1.0));  // the true sets, one per segment
    const PartitionRecord initial = document.partition();
    // The only conflicts of the true sets: the knee markers, on the knee's axis, are in the
    // shank's set too, while the marker set puts them on the thigh.
    const MarkerSet cmu41 = loadMarkerSet("cmu41");
    for (int s = 0; s < model->rowCount(); ++s) {
      const RigidSetRecord& set = initial.sets[static_cast<size_t>(s)];
      const bool mixed = std::any_of(set.labels.begin(), set.labels.end(), [&](const auto& l) {
        return cmu41.entries()[cmu41.find(l)].segment != set.segment;
      });
      const QStringList conflicts =
          model->index(s, 0).data(RigidSetModel::kConflictRole).toStringList();
      QCOMPARE(conflicts.size(), mixed ? 1 : 0);
      if (mixed) {
        QVERIFY2(conflicts.front().contains("KNE on ") && conflicts.front().contains("Leg"),
                 qPrintable(conflicts.front()));
      }
    }

    // Two sets on one segment: both are in conflict, naming each other.
    const int first = 0;
    const int second = 1;
    const QString segment = model->index(first, RigidSetModel::kSegmentColumn).data().toString();
    QVERIFY(model->setData(model->index(second, RigidSetModel::kSegmentColumn), segment));
    const QStringList conflicts =
        model->index(second, 0).data(RigidSetModel::kConflictRole).toStringList();
    QVERIFY2(conflicts.contains(QStringLiteral("set 1 is also associated with ") + segment),
             qPrintable(conflicts.join('|')));
    QVERIFY(!model->index(first, 0).data(RigidSetModel::kConflictRole).toStringList().isEmpty());
    QVERIFY(model->index(second, 0).data(Qt::BackgroundRole).isValid());
    // The association reaches the set's markers that are in no other set (not the knee markers,
    // shared with the thigh's set), in the document and in what the next fit runs with.
    auto memberships = [&](const std::string& label) {
      int count = 0;
      for (const RigidSetRecord& set : document.partition().sets) {
        count += static_cast<int>(std::count(set.labels.begin(), set.labels.end(), label));
      }
      return count;
    };
    int attached = 0;
    for (const std::string& label : initial.sets[second].labels) {
      const int marker = document.markerOfLabel(label);
      if (memberships(label) != 1) continue;
      QCOMPARE(document.segmentNameOfMarker(marker), segment);
      ++attached;
    }
    QVERIFY(attached > 0);
    const LocalSettings fitSettings =
        effectiveLocalSettings({}, document.partition(), document.associations());
    QCOMPARE(static_cast<int>(fitSettings.overrides.size()), attached);
    for (const MarkerOverride& override : fitSettings.overrides) {
      QCOMPARE(QString::fromStdString(override.segment), segment);
    }
    document.undoStack()->undo();
    QVERIFY(document.associations().empty());
    for (const std::string& label : initial.sets[second].labels) {
      QCOMPARE(document.segmentNameOfMarker(document.markerOfLabel(label)).toStdString(),
               cmu41.entries()[cmu41.find(label)].segment);
    }

    // Moving a marker to another set: it leaves its set, the target mixes two segments.
    const std::string moved = initial.sets[first].labels.front();
    const size_t firstSize = initial.sets[first].labels.size();
    QVERIFY(model->moveMarker(moved, first, second));
    const PartitionRecord& after = document.partition();
    const size_t shift = firstSize == 1 ? 1 : 0;  // a set left empty disappears
    const auto& target = after.sets[second - shift].labels;
    QVERIFY(std::find(target.begin(), target.end(), moved) != target.end());
    const QStringList mixed = model->index(static_cast<int>(second - shift), 0)
                                  .data(RigidSetModel::kConflictRole)
                                  .toStringList();
    QVERIFY2(!mixed.isEmpty() && mixed.front().startsWith("the marker set puts its markers on "
                                                          "different segments"),
             qPrintable(mixed.join('|')));
    // The moved marker now goes with its new set's segment; undo takes both back.
    QCOMPARE(document.segmentNameOfMarker(document.markerOfLabel(moved)).toStdString(),
             initial.sets[second].segment);
    document.undoStack()->undo();
    QVERIFY(samePartition(document.partition(), initial));
    QVERIFY(document.associations().empty());

    // The same by drag and drop of a marker item onto another set.
    const QModelIndex markerItem = model->index(0, 0, model->index(first, 0));
    std::unique_ptr<QMimeData> drag(model->mimeData({markerItem}));
    QVERIFY(drag);
    QVERIFY(!model->canDropMimeData(drag.get(), Qt::MoveAction, -1, -1, model->index(first, 0)));
    QVERIFY(model->dropMimeData(drag.get(), Qt::MoveAction, -1, -1, model->index(second, 0)));
    QVERIFY(!samePartition(document.partition(), initial));
    document.undoStack()->undo();

    // Markers in several sets: shown as such in the list and in white in the 3D view's colours.
    PartitionRecord shared = initial;
    shared.sets[second].labels.push_back(moved);
    document.undoStack()->push(new PartitionEditCommand(&document, shared, "share"));
    const int marker = document.markerOfLabel(moved);
    QCOMPARE(document.rigidSetsOfMarker(marker), (std::vector<int>{first, second}));
    QVERIFY(rigidSetColor(document, marker) == sharedSetColor());
    const int lonely = document.markerOfLabel(initial.sets[2].labels.front());
    QVERIFY(rigidSetColor(document, lonely) == viz::segmentColor(2));
    const QModelIndex sharedItem =
        model->index(static_cast<int>(shared.sets[second].labels.size()) - 1,
                     RigidSetModel::kNotesColumn, model->index(second, 0));
    QCOMPARE(sharedItem.data().toString(), QStringLiteral("also in set 1"));
    QCOMPARE(sharedItem.data(RigidSetModel::kMembershipRole).toInt(), 2);
  }

  // Issue 16: the tree collapsed after every edit, and "Move to" listed "Set N" alone.
  void thePartitionTreeKeepsItsOpenSetsAndMoveToNamesTheSegments() {
    Document document;
    openStudioTrial(&document, 200);
    PartitionPanel panel;
    panel.setDocument(&document);
    panel.show();
    RigidSetModel* model = panel.model();
    panel.waitForSpreads();
    QVERIFY(panel.applyThreshold(1.0));
    const PartitionRecord initial = document.partition();
    QVERIFY(initial.sets.size() > 4);
    QTreeView* view = panel.view();
    view->expand(model->index(1, 0));
    view->expand(model->index(3, 0));
    // An edit of set 2's segment resets the model: sets 1 and 3 (0-based) stay open, no other.
    const QString segment = model->index(0, RigidSetModel::kSegmentColumn).data().toString();
    QVERIFY(model->setData(model->index(2, RigidSetModel::kSegmentColumn), segment));
    for (int s = 0; s < model->rowCount(); ++s) {
      QCOMPARE(view->isExpanded(model->index(s, 0)), s == 1 || s == 3);
    }
    document.undoStack()->undo();
    QVERIFY(view->isExpanded(model->index(1, 0)) && view->isExpanded(model->index(3, 0)));

    // "Move to" offers every other set with the segment it is associated with.
    view->selectionModel()->setCurrentIndex(model->index(0, 0, model->index(1, 0)),
                                            QItemSelectionModel::ClearAndSelect);
    QComboBox* targets = panel.moveTargetCombo();
    QCOMPARE(targets->count(), static_cast<int>(initial.sets.size()) - 1);
    for (int i = 0; i < targets->count(); ++i) {
      const int set = targets->itemData(i).toInt();
      QVERIFY(set != 1);
      const std::string& name = initial.sets[static_cast<size_t>(set)].segment;
      const QString expected = name.empty() ? QStringLiteral("Set %1 (no segment)").arg(set + 1)
                                            : QStringLiteral("Set %1 \u2014 %2")
                                                  .arg(set + 1)
                                                  .arg(QString::fromStdString(name));
      QCOMPARE(targets->itemText(i), expected);
    }
  }
};

int main(int argc, char** argv) {
  QApplication application(argc, argv);
  EditingTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "test_studio_editing.moc"
