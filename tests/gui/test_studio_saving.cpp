// Saving in the studio: Save As writes a project with the edits made in the panels and opening it
// gives them back; autosave writes the recovery file and opening the project offers it back
// (restore, keep, discard); a project whose gym moved fails naming where the trial now is and is
// reopened relinked on request; the Edit menu's undo/redo; closing with unsaved changes asks.

#include <QAction>
#include <QApplication>
#include <QCheckBox>
#include <QDir>
#include <QFile>
#include <QFileDialog>
#include <QFileInfo>
#include <QMenu>
#include <QMessageBox>
#include <QPushButton>
#include <QSignalSpy>
#include <QStatusBar>
#include <QTimer>
#include <QUndoStack>
#include <QtTest>
#include <filesystem>

#include "GuiTestSupport.h"
#include "StudioTestTrials.h"
#include "skelfit/app/document/Document.h"
#include "skelfit/app/panels/MainWindow.h"
#include "skelfit/app/models/MarkerWeightsModel.h"
#include "skelfit/app/panels/MarkerWeightsPanel.h"
#include "skelfit/app/panels/PartitionPanel.h"
#include "skelfit/app/view/SceneColors.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/app/panels/TemplatePanel.h"
#include "skelfit/app/models/TemplateTreeModel.h"
#include "skelfit/app/document/TrialLoader.h"
#include "skelfit/core/Project.h"

using namespace skelfit;
using skelfit::app::MainWindow;

namespace {

QByteArray contents(const QString& path) {
  QFile file(path);
  return file.open(QIODevice::ReadOnly) ? file.readAll() : QByteArray();
}

// A window that does not ask (errors go to loadFinished and the status bar).
std::unique_ptr<MainWindow> quietWindow() {
  auto window = std::make_unique<MainWindow>();
  window->setInteractive(false);
  window->setRecordsRecentFiles(false);
  window->setAutosaveInterval(0);
  return window;
}

// Opens a file and waits for it (and its spreads); the load's message when it failed.
QString open(MainWindow* window, const QString& path) {
  QSignalSpy finished(window, &MainWindow::loadFinished);
  window->openFile(path);
  window->waitForLoad();
  if (finished.isEmpty()) return QStringLiteral("no loadFinished");
  if (!finished.back().at(0).toBool()) return finished.back().at(1).toString();
  window->partitionPanel()->waitForSpreads();
  return {};
}

void setWeight(MainWindow* window, const std::string& label, double weight) {
  app::MarkerWeightsModel* model = window->markerWeightsPanel()->model();
  const int marker = window->document()->markerOfLabel(label);
  QVERIFY(marker >= 0);
  QVERIFY(model->setData(model->index(marker, app::MarkerWeightsModel::kWeightColumn), weight));
}

double weightOf(MainWindow* window, const std::string& label) {
  return window->document()->weightOfMarker(window->document()->markerOfLabel(label));
}

// Answers the dialogs an interactive window opens, in order: for a message box, the button with
// the given text; for a file dialog, the given file. Records the message boxes' texts.
class DialogAnswers : public QObject {
 public:
  explicit DialogAnswers(QStringList answers) : answers_(std::move(answers)) {
    connect(&timer_, &QTimer::timeout, this, &DialogAnswers::poll);
    timer_.start(50);
  }
  const QStringList& questions() const { return questions_; }
  bool done() const { return answers_.isEmpty(); }

 private:
  void poll() {
    QWidget* modal = QApplication::activeModalWidget();
    if (!modal || answers_.isEmpty()) return;
    if (auto* box = qobject_cast<QMessageBox*>(modal)) {
      for (QAbstractButton* button : box->buttons()) {
        if (button->text() != answers_.front()) continue;
        questions_ << box->text();
        answers_.removeFirst();
        button->click();
        return;
      }
    } else if (auto* dialog = qobject_cast<QFileDialog*>(modal)) {
      dialog->selectFile(answers_.takeFirst());
      static_cast<QDialog*>(dialog)->accept();
    }
  }

