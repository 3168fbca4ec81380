#include "skelfit/app/document/RecentFiles.h"

#include <QFileInfo>
#include <QSettings>

namespace skelfit::app {

namespace {
const char* const kKey = "recentFiles";

QString normalized(const QString& path) { return QFileInfo(path).absoluteFilePath(); }
}  // namespace

QStringList RecentFiles::list() { return QSettings().value(kKey).toStringList(); }

void RecentFiles::add(const QString& path) {
  const QString file = normalized(path);
  QStringList files = list();
  files.removeAll(file);
  files.prepend(file);
  while (files.size() > kMaximum) files.removeLast();
  QSettings().setValue(kKey, files);
}

void RecentFiles::remove(const QString& path) {
  QStringList files = list();
  if (files.removeAll(normalized(path)) > 0) QSettings().setValue(kKey, files);
}

void RecentFiles::clear() { QSettings().remove(kKey); }

}  // namespace skelfit::app
