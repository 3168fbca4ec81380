#include "skelfit/app/models/TrialsModel.h"

#include <QBrush>
#include <QFileInfo>
#include <cmath>
#include <filesystem>

#include "skelfit/app/document/Document.h"

namespace skelfit::app {

namespace {

QString fileStatusText(TrialStatus status) {
  switch (status) {
    case TrialStatus::kOk:
      return {};
    case TrialStatus::kMissing:
      return TrialsModel::tr("missing");
    case TrialStatus::kMoved:
      return TrialsModel::tr("moved");
    case TrialStatus::kChanged:
      return TrialsModel::tr("changed");
  }
  return {};
}

}  // namespace

TrialsModel::TrialsModel(QObject* parent) : QAbstractTableModel(parent) {}
TrialsModel::~TrialsModel() = default;

void TrialsModel::setDocument(Document* document) {
  if (document_) disconnect(document_, nullptr, this, nullptr);
  document_ = document;
  if (document_) {
    connect(document_, &Document::sessionTrialsChanged, this, &TrialsModel::onTrialsChanged);
    connect(document_, &Document::resultsChanged, this, &TrialsModel::onStatesChanged);
    connect(document_, &Document::projectChanged, this, &TrialsModel::refresh);
    connect(document_, &Document::solverSettingsChanged, this, &TrialsModel::onStatesChanged);
    connect(document_, &Document::trialChanged, this, [this] {
      // Another gym: the figures of this session's solves belong to the previous one.
      if (document_->viewedSessionTrial().empty() && !figures_.empty() &&
          document_->gymTrialPath() != figuresGym_) {
        figures_.clear();
        onStatesChanged();
      }
    });
  }
  refresh();
}

QString TrialsModel::stateText(TrialState state) {
  switch (state) {
    case TrialState::kNotSolved:
      return tr("not solved");
    case TrialState::kSolved:
      return tr("solved");
    case TrialState::kFailed:
      return tr("failed");
    case TrialState::kStale:
      return tr("stale");
  }
  return {};
}

void TrialsModel::refresh() {
  beginResetModel();
  trials_ = document_ ? document_->sessionTrials() : std::vector<SessionTrial>{};
  states_.clear();
  checks_.clear();
  const std::filesystem::path searchDirectory =
      document_ && !document_->projectPath().isEmpty()
          ? std::filesystem::path(QFileInfo(document_->projectPath()).absolutePath().toStdString())
          : std::filesystem::path();
  for (const SessionTrial& trial : trials_) {
    states_.push_back(document_->sessionTrialState(trial));
    checks_.push_back(checkTrial(trial.id, trial.file, searchDirectory));
  }
  endResetModel();
}

void TrialsModel::onTrialsChanged() {
  // Only the solve states changed: keep the rows (and the view's selection), check no file.
  const std::vector<SessionTrial>& now = document_->sessionTrials();
  bool sameFiles = now.size() == trials_.size();
  for (size_t i = 0; sameFiles && i < now.size(); ++i) {
    sameFiles = now[i].id == trials_[i].id && now[i].name == trials_[i].name &&
                now[i].file.path == trials_[i].file.path &&
                now[i].file.sha256 == trials_[i].file.sha256;
  }
  if (!sameFiles) {
    refresh();
    return;
  }
  trials_ = now;
  onStatesChanged();
}

void TrialsModel::onStatesChanged() {
  if (trials_.empty()) return;
  for (size_t i = 0; i < trials_.size(); ++i) {
    states_[i] = document_->sessionTrialState(trials_[i]);
  }
  emit dataChanged(index(0, 0), index(rowCount() - 1, kColumnCount - 1));
}

int TrialsModel::rowCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : static_cast<int>(trials_.size());
}

int TrialsModel::columnCount(const QModelIndex& parent) const {
  return parent.isValid() ? 0 : kColumnCount;
}