  QStringList answers_;
  QStringList questions_;
  QTimer timer_;
};

}  // namespace

class SavingTest : public QObject {
  Q_OBJECT

 private:
  QString directory_;
  QString trialPath_;

  // A project in `base` (actor.skelfit) on a copy of the session trial in base/data, with one
  // weight edited; empty when it could not be made.
  QString projectWithWeight(const QString& base, const std::string& label, double weight) {
    QDir(base).mkpath("data");
    const QString gym = base + "/data/gym.c3d";
    const QString path = base + "/actor.skelfit";
    auto window = quietWindow();
    QString why;
    if (!QFile::copy(trialPath_, gym) || !open(window.get(), gym).isEmpty()) return {};
    setWeight(window.get(), label, weight);
    return window->saveAs(path, &why) ? path : QString();
  }

 private slots:
  void initTestCase() {
    directory_ = test::guiScratchDirectory("saving");
    // Recovery files of untitled documents go here, not into the user's state directory.
    qputenv("XDG_STATE_HOME", (directory_ + "/state").toLocal8Bit());
    QDir(directory_).mkpath("data");
    trialPath_ = directory_ + "/data/session.c3d";
    test::StudioTrialOptions options;
    options.frames = 300;
    test::writeStudioTrial(trialPath_.toStdString(), options);
  }

  void saveAsWritesTheEditsAndOpeningGivesThemBack() {
    auto window = quietWindow();
    window->show();
    QVERIFY(QTest::qWaitForWindowExposed(window.get()));
    QCOMPARE(open(window.get(), trialPath_), QString());
    QVERIFY(!window->isWindowModified());

    setWeight(window.get(), "LKNE", 0.35);
    QVERIFY(window->partitionPanel()->applyThreshold(1.0));
    // The 3D view colours by rigid set on request: the knee markers (on the knee's axis, in the
    // thigh's and the shank's sets) in white, the others in their set's colour.
    app::Document* edited = window->document();
    const int knee = edited->markerOfLabel("LKNE");
    const int shoulder = edited->markerOfLabel("LSHO");
    QCOMPARE(edited->rigidSetsOfMarker(knee).size(), size_t{2});
    QCOMPARE(edited->rigidSetsOfMarker(shoulder).size(), size_t{1});
    window->partitionPanel()->colourBySetBox()->setChecked(true);
    QCOMPARE(window->sceneView()->markerColouring(), app::MarkerColouring::kByRigidSet);
    QVERIFY(window->sceneView()->markerColors()[knee] == app::sharedSetColor());
    QVERIFY(window->sceneView()->markerColors()[shoulder] ==
            viz::segmentColor(edited->rigidSetsOfMarker(shoulder).front()));
    window->partitionPanel()->colourBySetBox()->setChecked(false);
    QVERIFY(window->sceneView()->markerColors()[shoulder] ==
            viz::segmentColor(edited->segmentOfMarker(shoulder)));
    app::TemplateTreeModel* tree = window->templatePanel()->model();
    const int head = window->document()->skeletonTemplate()->find("Head");
    QVERIFY(tree->setData(tree->indexOfArticulation(head), QStringLiteral("Skull")));
    QVERIFY(window->isWindowModified());
    QVERIFY(window->windowTitle().contains("[*]"));

    const QString path = directory_ + "/session.skelfit";
    QString why;
    QVERIFY2(!window->saveAs(directory_ + "/no/such/directory/x.skelfit", &why), "saved");
    QVERIFY2(why.contains("x.skelfit"), qPrintable(why));
    QVERIFY(window->isWindowModified());
    QVERIFY2(window->saveAs(path, &why), qPrintable(why));
    QVERIFY(!window->isWindowModified());
    QVERIFY(window->windowTitle().startsWith("session.skelfit"));
    QCOMPARE(window->document()->projectPath(), QFileInfo(path).absoluteFilePath());

    // The file holds the edits, the trial by relative path with its digest.
    const Project saved = loadProject(path.toStdString());
    QVERIFY(saved.gym);
    QCOMPARE(QString::fromStdString(saved.gym->path.string()),
             QFileInfo(trialPath_).absoluteFilePath());
    QCOMPARE(saved.gym->sha256.size(), size_t{64});
    QVERIFY(contents(path).contains("\"data/session.c3d\""));
    QCOMPARE(saved.partition.threshold, 1.0);
    QCOMPARE(saved.partition.sets.size(), test::studioTrialRigidSets().size());
    QCOMPARE(saved.associations.size(), size_t{1});
    QCOMPARE(saved.associations[0].label, std::string("LKNE"));
    QCOMPARE(*saved.associations[0].weight, 0.35);
    QVERIFY(saved.skeletonTemplate && saved.skeletonTemplate->value.find("Skull") >= 0);
    QCOMPARE(saved.skeletonTemplate->value.find("Head"), -1);

    // Undo after saving is a change again; redo comes back to the saved state.
    window->document()->undoStack()->undo();
    QVERIFY(window->isWindowModified());
    window->document()->undoStack()->redo();
    QVERIFY(!window->isWindowModified());

    auto reopened = quietWindow();
    QCOMPARE(open(reopened.get(), path), QString());
    const app::Document* document = reopened->document();
    QVERIFY(!document->isModified());
    QCOMPARE(weightOf(reopened.get(), "LKNE"), 0.35);
    QCOMPARE(document->partition().threshold, 1.0);
    QCOMPARE(document->partition().sets.size(), saved.partition.sets.size());
    for (size_t s = 0; s < saved.partition.sets.size(); ++s) {
      QCOMPARE(document->partition().sets[s].labels, saved.partition.sets[s].labels);
      QCOMPARE(document->partition().sets[s].segment, saved.partition.sets[s].segment);
    }
    QVERIFY(document->skeletonTemplate()->find("Skull") >= 0);
    QCOMPARE(document->segmentNameOfMarker(document->markerOfLabel("LFHD")),
             QStringLiteral("Skull"));
    // Saving again without a change writes the same text.
    const QByteArray first = contents(path);
    QVERIFY2(reopened->saveAs(path, &why), qPrintable(why));
    QCOMPARE(contents(path), first);
  }

