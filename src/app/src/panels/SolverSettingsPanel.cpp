#include "skelfit/app/panels/SolverSettingsPanel.h"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGroupBox>
#include <QLabel>
#include <QRegularExpression>
#include <QSignalBlocker>
#include <QSpinBox>
#include <QUndoStack>
#include <QVBoxLayout>

#include "skelfit/app/document/Document.h"

namespace skelfit::app {

SolverSettingsPanel::SolverSettingsPanel(QWidget* parent) : QWidget(parent) {
  auto* layout = new QVBoxLayout(this);
  auto* note = new QLabel(tr("Used by the next fit and saved with the project. The partition's "
                             "threshold and the marker weights are edited in their own panels."),
                          this);
  note->setWordWrap(true);
  layout->addWidget(note);

  auto* globalBox = new QGroupBox(tr("Global stage"), this);
  auto* global = new QFormLayout(globalBox);
  addDouble(global, "huberMm", tr("Huber scale (mm)"),
            tr("Marker distances beyond this count linearly, so that a swapped or ghost marker "
               "cannot pull the skeleton"),
            0.1, 1000.0, 1, [](SolverSettings& s) -> double& { return s.global.huberMm; });
  addDouble(global, "smoothnessWeight", tr("Smoothness weight"),
            tr("Weight of the change of every DOF between consecutive frames (mm per radian)"), 0.0,
            1000.0, 2, [](SolverSettings& s) -> double& { return s.global.smoothnessWeight; });
  addChoice(
      global, "skeletonModel", tr("Skeleton model"),
      tr("Free joint offsets (and fitted knee axes) where the data place the joints, for actors "
         "shaped unlike the template; or the template's directions with bone lengths only"),
      {tr("Free joint offsets"), tr("Length only")},
      [](SolverSettings& s, int index) { s.global.freeOffsets = index == 0; },
      [](const SolverSettings& s) { return s.global.freeOffsets ? 0 : 1; });
  addFlag(
      global, "hingesMidway", tr("Knees midway"),
      tr("Each knee midway along its flexion axis between the hip and the ankle (where the axis "
         "meets the hip-ankle line of the extended leg); off: the axis' point nearest the hip, as "
         "projects saved before this setting were fitted"),
      [](SolverSettings& s, bool on) {
        s.global.hingesMidway = on;
        s.local.hingesMidway = on;
      },
      [](const SolverSettings& s) { return s.global.hingesMidway; });
  addFlag(
      global, "fitTwists", tr("Twist axes"),
      tr("Fit each forearm's pronation axis (its carrying angle) and each foot's inversion axis "
         "with free joint offsets; off: the template's, as projects saved before this setting "
         "were fitted"),
      [](SolverSettings& s, bool on) { s.global.fitTwists = on; },
      [](const SolverSettings& s) { return s.global.fitTwists; });
  addDouble(global, "landmarkToleranceMm", tr("Landmark tolerance (mm)"),
            tr("How far an anatomical landmark may sit from the marker set's nominal spot "
               "relative to its joint before the prior holds it"),
            0.0, 100.0, 1,
            [](SolverSettings& s) -> double& { return s.global.landmarkToleranceMm; });
  addDouble(global, "priorNoiseMm", tr("Prior noise (mm)"),
            tr("The marker residual at which the priors weigh as given; a gym fitted closer "
               "weakens them in proportion (0: fixed priors)"),
            0.0, 100.0, 1, [](SolverSettings& s) -> double& { return s.global.priorNoiseMm; });
  addFlag(
      global, "jointLimits", tr("Joint limits"),
      tr("Penalise DOF values outside the template's limits"),
      [](SolverSettings& s, bool on) { s.global.jointLimits = on; },
      [](const SolverSettings& s) { return s.global.jointLimits; });
  addChoice(
      global, "slidingMarkers", tr("Sliding markers"),
      tr("Noisy-class markers on a segment with one bone below it slide on a circle around it"),
      {tr("None"), tr("Noisy markers")},
      [](SolverSettings& s, int index) {
        s.global.slidingMarkers = index == 1 ? SlidingMarkers::kNoisy : SlidingMarkers::kNone;
      },
      [](const SolverSettings& s) {
        return s.global.slidingMarkers == SlidingMarkers::kNoisy ? 1 : 0;
      });
  addFlag(
      global, "symmetric", tr("Symmetric"),
      tr("Left and right bones share one length (in the skeleton adjustment and the global "
         "stage)"),
      [](SolverSettings& s, bool on) {
        s.global.symmetric = on;
        s.local.adjustment.symmetric = on;
      },
      [](const SolverSettings& s) { return s.global.symmetric; });
  addInteger(global, "calibrationFrames", tr("Calibration frames"),
             tr("Evenly spaced frames the skeleton is first calibrated on"), 1, 100000,
             [](SolverSettings& s) -> int& { return s.global.calibrationFrames; });
  addInteger(global, "polishIterations", tr("Polish rounds"),
             tr("Rounds refining the skeleton with every frame (0: none)"), 0, 20,
             [](SolverSettings& s) -> int& { return s.global.polishIterations; });
  layout->addWidget(globalBox);

  auto* localBox = new QGroupBox(tr("Local stage"), this);
  auto* local = new QFormLayout(localBox);
  addChoice(
      local, "centreWeighting", tr("Centre weighting"),
      tr("How the centres of a joint's markers are combined: by the information of each fit, or "
         "by attachment weight over radius (the paper's eq. 8)"),
      {tr("Fit information"), tr("Weight / radius (eq. 8)")},
      [](SolverSettings& s, int index) {
        s.local.centreWeighting =
            index == 1 ? CentreWeighting::kRadius : CentreWeighting::kInformation;
      },
      [](const SolverSettings& s) {
        return s.local.centreWeighting == CentreWeighting::kRadius ? 1 : 0;
      });
  addDouble(local, "noisyWeight", tr("Noisy marker factor"),
            tr("Extra factor on the weight of noisy-class markers"), 0.0, 1.0, 2,
            [](SolverSettings& s) -> double& { return s.local.noisyWeight; });
  addDouble(local, "centreOutlierMm", tr("Centre outlier distance (mm)"),
            tr("Centres farther than this from their joint are dropped"), 0.1, 1000.0, 1,
            [](SolverSettings& s) -> double& { return s.local.centreOutlierMm; });
  addFlag(
      local, "fitExtras", tr("Fit extra points"),
      tr("Points the marker set does not name (unlabelled or extra labels) are fitted on the "
         "segment of their rigid sets; off: left out, as a processed file's virtual points "
         "(another program's joint centres and axes) should be"),
      [](SolverSettings& s, bool on) { s.local.fitExtras = on; },
      [](const SolverSettings& s) { return s.local.fitExtras; });
  addFlag(
      local, "templateHinges", tr("Template hinges"),
      tr("Joints with a single DOF in the template are fitted as hinges"),
      [](SolverSettings& s, bool on) { s.local.templateHinges = on; },
      [](const SolverSettings& s) { return s.local.templateHinges; });
  addDouble(local, "minArcDegrees", tr("Warn below arc (\u00b0)"),
            tr("Warn when the widest arc of a joint's fits is below this"), 0.0, 360.0, 1,
            [](SolverSettings& s) -> double& { return s.local.minArcDegrees; });
  addDouble(local, "maxPrecisionMm", tr("Warn above precision (mm)"),
            tr("Warn when a joint's precision (eq. 11) is worse than this"), 0.01, 1000.0, 2,
            [](SolverSettings& s) -> double& { return s.local.maxPrecisionMm; });
  layout->addWidget(localBox);

  // The limits a fit or a solved trial is judged good, worth a check or bad by.
  auto* qualityBox = new QGroupBox(tr("Quality: check / bad limits"), this);
  auto* quality = new QFormLayout(qualityBox);
  auto pair = [&](const char* checkName, const char* badName, const QString& label,
                  const QString& tip, double maximum, int decimals,
                  std::function<double&(SolverSettings&)> check,
                  std::function<double&(SolverSettings&)> bad) {
    addDouble(quality, checkName, label + tr(", check"), tip, 0.0, maximum, decimals, check);
    addDouble(quality, badName, label + tr(", bad"), tip, 0.0, maximum, decimals, bad);
  };
  pair("markerRmsCheckMm", "markerRmsBadMm", tr("Marker RMS (mm)"),
       tr("The fit's marker residual RMS (of the global stage), or a solved trial's"),
       1000.0, 1, [](SolverSettings& s) -> double& { return s.quality.markerRmsCheckMm; },
       [](SolverSettings& s) -> double& { return s.quality.markerRmsBadMm; });
  pair("precisionCheckMm", "precisionBadMm", tr("Worst joint precision (mm)"),
       tr("The largest precision of the fitted joints but the shoulder girdle's (the whole "
          "fit's, or eq. 11 after the local stage alone)"),
       1000.0, 1, [](SolverSettings& s) -> double& { return s.quality.precisionCheckMm; },
       [](SolverSettings& s) -> double& { return s.quality.precisionBadMm; });
  pair("shoulderPrecisionCheckMm", "shoulderPrecisionBadMm", tr("Worst shoulder precision (mm)"),
       tr("The largest precision of the shoulder girdle's joints (shoulder, clavicle, upper "
          "arm), which the gym pins less well than the others"),
       1000.0, 1, [](SolverSettings& s) -> double& { return s.quality.shoulderPrecisionCheckMm; },
       [](SolverSettings& s) -> double& { return s.quality.shoulderPrecisionBadMm; });
  pair("coverageCheck", "coverageBad", tr("Lowest joint coverage"),
       tr("The smallest share of frames a joint's centre was estimated in (judged below these)"),
       1.0, 2, [](SolverSettings& s) -> double& { return s.quality.coverageCheck; },
       [](SolverSettings& s) -> double& { return s.quality.coverageBad; });
  pair("boneCheckPercent", "boneBadPercent", tr("Bone off the template (%)"),
       tr("A bone's length against the template's, relative to the other bones' ratio"), 1000.0,
       0, [](SolverSettings& s) -> double& { return s.quality.boneCheckPercent; },
       [](SolverSettings& s) -> double& { return s.quality.boneBadPercent; });
  pair("asymmetryCheckPercent", "asymmetryBadPercent", tr("Left/right asymmetry (%)"),
       tr("The difference of a bone and its mirror, over their mean"), 1000.0, 0,
       [](SolverSettings& s) -> double& { return s.quality.asymmetryCheckPercent; },
       [](SolverSettings& s) -> double& { return s.quality.asymmetryBadPercent; });
  pair("flaggedCheckPercent", "flaggedBadPercent", tr("Trial frames not posed (%)"),
       tr("Frames of a solved trial with too few markers seen to pose"), 100.0, 1,
       [](SolverSettings& s) -> double& { return s.quality.flaggedCheckPercent; },
       [](SolverSettings& s) -> double& { return s.quality.flaggedBadPercent; });
  layout->addWidget(qualityBox);
  layout->addStretch(1);
  refresh();
}

SolverSettingsPanel::~SolverSettingsPanel() = default;

void SolverSettingsPanel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::solverSettingsChanged, this, &SolverSettingsPanel::refresh);
    connect(document_, &QObject::destroyed, this, [this] {
      document_ = nullptr;
      refresh();
    });
  }
  refresh();
}