QVariant TrialsModel::data(const QModelIndex& index, int role) const {
  if (!checkIndex(index, CheckIndexOption::IndexIsValid | CheckIndexOption::ParentIsInvalid)) {
    return {};
  }
  const SessionTrial& trial = trials_[index.row()];
  const TrialState state = states_[index.row()];
  const TrialCheck& check = checks_[index.row()];
  const std::optional<QualityAssessment> quality = qualityOf(index.row());
  const auto figures = figures_.find(trial.id);
  switch (role) {
    case kQualityRole:
      return quality ? QVariant(static_cast<int>(quality->quality)) : QVariant();
    case Qt::ForegroundRole:
      if (index.column() == kStateColumn && quality && quality->quality != Quality::kGood) {
        return QBrush(qualityColor(quality->quality));
      }
      return {};
    case Qt::TextAlignmentRole:
      if (index.column() == kRmsColumn) return int(Qt::AlignRight | Qt::AlignVCenter);
      return {};
    case kIdRole:
      return QString::fromStdString(trial.id);
    case kStateRole:
      return static_cast<int>(state);
    case kFileStatusRole:
      return static_cast<int>(check.status);
    case Qt::DisplayRole:
      switch (index.column()) {
        case kNameColumn:
          return QString::fromStdString(trial.name);
        case kStateColumn:
          return quality ? tr("%1 \u2014 %2").arg(stateText(state), quality->word())
                         : stateText(state);
        case kRmsColumn:
          if (state == TrialState::kSolved && figures != figures_.end() &&
              std::isfinite(figures->second.rmsMm)) {
            return QString::number(figures->second.rmsMm, 'f', 2);
          }
          return {};
        case kFileColumn: {
          const QString path = QString::fromStdString(trial.file.path.string());
          const QString status = fileStatusText(check.status);
          return status.isEmpty() ? path : tr("%1 (%2)").arg(path, status);
        }
      }
      return {};
    case Qt::ToolTipRole:
      switch (index.column()) {
        case kNameColumn:
          return QString::fromStdString(trial.id);
        case kStateColumn:
          if (state == TrialState::kFailed) return QString::fromStdString(trial.solve.message);
          if (state == TrialState::kStale) {
            return tr("Solved with another skeleton than the current fit: solve it again");
          }
          if (quality) return quality->toolTip();
          return {};
        case kRmsColumn:
          return tr("Marker residual RMS of the solve in this session, mm");
        case kFileColumn:
          return QString::fromStdString(check.message.empty() ? trial.file.path.string()
                                                              : check.message);
      }
      return {};
  }
  return {};
}

QVariant TrialsModel::headerData(int section, Qt::Orientation orientation, int role) const {
  if (orientation != Qt::Horizontal || role != Qt::DisplayRole) return {};
  switch (section) {
    case kNameColumn:
      return tr("Trial");
    case kStateColumn:
      return tr("State");
    case kRmsColumn:
      return tr("RMS (mm)");
    case kFileColumn:
      return tr("File");
  }
  return {};
}

int TrialsModel::rowOf(const std::string& id) const {
  for (size_t i = 0; i < trials_.size(); ++i) {
    if (trials_[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

std::string TrialsModel::idOf(int row) const {
  return row >= 0 && row < rowCount() ? trials_[row].id : std::string();
}

void TrialsModel::setSolveFigures(const std::string& id, double rmsMm, int flaggedFrames,
                                  int frames) {
  if (document_) figuresGym_ = document_->gymTrialPath();
  figures_[id] = SolveFigures{rmsMm, flaggedFrames, frames};
  const int row = rowOf(id);
  if (row >= 0) emit dataChanged(index(row, 0), index(row, kColumnCount - 1));
}

std::optional<QualityAssessment> TrialsModel::qualityOf(int row) const {
  if (!document_ || row < 0 || row >= rowCount() || states_[row] != TrialState::kSolved) {
    return std::nullopt;
  }
  const auto found = figures_.find(trials_[row].id);
  if (found == figures_.end()) return std::nullopt;
  return assessTrialSolve(found->second.rmsMm, found->second.flaggedFrames,
                          found->second.frames, document_->solverSettings().quality);
}

const TrialCheck* TrialsModel::checkOf(int row) const {
  return row >= 0 && row < rowCount() ? &checks_[row] : nullptr;
}

}  // namespace skelfit::app