  void autosaveIsOfferedBackWhenTheProjectOpens() {
    const QString path = directory_ + "/autosave.skelfit";
    const std::filesystem::path recovery = recoveryPathFor(path.toStdString());
    {
      auto window = quietWindow();
      QCOMPARE(open(window.get(), trialPath_), QString());
      QString why;
      QVERIFY2(window->saveAs(path, &why), qPrintable(why));
      QVERIFY(window->autosaveNow(&why));  // nothing to save: no file
      QVERIFY(!std::filesystem::exists(recovery));
      QTest::qWait(20);  // the recovery file must be newer than the project
      setWeight(window.get(), "LANK", 0.8);
      QVERIFY2(window->autosaveNow(&why), qPrintable(why));
      QVERIFY(std::filesystem::exists(recovery));
      QVERIFY(window->isWindowModified());  // autosaving is not saving
      QCOMPARE(loadProject(path.toStdString()).associations.size(), size_t{0});
    }
    {
      // The default without a user: the saved project, the recovery kept for later.
      auto window = quietWindow();
      QCOMPARE(open(window.get(), path), QString());
      QCOMPARE(weightOf(window.get(), "LANK"), 0.5);
      QVERIFY(!window->isWindowModified());
      QVERIFY(std::filesystem::exists(recovery));
    }
    {
      auto window = quietWindow();
      window->setRecoveryDefault(MainWindow::RecoveryChoice::kRestore);
      QCOMPARE(open(window.get(), path), QString());
      QCOMPARE(weightOf(window.get(), "LANK"), 0.8);
      QVERIFY(window->isWindowModified());
      QVERIFY(window->statusBar()->currentMessage().contains("restored"));
      // Restoring is one edit: undo gives the saved project.
      window->document()->undoStack()->undo();
      QCOMPARE(weightOf(window.get(), "LANK"), 0.5);
      QVERIFY(!window->isWindowModified());
      window->document()->undoStack()->redo();
      QString why;
      QVERIFY2(window->saveAs(path, &why), qPrintable(why));
      QVERIFY(!std::filesystem::exists(recovery));  // saved: nothing to recover
      QTest::qWait(20);
      setWeight(window.get(), "LANK", 0.9);
      QVERIFY(window->autosaveNow(&why));
      QVERIFY(std::filesystem::exists(recovery));
    }
    {
      auto window = quietWindow();
      window->setRecoveryDefault(MainWindow::RecoveryChoice::kDiscard);
      QCOMPARE(open(window.get(), path), QString());
      QCOMPARE(weightOf(window.get(), "LANK"), 0.8);
      QVERIFY(!std::filesystem::exists(recovery));
    }
  }