void SolverSettingsPanel::addDouble(QFormLayout* form, const char* name, const QString& label,
                                    const QString& tip, double minimum, double maximum,
                                    int decimals, std::function<double&(SolverSettings&)> value) {
  auto* box = new QDoubleSpinBox(this);
  box->setObjectName(QString::fromLatin1(name));
  box->setRange(minimum, maximum);
  box->setDecimals(decimals);
  box->setKeyboardTracking(false);
  box->setToolTip(tip);
  form->addRow(label, box);
  connect(
      box, qOverload<double>(&QDoubleSpinBox::valueChanged), this,
      [this, label, value](double v) { edit(label, [&](SolverSettings& s) { value(s) = v; }); });
  fields_.push_back({box, [box, value](const SolverSettings& settings) {
                       SolverSettings copy = settings;
                       box->setValue(value(copy));
                     }});
}

void SolverSettingsPanel::addInteger(QFormLayout* form, const char* name, const QString& label,
                                     const QString& tip, int minimum, int maximum,
                                     std::function<int&(SolverSettings&)> value) {
  auto* box = new QSpinBox(this);
  box->setObjectName(QString::fromLatin1(name));
  box->setRange(minimum, maximum);
  box->setKeyboardTracking(false);
  box->setToolTip(tip);
  form->addRow(label, box);
  connect(box, qOverload<int>(&QSpinBox::valueChanged), this,
          [this, label, value](int v) { edit(label, [&](SolverSettings& s) { value(s) = v; }); });
  fields_.push_back({box, [box, value](const SolverSettings& settings) {
                       SolverSettings copy = settings;
                       box->setValue(value(copy));
                     }});
}

