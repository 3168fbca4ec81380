// `skelfit-studio TRIAL --screenshot PNG`: the program renders the window, 3D view included,
// and exits; the picture must show the markers, not an empty or black view.

#include <QColor>
#include <QFileInfo>
#include <QImage>
#include <QProcess>
#include <QtTest>
#include <array>

#include "GuiTestSupport.h"
#include "StudioTestTrials.h"
#include "skelfit/viz/Color.h"

namespace {

struct Run {
  int exitCode = -1;
  QString standardError;
  QString standardOutput;
};

Run runStudio(const QStringList& arguments,
              const QProcessEnvironment& environment = QProcessEnvironment::systemEnvironment()) {
  QProcess process;
  process.setProcessEnvironment(environment);
  process.start(QStringLiteral(SKELFIT_STUDIO_PATH), arguments);
  Run run;
  if (!process.waitForFinished(120000)) {
    process.kill();
    process.waitForFinished();
    run.standardError = "timed out";
    return run;
  }
  run.exitCode = process.exitStatus() == QProcess::NormalExit ? process.exitCode() : -1;
  run.standardError = QString::fromLocal8Bit(process.readAllStandardError());
  run.standardOutput = QString::fromLocal8Bit(process.readAllStandardOutput());
  return run;
}

// The middle of the window: inside the 3D view (the marker dock is on the left, the timeline at
// the bottom).
QRect viewInterior(const QImage& image) {
  return QRect(image.width() * 35 / 100, image.height() * 12 / 100, image.width() * 60 / 100,
               image.height() * 65 / 100);
}

}  // namespace

class ScreenshotTest : public QObject {
  Q_OBJECT

 private:
  QString directory_;
  QString trialPath_;

 private slots:
  void initTestCase() {
    directory_ = skelfit::test::guiScratchDirectory("screenshot");
    trialPath_ = directory_ + "/sway.c3d";
    skelfit::test::StudioTrialOptions options;
    options.frames = 100;
    skelfit::test::writeStudioTrial(trialPath_.toStdString(), options);
  }

  void screenshotShowsTheMarkersInTheirSegmentColours() {
    const QString withTrial = directory_ + "/trial.png";
    const Run run = runStudio({trialPath_, "--screenshot", withTrial, "--frame", "20"});
    QVERIFY2(run.exitCode == 0, qPrintable(run.standardError));
    const QImage image(withTrial);
    QVERIFY(!image.isNull());
    QCOMPARE(image.size(), QSize(1280, 800));

    const QString empty = directory_ + "/empty.png";
    const Run emptyRun = runStudio({"--screenshot", empty});
    QVERIFY2(emptyRun.exitCode == 0, qPrintable(emptyRun.standardError));
    const QImage emptyImage(empty);
    QVERIFY(!emptyImage.isNull());

    const auto counts = skelfit::test::segmentColouredPixels(image, viewInterior(image));
    const auto emptyCounts =
        skelfit::test::segmentColouredPixels(emptyImage, viewInterior(emptyImage));
    int coloured = 0, emptyColoured = 0, segmentsSeen = 0;
    for (int i = 0; i < 12; ++i) {
      coloured += counts[i];
      emptyColoured += emptyCounts[i];
      if (counts[i] > emptyCounts[i] + 15) ++segmentsSeen;
    }
    const QString summary = QStringLiteral("coloured %1 (empty view %2), segments %3")
                                .arg(coloured)
                                .arg(emptyColoured)
                                .arg(segmentsSeen);
    qInfo().noquote() << summary;
    // 41 markers of about a dozen pixels across, in the colours of many segments.
    QVERIFY2(coloured > emptyColoured + 800, qPrintable(summary));
    QVERIFY2(segmentsSeen >= 6, qPrintable(summary));
  }