  void anUntitledAutosaveIsOfferedWhenItsTrialOpens() {
    const std::filesystem::path recovery = recoveryPathFor({});
    std::filesystem::remove(recovery);
    {
      auto window = quietWindow();
      QCOMPARE(open(window.get(), trialPath_), QString());
      setWeight(window.get(), "LHEE", 0.4);
      QString why;
      QVERIFY2(window->autosaveNow(&why), qPrintable(why));
      QVERIFY(std::filesystem::exists(recovery));
      QVERIFY2(recovery.string().rfind((directory_ + "/state/").toStdString(), 0) == 0,
               recovery.c_str());
    }
    const QString other = directory_ + "/other.c3d";
    test::writeStudioTrial(other.toStdString());
    auto window = quietWindow();
    window->setRecoveryDefault(MainWindow::RecoveryChoice::kRestore);
    QCOMPARE(open(window.get(), other), QString());  // another trial: not offered
    QCOMPARE(weightOf(window.get(), "LHEE"), 1.0);
    QCOMPARE(open(window.get(), trialPath_), QString());
    QCOMPARE(weightOf(window.get(), "LHEE"), 0.4);
    QVERIFY(window->isWindowModified());
    QString why;
    QVERIFY2(window->saveAs(directory_ + "/untitled-restored.skelfit", &why), qPrintable(why));
    QVERIFY(!std::filesystem::exists(recovery));
  }

