#pragma once
// How the studio's lists show marker labels: with or without the subject prefix of Vicon-style
// labels ("Bastia:LFHD" or "LFHD"). A preference of the program (View > Hide Subject Prefixes,
// kept in the settings), not of the document: the document and the files keep the full labels.

#include <QObject>
#include <QString>
#include <string>

namespace skelfit::app {

class LabelDisplay : public QObject {
  Q_OBJECT

 public:
  /// The program's one instance (created on first use, with the saved preference).
  static LabelDisplay* instance();

  bool hidesSubjectPrefixes() const { return hidesPrefixes_; }
  /// Changes the preference (saved in the settings); emits changed() when it changed.
  void setHidesSubjectPrefixes(bool hide);

  /// A label as the lists show it.
  QString label(const std::string& label) const;

 signals:
  void changed();

 private:
  explicit LabelDisplay(QObject* parent = nullptr);
  bool hidesPrefixes_ = false;
};

}  // namespace skelfit::app
