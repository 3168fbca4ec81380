#pragma once
// The list of recently opened files, kept in the application's QSettings.

#include <QStringList>

namespace skelfit::app {

/// Recently opened files, most recent first, stored under "recentFiles" in QSettings (so the
/// organisation and application names of the QCoreApplication decide where).
class RecentFiles {
 public:
  /// At most this many files are kept.
  static constexpr int kMaximum = 10;

  /// The stored list (absolute paths, most recent first).
  static QStringList list();
  /// Puts a file at the top (as an absolute path), dropping duplicates and the oldest.
  static void add(const QString& path);
  /// Forgets a file (after it failed to open, for example).
  static void remove(const QString& path);
  static void clear();
};

}  // namespace skelfit::app