  void aMovedGymIsNamedAndRelinkedOnRequest() {
    const QString base = directory_ + "/relink";
    const QString path = projectWithWeight(base, "LKNE", 0.2);
    QVERIFY(!path.isEmpty());
    QVERIFY(QDir(base).rename("data", "elsewhere"));
    const QString moved = QFileInfo(base + "/elsewhere/gym.c3d").absoluteFilePath();

    // The loader finds the file by name and digest.
    const app::LoadedTrial check = app::loadProjectFile(path);
    QVERIFY(!check.ok());
    QCOMPARE(check.trialStatus, TrialStatus::kMoved);
    QCOMPARE(check.trialCandidates, QStringList{moved});
    QCOMPARE(check.matchingCandidate, moved);

    // Not interactive: nothing is relinked behind the user's back; the error says where it is.
    auto window = quietWindow();
    window->show();
    QSignalSpy finished(window.get(), &MainWindow::loadFinished);
    window->openFile(path);
    window->waitForLoad();
    QCOMPARE(finished.count(), 1);
    QCOMPARE(finished.front().at(0).toBool(), false);
    const QString message = finished.front().at(1).toString();
    QVERIFY2(message.startsWith(path) && message.contains("(the same file is at " + moved + ")"),
             qPrintable(message));
    QVERIFY(!window->document()->hasTrial());

    // Located: the project opens with its edits, relinked and modified until saved.
    window->openProjectWithTrial(path, moved);
    window->waitForLoad();
    QCOMPARE(finished.count(), 2);
    QVERIFY2(finished.back().at(0).toBool(), qPrintable(finished.back().at(1).toString()));
    QCOMPARE(window->document()->trialPath(), moved);
    QCOMPARE(QString::fromStdString(window->document()->projectRecord().gym->path.string()), moved);
    QCOMPARE(weightOf(window.get(), "LKNE"), 0.2);
    QVERIFY(window->isWindowModified());
    QVERIFY2(window->statusBar()->currentMessage().contains("relinked to " + moved),
             qPrintable(window->statusBar()->currentMessage()));
    QString why;
    QVERIFY2(window->saveAs(path, &why), qPrintable(why));
    QVERIFY(contents(path).contains("\"elsewhere/gym.c3d\""));
    auto again = quietWindow();
    QCOMPARE(open(again.get(), path), QString());

    // A gym that changed opens with a warning naming it.
    test::StudioTrialOptions shorter;
    shorter.frames = 120;
    test::writeStudioTrial(moved.toStdString(), shorter);
    auto changed = quietWindow();
    QCOMPARE(open(changed.get(), path), QString());
    QCOMPARE(changed->document()->frameCount(), 120);
    QVERIFY2(changed->statusBar()->currentMessage().startsWith("Warning: " + path),
             qPrintable(changed->statusBar()->currentMessage()));

    // A gym gone without a trace: an error, no candidate.
    QVERIFY(QFile::remove(moved));
    const app::LoadedTrial missing = app::loadProjectFile(path);
    QCOMPARE(missing.trialStatus, TrialStatus::kMissing);
    QVERIFY(missing.trialCandidates.isEmpty());
    QVERIFY2(missing.error.startsWith(path) && missing.error.contains("missing"),
             qPrintable(missing.error));
  }

  void anInteractiveWindowAsksToRestoreAndToLocate() {
    const QString base = directory_ + "/asking";
    const QString path = projectWithWeight(base, "LFHD", 0.9);
    QVERIFY(!path.isEmpty());
    {
      auto window = quietWindow();
      QCOMPARE(open(window.get(), path), QString());
      QString why;
      QTest::qWait(20);
      setWeight(window.get(), "RANK", 0.7);
      QVERIFY(window->autosaveNow(&why));
    }
    QVERIFY(QDir(base).rename("data", "moved"));
    const QString moved = QFileInfo(base + "/moved/gym.c3d").absoluteFilePath();

    auto window = quietWindow();
    window->setInteractive(true);
    window->show();
    QVERIFY(QTest::qWaitForWindowExposed(window.get()));
    DialogAnswers answers({QStringLiteral("Locate\u2026"), moved, QStringLiteral("Restore")});
    QSignalSpy finished(window.get(), &MainWindow::loadFinished);
    window->openFile(path);
    QVERIFY(QTest::qWaitFor([&] { return !finished.isEmpty(); }, 20000));
    window->waitForLoad();
    QVERIFY2(answers.done(), qPrintable(answers.questions().join('|')));
    QCOMPARE(answers.questions().size(), 2);
    QVERIFY2(answers.questions()[0].contains("not where the project says"),
             qPrintable(answers.questions()[0]));
    QVERIFY2(answers.questions()[1].contains("autosaved changes"),
             qPrintable(answers.questions()[1]));
    QCOMPARE(finished.count(), 1);
    QVERIFY(finished.front().at(0).toBool());
    QCOMPARE(window->document()->trialPath(), moved);
    QCOMPARE(weightOf(window.get(), "RANK"), 0.7);
    QVERIFY(window->isWindowModified());
    window->setInteractive(false);
  }

