#include "skelfit/app/jobs/Exporter.h"

#include <QAction>
#include <QComboBox>
#include <QDialog>
#include <QDialogButtonBox>
#include <QDir>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QMenu>
#include <QMessageBox>
#include <QSettings>
#include <exception>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/jobs/FitSolution.h"
#include "skelfit/core/Error.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/TrialIO.h"
#include "skelfit/core/Vicon.h"
#include "skelfit/envelope/EnvelopeExport.h"
#include "skelfit/solver/FitResults.h"

namespace skelfit::app {

namespace {

const char* const kExportDirectoryKey = "export/lastDirectory";

std::filesystem::path toPath(const QString& path) {
  return std::filesystem::path(path.toStdString());
}

// Runs a write, turning its exceptions into "FILE: problem".
bool attempt(const QString& path, QString* why, const std::function<void()>& write) {
  QString problem;
  try {
    write();
    return true;
  } catch (const InputError& error) {
    problem = QString::fromStdString(error.problem());
  } catch (const std::exception& error) {
    problem = QString::fromLocal8Bit(error.what());
  }
  if (why) *why = path + QStringLiteral(": ") + problem;
  return false;
}

// A file name part: characters other than letters, digits, '-', '_' and '.' become '_'.
QString fileNamePart(const QString& text) {
  QString part;
  for (const QChar c : text.trimmed()) {
    part += c.isLetterOrNumber() || c == QLatin1Char('-') || c == QLatin1Char('.') ? c
                                                                                  : QLatin1Char('_');
  }
  return part;
}

bool writableDirectory(const QString& path) {
  const QFileInfo info(path);
  return !path.isEmpty() && info.isDir() && info.isWritable();
}

bool fail(const QString& path, const QString& problem, QString* why) {
  if (why) *why = path + QStringLiteral(": ") + problem;
  return false;
}

// The Vicon subject file a project resource came from, when it came from one and the document
// still uses it (the same name: the studio records a replaced resource as embedded).
template <class Resource>
std::optional<std::filesystem::path> viconSource(
    const std::optional<ProjectResource<Resource>>& resource, const std::optional<Resource>& used) {
  if (!resource || resource->origin != ResourceOrigin::kFile || !used ||
      resource->value.name() != used->name() || !isViconSubjectPath(resource->file.string())) {
    return std::nullopt;
  }
  return resource->file;
}

}  // namespace

Exporter::Exporter(Document* document, QWidget* window)
    : QObject(window), document_(document), window_(window) {
  menu_ = new QMenu(tr("&Export"), window);
  menu_->setObjectName("menuExport");
  bvhAction_ = menu_->addAction(tr("&BVH Motion…"));
  bvhAction_->setStatusTip(tr("Write the fitted skeleton's motion as Biovision hierarchy"));
  c3dAction_ = menu_->addAction(tr("Fitted &C3D…"));
  c3dAction_->setStatusTip(tr("Write the fitted joint centres and markers as a C3D trial"));
  vskAction_ = menu_->addAction(tr("Calibrated &Vicon Subject…"));
  vskAction_->setStatusTip(tr("Write the fitted skeleton and marker placement as a VSK"));
  menu_->addSeparator();
  meshAction_ = menu_->addAction(tr("Envelope &Mesh…"));
  meshAction_->setStatusTip(tr("Write the envelope's rest-pose mesh (.obj, .ply or .stl)"));
  gltfAction_ = menu_->addAction(tr("Envelope as &glTF…"));
  gltfAction_->setStatusTip(tr("Write the rigged, animated envelope and skeleton (.glb)"));

  connect(bvhAction_, &QAction::triggered, this, &Exporter::chooseBvh);
  connect(c3dAction_, &QAction::triggered, this, [this] {
    const QString path = chooseFile(tr("Export Fitted C3D"), tr("C3D files (*.c3d)"), "c3d");
    if (path.isEmpty()) return;
    QString why;
    report(exportFittedC3d(path, &why), path, why);
  });
  connect(vskAction_, &QAction::triggered, this, [this] {
    const QString path =
        chooseFile(tr("Export Calibrated Vicon Subject"), tr("Vicon skeletons (*.vsk)"), "vsk");
    if (path.isEmpty()) return;
    QString why;
    report(exportVsk(path, &why), path, why);
  });
  connect(meshAction_, &QAction::triggered, this, [this] {
    const QString path =
        chooseFile(tr("Export Envelope Mesh"),
                   tr("Wavefront OBJ (*.obj);;Stanford PLY (*.ply);;STL (*.stl)"), "obj");
    if (path.isEmpty()) return;
    QString why;
    report(exportEnvelopeMesh(path, &why), path, why);
  });
  connect(gltfAction_, &QAction::triggered, this, [this] {
    const QString path =
        chooseFile(tr("Export Envelope as glTF"), tr("glTF binary (*.glb)"), "glb");
    if (path.isEmpty()) return;
    QString why;
    report(exportGltf(path, &why), path, why);
  });
  connect(document_, &Document::fitSolutionChanged, this, &Exporter::updateActions);
  connect(document_, &Document::envelopeChanged, this, &Exporter::updateActions);
  connect(document_, &Document::trialChanged, this, &Exporter::updateActions);
  updateActions();
}

Exporter::~Exporter() = default;

void Exporter::updateActions() {
  const std::shared_ptr<const FitSolution> fit = document_->fitSolution();
  bvhAction_->setEnabled(fit != nullptr);
  c3dAction_->setEnabled(fit && fit->global);
  vskAction_->setEnabled(fit != nullptr);
  meshAction_->setEnabled(fit && document_->envelope());
  gltfAction_->setEnabled(fit && document_->envelope());
}

bool Exporter::exportBvh(const QString& path, BvhUnits units, std::optional<LabUpAxis> labUp,
                         QString* why) {
  const std::shared_ptr<const FitSolution> fit = document_->fitSolution();
  if (!fit || !document_->trial()) return fail(path, tr("there is no fit to export"), why);
  BvhOptions options;
  options.units = units;
  options.labUp = labUp ? *labUp : detectLabUp(fit->poses(), fit->posed());
  const double rate = document_->trial()->rate();
  return attempt(path, why,
                 [&] { writeBvh(fit->skeleton(), fit->poses(), rate, options, toPath(path)); });
}

bool Exporter::exportFittedC3d(const QString& path, QString* why) {
  const std::shared_ptr<const FitSolution> fit = document_->fitSolution();
  if (!fit || !fit->global || !document_->trial()) {
    return fail(path, tr("the fitted C3D needs a global-stage fit"), why);
  }
  return attempt(path, why, [&] {
    writeC3d(fittedTrial(*document_->trial(), *fit->global, fit->markers), toPath(path));
  });
}

bool Exporter::exportVsk(const QString& path, QString* why) {
  const std::shared_ptr<const FitSolution> fit = document_->fitSolution();
  if (!fit) return fail(path, tr("there is no fit to export"), why);
  std::string name = document_->projectRecord().actor;
  if (name.empty()) name = QFileInfo(path).completeBaseName().toStdString();
  // As `skelfit fit --vsk`: the structure of the subject the template, else the marker set, was
  // read from; a VSK built from the skeleton when neither came from one.
  const Project& project = document_->projectRecord();
  std::optional<std::filesystem::path> source =
      viconSource(project.skeletonTemplate, document_->skeletonTemplate());
  if (!source) source = viconSource(project.markerSet, document_->markerSet());
  return attempt(path, why, [&] {
    std::string text;
    if (source) {
      std::optional<ViconSubject> subject;
      try {
        subject = readViconSubject(*source);
      } catch (const InputError& error) {
        // Named: the problem is the subject's, not the export's.
        throw std::runtime_error(std::string("the subject the fit's template or marker set was "
                                             "read from: ") +
                                 error.what());
      }
      text = viconSubjectWithFit(*subject, fit->skeleton());
    } else {
      text = viconSubjectFromSkeleton(fit->skeleton(), name);
    }
    writeFileAtomically(toPath(path), text);
  });
}

bool Exporter::exportEnvelopeMesh(const QString& path, QString* why) {
  const std::shared_ptr<const envelope::Envelope> skin = document_->envelope();
  if (!skin) return fail(path, tr("there is no envelope to export"), why);
  return attempt(path, why, [&] { envelope::writeMesh(*skin, toPath(path)); });
}

bool Exporter::exportGltf(const QString& path, QString* why) {
  const std::shared_ptr<const envelope::Envelope> skin = document_->envelope();
  const std::shared_ptr<const FitSolution> fit = document_->fitSolution();
  if (!skin || !fit || !document_->trial()) {
    return fail(path, tr("there is no envelope to export"), why);
  }
  const LabUpAxis up = detectLabUp(fit->poses(), fit->posed());
  return attempt(path, why, [&] {
    envelope::writeGlb(*skin, fit->skeleton(), fit->poses(), document_->trial()->rate(),
                       toPath(path),
                       up == LabUpAxis::kY ? envelope::LabUpAxis::kY : envelope::LabUpAxis::kZ);
  });
}

void Exporter::chooseBvh() {
  // Units and lab axis, as the CLI's --bvh-units (default cm) and its detected lab up.
  QDialog dialog(window_);
  dialog.setWindowTitle(tr("Export BVH"));
  auto* form = new QFormLayout(&dialog);
  auto* units = new QComboBox(&dialog);
  units->addItem(tr("Centimetres"), static_cast<int>(BvhUnits::kCentimetres));
  units->addItem(tr("Millimetres"), static_cast<int>(BvhUnits::kMillimetres));
  units->addItem(tr("Metres"), static_cast<int>(BvhUnits::kMetres));
  auto* up = new QComboBox(&dialog);
  up->addItem(tr("Detected from the motion"), -1);
  up->addItem(tr("Z up"), static_cast<int>(LabUpAxis::kZ));
  up->addItem(tr("Y up"), static_cast<int>(LabUpAxis::kY));
  form->addRow(tr("&Units:"), units);
  form->addRow(tr("&Lab up axis:"), up);
  auto* buttons = new QDialogButtonBox(QDialogButtonBox::Ok | QDialogButtonBox::Cancel, &dialog);
  connect(buttons, &QDialogButtonBox::accepted, &dialog, &QDialog::accept);
  connect(buttons, &QDialogButtonBox::rejected, &dialog, &QDialog::reject);
  form->addRow(buttons);
  if (dialog.exec() != QDialog::Accepted) return;
  const QString path = chooseFile(tr("Export BVH"), tr("BVH files (*.bvh)"), "bvh");
  if (path.isEmpty()) return;
  std::optional<LabUpAxis> labUp;
  if (up->currentData().toInt() >= 0) labUp = static_cast<LabUpAxis>(up->currentData().toInt());
  QString why;
  report(exportBvh(path, static_cast<BvhUnits>(units->currentData().toInt()), labUp, &why), path,
         why);
}

QString Exporter::suggestedPath(const QString& suffix) const {
  const QString project = document_->projectPath();
  const QString trial = document_->gymTrialPath();
  QString directory;
  for (const QString& candidate :
       {project.isEmpty() ? QString() : QFileInfo(project).absolutePath(),
        QSettings().value(kExportDirectoryKey).toString(),
        trial.isEmpty() ? QString() : QFileInfo(trial).absolutePath()}) {
    if (writableDirectory(candidate)) {
      directory = candidate;
      break;
    }
  }
  if (directory.isEmpty()) directory = QDir::homePath();
  const QString actor = fileNamePart(QString::fromStdString(document_->projectRecord().actor));
  QString name = trial.isEmpty() ? QStringLiteral("export") : fileNamePart(QFileInfo(trial).completeBaseName());
  if (!actor.isEmpty() && actor != name) name = actor + QLatin1Char('_') + name;
  return QDir(directory).filePath(name + QLatin1Char('.') + suffix);
}

QString Exporter::chooseFile(const QString& title, const QString& filter, const QString& suffix) {
  QSettings settings;
  QFileDialog dialog(window_, title, suggestedPath(suffix), filter);
  dialog.setAcceptMode(QFileDialog::AcceptSave);
  dialog.setDefaultSuffix(suffix);
  if (dialog.exec() != QDialog::Accepted || dialog.selectedFiles().isEmpty()) return {};
  const QString path = dialog.selectedFiles().front();
  settings.setValue(kExportDirectoryKey, QFileInfo(path).absolutePath());
  return path;
}

void Exporter::report(bool ok, const QString& path, const QString& why) {
  if (ok) {
    emit statusMessage(tr("Exported %1").arg(QDir::toNativeSeparators(path)));
    return;
  }
  emit statusMessage(why);
  if (interactive_) {
    QMessageBox box(QMessageBox::Warning, tr("Cannot Export"), tr("The file could not be written."),
                    QMessageBox::Ok, window_);
    box.setInformativeText(why);
    box.exec();
  }
}

}  // namespace skelfit::app
