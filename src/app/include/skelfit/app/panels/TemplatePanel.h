#pragma once
// The skeleton template dock: the articulation tree and an editor of the selected articulation.

#include <QString>
#include <QWidget>
#include <string>

class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QLineEdit;
class QPushButton;
class QTableView;
class QTreeView;

namespace skelfit::app {

class Document;
class DofTableModel;
class TemplateTreeModel;

/// The template tree (TemplateTreeModel: rename in place, reparent by drag and drop) with buttons
/// to add a child, remove an articulation, load and save a template file; below it the selected
/// articulation's name, parent, rest translation, symmetric partner and DOFs (DofTableModel).
/// Every edit goes through the document's undo stack.
class TemplatePanel : public QWidget {
  Q_OBJECT

 public:
  explicit TemplatePanel(QWidget* parent = nullptr);
  ~TemplatePanel() override;

  void setDocument(Document* document);

  TemplateTreeModel* model() const { return model_; }
  DofTableModel* dofModel() const { return dofModel_; }
  QTreeView* view() const { return view_; }

  /// Selects an articulation by name (empty: none).
  void selectArticulation(const std::string& name);
  /// The selected articulation's name, or empty.
  const std::string& selectedArticulation() const { return selected_; }

  /// Replaces the template with a template file (an undoable edit). False and why (naming the
  /// file) when it cannot be read.
  bool loadTemplateFile(const QString& path, QString* why = nullptr);
  /// Writes the template to a file atomically. False and why when there is none or it fails.
  bool saveTemplateFile(const QString& path, QString* why = nullptr) const;

  /// Adds a child "<parent>_child<N>" under the selected articulation; removes the selected one.
  bool addChild();
  bool removeSelected();
  /// Sets the selected articulation's rest translation, rest rotation (degrees about the
  /// parent's X, then Y, then Z axes), symmetric partner (empty: none).
  bool setRestTranslation(double x, double y, double z);
  bool setRestRotation(double xDegrees, double yDegrees, double zDegrees);
  bool setSymmetricPartner(const QString& partner);

 signals:
  void message(const QString& text);

 private:
  void onTemplateChanged();
  void updateEditor();
  void chooseAndLoad();
  void chooseAndSave();
  void commitTranslation();
  void commitRotation();
  /// Pushes a template edit made by `edit` on the current template; reports a refusal.
  template <class Edit>
  bool pushEdit(const QString& text, Edit edit);

  Document* document_ = nullptr;
  TemplateTreeModel* model_ = nullptr;
  DofTableModel* dofModel_ = nullptr;
  QTreeView* view_ = nullptr;
  QTableView* dofView_ = nullptr;
  QLineEdit* name_ = nullptr;
  QLabel* parentLabel_ = nullptr;
  QDoubleSpinBox* translation_[3] = {nullptr, nullptr, nullptr};
  QDoubleSpinBox* rotation_[3] = {nullptr, nullptr, nullptr};  // degrees about X, Y, Z
  QComboBox* symmetric_ = nullptr;
  QPushButton* addButton_ = nullptr;
  QPushButton* removeButton_ = nullptr;
  QPushButton* addDofButton_ = nullptr;
  QPushButton* removeDofButton_ = nullptr;
  std::string selected_;
  int selectedIndex_ = -1;
};

}  // namespace skelfit::app