  void theEditMenuUndoesAndRedoesWithTheStandardShortcuts() {
    auto window = quietWindow();
    QCOMPARE(open(window.get(), trialPath_), QString());
    auto* edit = window->findChild<QMenu*>("menuEdit");
    QVERIFY(edit);
    QAction* undo = nullptr;
    QAction* redo = nullptr;
    for (QAction* action : edit->actions()) {
      if (action->shortcuts().contains(QKeySequence(QKeySequence::Undo))) undo = action;
      if (action->shortcuts().contains(QKeySequence(QKeySequence::Redo))) redo = action;
    }
    QVERIFY(undo && redo);
    QVERIFY(!undo->isEnabled());
    setWeight(window.get(), "LFHD", 0.6);
    QVERIFY(undo->isEnabled());
    QVERIFY2(undo->text().contains("LFHD"), qPrintable(undo->text()));
    undo->trigger();
    QCOMPARE(weightOf(window.get(), "LFHD"), 1.0);
    QVERIFY(!window->isWindowModified());
    redo->trigger();
    QCOMPARE(weightOf(window.get(), "LFHD"), 0.6);
    QVERIFY(window->isWindowModified());
    // Choosing another marker set (Trial > Marker Set) is an edit too.
    QVERIFY(window->applyMarkerSetFile(QString()));
    QVERIFY(!window->document()->markerSet() && !window->document()->skeletonTemplate());
    QCOMPARE(undo->text(), QStringLiteral("&Undo Use no marker set"));
    undo->trigger();
    QCOMPARE(window->document()->markerSet()->name(), std::string("cmu41"));
    QVERIFY(window->document()->skeletonTemplate().has_value());
    QCOMPARE(weightOf(window.get(), "LFHD"), 0.6);
    auto* save = window->findChild<QAction*>("actionSave");
    QVERIFY(save && save->shortcuts().contains(QKeySequence(QKeySequence::Save)));
  }

  void closingWithUnsavedChangesAsks() {
    auto window = quietWindow();
    QCOMPARE(open(window.get(), trialPath_), QString());
    window->show();
    QVERIFY(QTest::qWaitForWindowExposed(window.get()));
    setWeight(window.get(), "LFHD", 0.6);
    window->setInteractive(true);
    QString question;
    auto answer = [&question](QMessageBox::StandardButton button) {
      QTimer::singleShot(100, [&question, button] {
        auto* box = qobject_cast<QMessageBox*>(QApplication::activeModalWidget());
        if (!box) return;
        question = box->text();
        box->button(button)->click();
      });
    };
    // Opening another file asks first; Cancel keeps the document as it is.
    answer(QMessageBox::Cancel);
    window->openFile(directory_ + "/session.skelfit");
    QVERIFY(!window->isLoading());
    QVERIFY2(question.contains("not saved"), qPrintable(question));
    // The project is what would be saved: the prompt names it (here the new one on the trial).
    QVERIFY2(question.contains(QStringLiteral("new project on %1")
                                   .arg(QFileInfo(trialPath_).fileName())),
             qPrintable(question));
    QCOMPARE(window->document()->trialPath(), trialPath_);
    QCOMPARE(weightOf(window.get(), "LFHD"), 0.6);
    question.clear();
    answer(QMessageBox::Cancel);
    QVERIFY(!window->close());
    QVERIFY2(question.contains("not saved"), qPrintable(question));
    QVERIFY(window->isVisible());
    question.clear();
    answer(QMessageBox::Discard);
    QVERIFY(window->close());
    QVERIFY(question.contains("not saved"));
  }
};

int main(int argc, char** argv) {
  app::SceneView::installDefaultSurfaceFormat();
  QApplication application(argc, argv);
  QApplication::setOrganizationName("SkelFitTests");
  QApplication::setApplicationName("StudioSavingTest");
  SavingTest test;
  return QTest::qExec(&test, argc, argv);
}

#include "test_studio_saving.moc"
