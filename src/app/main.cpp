// skelfit-studio: the SkelFit workstation. With --screenshot it opens a trial or a project,
// renders the window once into a PNG and exits, for documentation and tests.

#include <QApplication>
#include <QCoreApplication>
#include <QCommandLineParser>
#include <QEventLoop>
#include <QSaveFile>
#include <QTimer>
#include <cstdio>
#include <optional>
#include <vector>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/EnvelopeBuilder.h"
#include "skelfit/app/panels/EnvelopeToolBar.h"
#include "skelfit/app/panels/MainWindow.h"
#include "skelfit/app/view/SceneView.h"
#include "skelfit/app/view/Screenshot.h"

namespace {

// Exit codes, as for the skelfit command-line tool.
constexpr int kExitOk = 0;
constexpr int kExitFailed = 1;
constexpr int kExitBadInput = 2;

int fail(int code, const QString& message) {
  std::fprintf(stderr, "skelfit-studio: %s\n", message.toLocal8Bit().constData());
  return code;
}

void waitMilliseconds(int milliseconds) {
  QEventLoop loop;
  QTimer::singleShot(milliseconds, &loop, &QEventLoop::quit);
  loop.exec();
}

// What --screenshot shows.
struct ScreenshotSettings {
  std::optional<int> frame;
  skelfit::viz::CameraPreset view = skelfit::viz::CameraPreset::kPerspective;
  QString selectedLabel;
  QString output;
  bool envelope = true;  ///< the fit's envelope drawn (View > Envelope)
};

// Opens the file (if any), renders one frame and writes the window as a PNG.
int takeScreenshot(skelfit::app::MainWindow& window, const QString& file,
                   const ScreenshotSettings& settings) {
  using skelfit::app::Document;
  if (!file.isEmpty()) {
    bool ok = false;
    QString message;
    QEventLoop loop;
    QObject::connect(&window, &skelfit::app::MainWindow::loadFinished, &loop,
                     [&](bool loaded, const QString& error) {
                       ok = loaded;
                       message = error;
                       loop.quit();
                     });
    window.openFile(file);
    if (window.isLoading()) loop.exec();
    if (!ok) return fail(kExitBadInput, message);
  }
  Document* document = window.document();
  const std::optional<int>& frame = settings.frame;
  if (frame) {
    if (!document->hasTrial() || *frame >= document->frameCount()) {
      return fail(kExitBadInput, QStringLiteral("--frame %1 is out of range: the trial has %2 "
                                                "frames (0 to %3)")
                                     .arg(*frame)
                                     .arg(document->frameCount())
                                     .arg(document->frameCount() - 1));
    }
    document->setCurrentFrame(*frame);
  }
  if (!settings.selectedLabel.isEmpty()) {
    const int marker = document->hasTrial()
                           ? document->trial()->markerIndex(settings.selectedLabel.toStdString())
                           : -1;
    if (marker < 0) {
      return fail(kExitBadInput,
                  QStringLiteral("--select %1: the trial has no marker with that label")
                      .arg(settings.selectedLabel));
    }
    document->setSelectedMarker(marker);
  }
  // A fit's envelope is built in the background once the file is open (EnvelopeToolBar): wait
  // for it, so that the picture shows the window as it settles, envelope included.
  if (settings.envelope) window.envelopeToolBar()->builder()->waitForFinished();
  // Let the layout settle at its final size, then frame the data for that size and draw.
  waitMilliseconds(150);
  window.sceneView()->applyCameraPreset(settings.view);
  window.sceneView()->renderNow();
  waitMilliseconds(50);

  const QImage image = skelfit::app::captureWindow(&window);
  QString why;
  const QRect view = skelfit::app::regionInWindow(window.sceneView()->renderWidget(), image);
  if (!skelfit::app::looksRendered(image, view, &why)) {
    return fail(kExitFailed, QStringLiteral("%1; OpenGL rendering needs a display (run under an X "
                                            "server, for example xvfb-run -a)")
                                 .arg(why));
  }
  const QString& output = settings.output;
  QSaveFile out(output);
  if (!out.open(QIODevice::WriteOnly) || !image.save(&out, "PNG") || !out.commit()) {
    return fail(kExitFailed,
                QStringLiteral("%1: cannot write the PNG (%2)").arg(output, out.errorString()));
  }
  std::printf("skelfit-studio: wrote %s (%dx%d)\n", output.toLocal8Bit().constData(), image.width(),
              image.height());
  return kExitOk;
}

// The command line of skelfit-studio.
struct StudioOptions {
  QCommandLineOption screenshot{QStringLiteral("screenshot"),
                                QStringLiteral("Render the window into a PNG file and exit (0 on "
                                               "success)."),
                                QStringLiteral("PNG")};
  QCommandLineOption frame{
      QStringLiteral("frame"),
      QStringLiteral("Show frame N, counted from 0 at the first frame of the trial."),
      QStringLiteral("N")};
  QCommandLineOption size{QStringLiteral("size"),
                          QStringLiteral("Window size for --screenshot (default 1280x800)."),
                          QStringLiteral("WxH"), QStringLiteral("1280x800")};
  QCommandLineOption view{
      QStringLiteral("view"),
      QStringLiteral("Camera for --screenshot: perspective (default), front, side or top."),
      QStringLiteral("VIEW"), QStringLiteral("perspective")};
  QCommandLineOption select{
      QStringLiteral("select"),
      QStringLiteral("Select the marker with this label (its trajectory and gaps are shown)."),
      QStringLiteral("LABEL")};
  QCommandLineOption noEnvelope{
      QStringLiteral("no-envelope"),
      QStringLiteral("Draw no envelope over the fitted skeleton (View > Envelope off).")};
  QCommandLineOption help{QStringList{QStringLiteral("h"), QStringLiteral("help")},
                          QStringLiteral("Show this help and exit.")};
  QCommandLineOption version{QStringList{QStringLiteral("v"), QStringLiteral("version")},
                             QStringLiteral("Print the version and exit.")};