  void differentFramesGiveDifferentPictures() {
    const QString first = directory_ + "/frame0.png";
    const QString later = directory_ + "/frame90.png";
    QCOMPARE(runStudio({trialPath_, "--screenshot", first, "--frame", "0"}).exitCode, 0);
    QCOMPARE(runStudio({trialPath_, "--screenshot", later, "--frame", "90"}).exitCode, 0);
    const QImage a(first), b(later);
    QVERIFY(!a.isNull() && !b.isNull());
    QCOMPARE(a.size(), b.size());
    int differing = 0;
    for (int y = 0; y < a.height(); ++y) {
      for (int x = 0; x < a.width(); ++x) differing += a.pixel(x, y) != b.pixel(x, y) ? 1 : 0;
    }
    QVERIFY2(differing > 500, qPrintable(QString::number(differing)));
  }

  void viewAndSelectionOptionsChangeThePicture() {
    const QString plain = directory_ + "/plain-front.png";
    const QString selected = directory_ + "/selected-front.png";
    QCOMPARE(runStudio({trialPath_, "--screenshot", plain, "--view", "front"}).exitCode, 0);
    const Run run =
        runStudio({trialPath_, "--screenshot", selected, "--view", "front", "--select", "LWRA"});
    QVERIFY2(run.exitCode == 0, qPrintable(run.standardError));
    // The selected marker is drawn in the selection colour, with its trajectory.
    const QImage a(plain), b(selected);
    const skelfit::viz::Color highlight = skelfit::viz::selectionColor();
    const QColor target = QColor::fromRgbF(highlight.red, highlight.green, highlight.blue);
    const auto countHighlight = [&](const QImage& image) {
      int count = 0;
      const QRect area = viewInterior(image);
      for (int y = area.top(); y <= area.bottom(); ++y) {
        for (int x = area.left(); x <= area.right(); ++x) {
          const QColor pixel = image.pixelColor(x, y);
          int hue = std::abs(pixel.hsvHue() - target.hsvHue());
          hue = std::min(hue, 360 - hue);
          if (pixel.hsvSaturation() > 90 && pixel.value() > 150 && hue <= 6) ++count;
        }
      }
      return count;
    };
    QVERIFY2(countHighlight(b) > countHighlight(a) + 30,
             qPrintable(QString("%1 vs %2").arg(countHighlight(b)).arg(countHighlight(a))));

    const Run unknown =
        runStudio({trialPath_, "--screenshot", directory_ + "/u.png", "--select", "NOPE"});
    QCOMPARE(unknown.exitCode, 2);
    QVERIFY2(unknown.standardError.contains("NOPE"), qPrintable(unknown.standardError));
    const Run badView =
        runStudio({trialPath_, "--screenshot", directory_ + "/v.png", "--view", "under"});
    QCOMPARE(badView.exitCode, 2);
  }

  void withoutOpenGLTheScreenshotFailsInsteadOfWritingABlackView() {
    // Qt's offscreen platform has no OpenGL context here: the 3D view cannot draw.
    QProcessEnvironment environment = QProcessEnvironment::systemEnvironment();
    environment.insert("QT_QPA_PLATFORM", "offscreen");
    environment.remove("DISPLAY");
    const QString output = directory_ + "/offscreen.png";
    const Run run = runStudio({trialPath_, "--screenshot", output}, environment);
    QCOMPARE(run.exitCode, 1);
    QVERIFY2(run.standardError.contains("3D view"), qPrintable(run.standardError));
    QVERIFY(!QFileInfo::exists(output));
  }

