#include "skelfit/app/view/LabelDisplay.h"

#include <QCoreApplication>
#include <QSettings>

#include "skelfit/core/MarkerSet.h"

namespace skelfit::app {

namespace {
const char* const kHidePrefixesKey = "lists/hideSubjectPrefixes";
}  // namespace

LabelDisplay::LabelDisplay(QObject* parent)
    : QObject(parent), hidesPrefixes_(QSettings().value(kHidePrefixesKey, false).toBool()) {}

LabelDisplay* LabelDisplay::instance() {
  static LabelDisplay* display = new LabelDisplay(QCoreApplication::instance());
  return display;
}

void LabelDisplay::setHidesSubjectPrefixes(bool hide) {
  if (hide == hidesPrefixes_) return;
  hidesPrefixes_ = hide;
  QSettings().setValue(kHidePrefixesKey, hide);
  emit changed();
}

QString LabelDisplay::label(const std::string& label) const {
  return QString::fromStdString(hidesPrefixes_ && !MarkerSet::isUnlabelled(label)
                                    ? MarkerSet::stripSubject(label)
                                    : label);
}

}  // namespace skelfit::app