  void describe(QCommandLineParser* parser) const {
    parser->setApplicationDescription(QStringLiteral(
        "SkelFit Studio: fits an actor's anatomical skeleton to optical motion-capture marker "
        "data."));
    parser->addPositionalArgument(
        QStringLiteral("file"),
        QStringLiteral("A SkelFit project (.skelfit: its gym trial and fitted skeleton) or a "
                       "marker trial (.c3d or .trc) to open."),
        QStringLiteral("[PROJECT|TRIAL]"));
    parser->addOption(help);
    parser->addOption(version);
    parser->addOption(screenshot);
    parser->addOption(frame);
    parser->addOption(size);
    parser->addOption(view);
    parser->addOption(select);
    parser->addOption(noEnvelope);
  }
};

// --help and --version are answered before any window system is touched, so that they work
// without a display. Returns the exit code when the program is done, nothing otherwise.
std::optional<int> answerWithoutDisplay(int argc, char** argv) {
  QStringList arguments;
  for (int i = 0; i < argc; ++i) arguments << QString::fromLocal8Bit(argv[i]);
  StudioOptions options;
  QCommandLineParser parser;
  options.describe(&parser);
  // Qt's own options (-platform, -style...) are taken out by QApplication later; here they must
  // not count as unknown ones.
  parser.setSingleDashWordOptionMode(QCommandLineParser::ParseAsLongOptions);
  std::vector<QCommandLineOption> qtOptions;
  for (const char* name : {"platform", "platformpluginpath", "platformtheme", "plugin",
                           "qwindowgeometry", "qwindowicon", "qwindowtitle", "session", "style",
                           "stylesheet", "display", "geometry", "name", "title", "visual"}) {
    qtOptions.emplace_back(QString::fromLatin1(name), QString(), QStringLiteral("value"));
  }
  for (const char* name : {"reverse", "widgetcount", "nograb", "dograb", "sync"}) {
    qtOptions.emplace_back(QString::fromLatin1(name), QString());
  }
  for (QCommandLineOption& option : qtOptions) {
    option.setFlags(QCommandLineOption::HiddenFromHelp);
    parser.addOption(option);
  }
  if (!parser.parse(arguments)) {
    return fail(kExitBadInput, parser.errorText());
  }
  if (parser.isSet(options.help)) {
    // The help names the program after the core application's first argument (a core
    // application needs no display): the program's name, not the path it was started by.
    char name[] = "skelfit-studio";
    char* coreArguments[] = {name, nullptr};
    int coreCount = 1;
    QCoreApplication core(coreCount, coreArguments);
    std::printf("%s", parser.helpText().toLocal8Bit().constData());
    return kExitOk;
  }
  if (parser.isSet(options.version)) {
    std::printf("skelfit-studio %s\n", SKELFIT_VERSION);
    return kExitOk;
  }
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  if (const std::optional<int> code = answerWithoutDisplay(argc, argv)) return *code;

  skelfit::app::SceneView::installDefaultSurfaceFormat();
  QApplication application(argc, argv);
  QApplication::setOrganizationName(QStringLiteral("SkelFit"));
  QApplication::setApplicationName(QStringLiteral("SkelFit Studio"));
  QApplication::setApplicationVersion(QStringLiteral(SKELFIT_VERSION));

  const StudioOptions options;
  QCommandLineParser parser;
  options.describe(&parser);
  parser.process(application);
  const QCommandLineOption& screenshotOption = options.screenshot;
  const QCommandLineOption& frameOption = options.frame;
  const QCommandLineOption& sizeOption = options.size;
  const QCommandLineOption& viewOption = options.view;
  const QCommandLineOption& selectOption = options.select;

  const QStringList files = parser.positionalArguments();
  if (files.size() > 1) return fail(kExitBadInput, QStringLiteral("give at most one file"));
  const QString file = files.isEmpty() ? QString() : files.front();

  std::optional<int> frame;
  if (parser.isSet(frameOption)) {
    bool ok = false;
    const int value = parser.value(frameOption).toInt(&ok);
    if (!ok || value < 0) {
      return fail(kExitBadInput, QStringLiteral("--frame needs a frame index >= 0, not '%1'")
                                     .arg(parser.value(frameOption)));
    }
    frame = value;
  }
  QSize size(1280, 800);
  {
    const QStringList parts = parser.value(sizeOption).split(QLatin1Char('x'));
    bool okWidth = false, okHeight = false;
    if (parts.size() == 2) size = QSize(parts[0].toInt(&okWidth), parts[1].toInt(&okHeight));
    if (!okWidth || !okHeight || size.width() < 320 || size.height() < 240 || size.width() > 8192 ||
        size.height() > 8192) {
      return fail(kExitBadInput, QStringLiteral("--size needs WIDTHxHEIGHT between 320x240 and "
                                                "8192x8192, not '%1'")
                                     .arg(parser.value(sizeOption)));
    }
  }

  ScreenshotSettings settings;
  settings.frame = frame;
  settings.selectedLabel = parser.value(selectOption);
  settings.output = parser.value(screenshotOption);
  settings.envelope = !parser.isSet(options.noEnvelope);
  {
    const QString view = parser.value(viewOption).toLower();
    if (view == QLatin1String("perspective")) {
      settings.view = skelfit::viz::CameraPreset::kPerspective;
    } else if (view == QLatin1String("front")) {
      settings.view = skelfit::viz::CameraPreset::kFront;
    } else if (view == QLatin1String("side")) {
      settings.view = skelfit::viz::CameraPreset::kSide;
    } else if (view == QLatin1String("top")) {
      settings.view = skelfit::viz::CameraPreset::kTop;
    } else {
      return fail(kExitBadInput,
                  QStringLiteral("--view must be perspective, front, side or top, not '%1'")
                      .arg(parser.value(viewOption)));
    }
  }

  const bool screenshot = parser.isSet(screenshotOption);

  skelfit::app::MainWindow window;
  if (!settings.envelope) window.envelopeToolBar()->showAction()->setChecked(false);
  if (screenshot) {
    window.setInteractive(false);
    window.setRecordsRecentFiles(false);
    window.resize(size);
    window.show();
    return takeScreenshot(window, file, settings);
  }

  window.restoreLayout();
  window.show();
  if (!file.isEmpty()) {
    QObject::connect(&window, &skelfit::app::MainWindow::loadFinished, &window,
                     [&window, settings](bool ok) {
                       if (!ok) return;
                       skelfit::app::Document* document = window.document();
                       if (settings.frame) document->setCurrentFrame(*settings.frame);
                       if (!settings.selectedLabel.isEmpty()) {
                         document->setSelectedMarker(
                             document->trial()->markerIndex(settings.selectedLabel.toStdString()));
                       }
                       if (settings.view != skelfit::viz::CameraPreset::kPerspective) {
                         window.sceneView()->applyCameraPreset(settings.view);
                       }
                     });
    window.openFile(file);
  }
  return application.exec();
}