  // Issue 16: at 1024x700 the docks took about 700 px. In the picture the program writes, the
  // 3D view (dark, the rest of the window light) spans more than half the width.
  void aSmallWindowLeavesTheViewHalfTheWidth() {
    const QString small = directory_ + "/small.png";
    const Run run = runStudio({trialPath_, "--screenshot", small, "--size", "1024x700"});
    QVERIFY2(run.exitCode == 0, qPrintable(run.standardError));
    const QImage image(small);
    QCOMPARE(image.size(), QSize(1024, 700));
    // A row through the upper part of the view, above the floor: count the dark pixels.
    int dark = 0;
    const int y = image.height() * 15 / 100;
    for (int x = 0; x < image.width(); ++x) dark += image.pixelColor(x, y).value() < 90 ? 1 : 0;
    qInfo().noquote() << QStringLiteral("dark pixels in row %1: %2 of %3")
                             .arg(y)
                             .arg(dark)
                             .arg(image.width());
    QVERIFY2(2 * dark >= image.width(), qPrintable(QString::number(dark)));
  }

  // Issue 14: --help and --version aborted with a Qt platform error when no display was there.
  void helpAndVersionWorkWithoutADisplay() {
    QProcessEnvironment environment = QProcessEnvironment::systemEnvironment();
    environment.remove("DISPLAY");
    environment.remove("WAYLAND_DISPLAY");
    environment.insert("QT_QPA_PLATFORM", "xcb");  // the platform that needs a display
    const Run help = runStudio({"--help"}, environment);
    QVERIFY2(help.exitCode == 0, qPrintable(help.standardError));
    QVERIFY2(help.standardOutput.startsWith("Usage: skelfit-studio [options] [PROJECT|TRIAL]"),
             qPrintable(help.standardOutput));
    for (const char* option : {"--screenshot <PNG>", "--frame <N>", "--size <WxH>",
                               "--view <VIEW>", "--select <LABEL>", "--no-envelope",
                               "--version"}) {
      QVERIFY2(help.standardOutput.contains(option), option);
    }
    QVERIFY2(help.standardError.isEmpty(), qPrintable(help.standardError));
    QCOMPARE(runStudio({"-h"}, environment).standardOutput, help.standardOutput);

    const Run version = runStudio({"--version"}, environment);
    QVERIFY2(version.exitCode == 0, qPrintable(version.standardError));
    QCOMPARE(version.standardOutput, QStringLiteral("skelfit-studio " SKELFIT_TEST_VERSION "\n"));

    // An unknown option is bad input, said in one line, also without a display.
    const Run unknown = runStudio({"--colour", "red"}, environment);
    QCOMPARE(unknown.exitCode, 2);
    QCOMPARE(unknown.standardError, QStringLiteral("skelfit-studio: Unknown option 'colour'.\n"));
  }

  void aCorruptTrialFailsWithTheFileNamed() {
    const QString bad = directory_ + "/corrupt.c3d";
    QFile file(bad);
    QVERIFY(file.open(QIODevice::WriteOnly));
    file.write(QByteArray(1024, '\xff'));
    file.close();
    const QString output = directory_ + "/never.png";
    const Run run = runStudio({bad, "--screenshot", output});
    QCOMPARE(run.exitCode, 2);
    QVERIFY2(run.standardError.contains("corrupt.c3d"), qPrintable(run.standardError));
    QVERIFY(!QFileInfo::exists(output));
  }

  void aMissingProjectFileFailsWithTheFileNamed() {
    const QString output = directory_ + "/project.png";
    const Run run = runStudio({directory_ + "/session.skelfit", "--screenshot", output});
    QCOMPARE(run.exitCode, 2);
    QVERIFY2(run.standardError.contains("session.skelfit"), qPrintable(run.standardError));
    QVERIFY(!QFileInfo::exists(output));
  }

  void aFrameOutOfRangeFails() {
    const Run run =
        runStudio({trialPath_, "--screenshot", directory_ + "/late.png", "--frame", "100"});
    QCOMPARE(run.exitCode, 2);
    QVERIFY2(run.standardError.contains("out of range"), qPrintable(run.standardError));
    const Run bad = runStudio({trialPath_, "--screenshot", directory_ + "/x.png", "--frame", "x"});
    QCOMPARE(bad.exitCode, 2);
  }
};

QTEST_GUILESS_MAIN(ScreenshotTest)
#include "test_studio_screenshot.moc"
