#pragma once
// Undo commands for every edit of a Document. Each command holds the value before and after the
// edit of one part of the document (the template, the marker set, the partition, the manual
// associations) and sets one or the other, so undo restores exactly what was there. An edit that
// changes several parts (renaming a segment renames it in the marker set and the partition too)
// is a parent command with one child per part.

#include <QString>
#include <QUndoCommand>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "skelfit/core/MarkerSet.h"
#include "skelfit/core/Project.h"
#include "skelfit/core/SkeletonTemplate.h"

namespace skelfit::app {

class Document;

/// Swaps one part of a document between two values; subclasses say which part.
template <class Value>
class DocumentValueCommand : public QUndoCommand {
 public:
  DocumentValueCommand(Document* document, Value before, Value after, const QString& text,
                       QUndoCommand* parent = nullptr)
      : QUndoCommand(text, parent),
        document_(document),
        before_(std::move(before)),
        after_(std::move(after)) {}

  void undo() override { apply(before_); }
  void redo() override { apply(after_); }

  const Value& before() const { return before_; }
  const Value& after() const { return after_; }

 protected:
  virtual void apply(const Value& value) = 0;

  Document* document_;
  Value before_;
  Value after_;
};

/// An edit of the skeleton template (add, remove, rename, reparent, DOFs, rest offsets,
/// symmetric pairs, a template file loaded).
class TemplateEditCommand : public DocumentValueCommand<std::optional<SkeletonTemplate>> {
 public:
  /// `before` is the document's template now.
  TemplateEditCommand(Document* document, std::optional<SkeletonTemplate> after,
                      const QString& text, QUndoCommand* parent = nullptr);

 protected:
  void apply(const std::optional<SkeletonTemplate>& value) override;
};

/// An edit of the marker set (its entries follow a renamed segment).
class MarkerSetEditCommand : public DocumentValueCommand<std::optional<MarkerSet>> {
 public:
  MarkerSetEditCommand(Document* document, std::optional<MarkerSet> after, const QString& text,
                       QUndoCommand* parent = nullptr);

 protected:
  void apply(const std::optional<MarkerSet>& value) override;
};

/// An edit of the partition: threshold, spread kind, expected set count, set membership, the
/// segment a set is associated with.
///
/// Threshold changes made while dragging the theta slider merge into one command per drag: give
/// them the same non-zero `gesture` number.
class PartitionEditCommand : public DocumentValueCommand<PartitionRecord> {
 public:
  static constexpr int kThresholdDragId = 0x5f17;

  PartitionEditCommand(Document* document, PartitionRecord after, const QString& text,
                       int gesture = 0, QUndoCommand* parent = nullptr);

  int id() const override { return gesture_ != 0 ? kThresholdDragId : -1; }
  bool mergeWith(const QUndoCommand* other) override;

 protected:
  void apply(const PartitionRecord& value) override;

 private:
  int gesture_ = 0;
};

/// An edit of the manual marker associations (attachment weights, noisy flags, segments).
class AssociationsEditCommand : public DocumentValueCommand<std::vector<MarkerAssociation>> {
 public:
  AssociationsEditCommand(Document* document, std::vector<MarkerAssociation> after,
                          const QString& text, QUndoCommand* parent = nullptr);

 protected:
  void apply(const std::vector<MarkerAssociation>& value) override;
};

/// A template edit that also renames a segment (`from` to `to`) wherever the document names it:
/// the marker set's entries, the partition's set associations and the manual associations. When
/// `to` is empty (the segment was removed), the partition's sets and the manual associations
/// that named it lose their segment; the marker set keeps its entries (they become unassigned).
/// Parts that do not name the segment get no child command.
std::unique_ptr<QUndoCommand> makeSegmentEditCommand(Document* document, SkeletonTemplate after,
                                                     const std::vector<std::string>& from,
                                                     const std::string& to, const QString& text);

/// The associations with one marker's entry (label without subject prefix) changed by `edit`;
/// a new entry starts from the marker's current segment name.
std::vector<MarkerAssociation> associationsWith(
    const Document& document, int marker, const std::function<void(MarkerAssociation*)>& edit);

/// Replaces the template, marker set, partition, associations and solver settings with those of
/// a project (an autosaved one being restored), as one command. Throws InputError when the
/// project's solver settings are not valid.
std::unique_ptr<QUndoCommand> makeRestoreCommand(Document* document, const Project& project,
                                                 const QString& text);

}  // namespace skelfit::app