void SolverSettingsPanel::addFlag(QFormLayout* form, const char* name, const QString& label,
                                  const QString& tip,
                                  std::function<void(SolverSettings&, bool)> set,
                                  std::function<bool(const SolverSettings&)> get) {
  auto* box = new QCheckBox(this);
  box->setObjectName(QString::fromLatin1(name));
  box->setToolTip(tip);
  form->addRow(label, box);
  connect(box, &QCheckBox::toggled, this,
          [this, label, set](bool on) { edit(label, [&](SolverSettings& s) { set(s, on); }); });
  fields_.push_back(
      {box, [box, get](const SolverSettings& settings) { box->setChecked(get(settings)); }});
}

void SolverSettingsPanel::addChoice(QFormLayout* form, const char* name, const QString& label,
                                    const QString& tip, const QStringList& items,
                                    std::function<void(SolverSettings&, int)> set,
                                    std::function<int(const SolverSettings&)> get) {
  auto* box = new QComboBox(this);
  box->setObjectName(QString::fromLatin1(name));
  box->addItems(items);
  box->setToolTip(tip);
  form->addRow(label, box);
  connect(
      box, qOverload<int>(&QComboBox::currentIndexChanged), this,
      [this, label, set](int index) { edit(label, [&](SolverSettings& s) { set(s, index); }); });
  fields_.push_back(
      {box, [box, get](const SolverSettings& settings) { box->setCurrentIndex(get(settings)); }});
}

void SolverSettingsPanel::edit(const QString& label,
                               const std::function<void(SolverSettings&)>& change) {
  if (!document_) return;
  SolverSettings after = document_->solverSettings();
  change(after);
  std::string why;
  if (!after.isValid(&why)) {
    emit message(tr("%1 not changed: %2").arg(label, QString::fromStdString(why)));
    refresh();
    return;
  }
  QString name = label;
  name.remove(QRegularExpression(QStringLiteral("\\s*\\(.*\\)$")));
  document_->undoStack()->push(
      new SolverSettingsEditCommand(document_, std::move(after), tr("Set %1").arg(name)));
}

void SolverSettingsPanel::refresh() {
  const SolverSettings settings = document_ ? document_->solverSettings() : SolverSettings{};
  for (const Field& field : fields_) {
    const QSignalBlocker blocker(field.editor);
    field.show(settings);
    field.editor->setEnabled(document_ && document_->hasTrial());
  }
}

}  // namespace skelfit::app
