#include "skelfit/app/document/DocumentCommands.h"

#include <algorithm>

#include "skelfit/app/document/Document.h"
#include "skelfit/app/document/SolverSettings.h"

namespace skelfit::app {

TemplateEditCommand::TemplateEditCommand(Document* document, std::optional<SkeletonTemplate> after,
                                         const QString& text, QUndoCommand* parent)
    : DocumentValueCommand(document, document->skeletonTemplate(), std::move(after), text, parent) {
}

void TemplateEditCommand::apply(const std::optional<SkeletonTemplate>& value) {
  document_->setSkeletonTemplate(value);
}

MarkerSetEditCommand::MarkerSetEditCommand(Document* document, std::optional<MarkerSet> after,
                                           const QString& text, QUndoCommand* parent)
    : DocumentValueCommand(document, document->markerSet(), std::move(after), text, parent) {}

void MarkerSetEditCommand::apply(const std::optional<MarkerSet>& value) {
  document_->setMarkerSet(value);
}

PartitionEditCommand::PartitionEditCommand(Document* document, PartitionRecord after,
                                           const QString& text, int gesture, QUndoCommand* parent)
    : DocumentValueCommand(document, document->partition(), std::move(after), text, parent),
      gesture_(gesture) {}

bool PartitionEditCommand::mergeWith(const QUndoCommand* other) {
  const auto* next = dynamic_cast<const PartitionEditCommand*>(other);
  if (!next || next->gesture_ != gesture_ || gesture_ == 0) return false;
  after_ = next->after_;
  setText(next->text());
  return true;
}

void PartitionEditCommand::apply(const PartitionRecord& value) { document_->setPartition(value); }

AssociationsEditCommand::AssociationsEditCommand(Document* document,
                                                 std::vector<MarkerAssociation> after,
                                                 const QString& text, QUndoCommand* parent)
    : DocumentValueCommand(document, document->associations(), std::move(after), text, parent) {}

void AssociationsEditCommand::apply(const std::vector<MarkerAssociation>& value) {
  document_->setAssociations(value);
}

std::unique_ptr<QUndoCommand> makeSegmentEditCommand(Document* document, SkeletonTemplate after,
                                                     const std::vector<std::string>& from,
                                                     const std::string& to, const QString& text) {
  auto named = [&from](const std::string& segment) {
    return std::find(from.begin(), from.end(), segment) != from.end();
  };
  auto command = std::make_unique<QUndoCommand>(text);
  new TemplateEditCommand(document, std::move(after), text, command.get());

  if (!to.empty() && document->markerSet()) {
    const MarkerSet& old = *document->markerSet();
    const bool mentions = std::any_of(old.entries().begin(), old.entries().end(),
                                      [&](const MarkerSetEntry& e) { return named(e.segment); });
    if (mentions) {
      MarkerSet renamed;
      renamed.setName(old.name());
      renamed.setTemplateName(old.templateName());
      renamed.setDescription(old.description());
      for (MarkerSetEntry entry : old.entries()) {
        if (named(entry.segment)) entry.segment = to;
        renamed.addEntry(std::move(entry));
      }
      new MarkerSetEditCommand(document, std::move(renamed), text, command.get());
    }
  }

  PartitionRecord partition = document->partition();
  bool partitionNames = false;
  for (RigidSetRecord& set : partition.sets) {
    if (!named(set.segment)) continue;
    set.segment = to;
    partitionNames = true;
  }
  if (partitionNames)
    new PartitionEditCommand(document, std::move(partition), text, 0, command.get());

  std::vector<MarkerAssociation> associations = document->associations();
  bool associationsName = false;
  for (MarkerAssociation& association : associations) {
    if (!named(association.segment)) continue;
    association.segment = to;
    associationsName = true;
  }
  if (associationsName) {
    new AssociationsEditCommand(document, std::move(associations), text, command.get());
  }
  return command;
}

std::vector<MarkerAssociation> associationsWith(
    const Document& document, int marker, const std::function<void(MarkerAssociation*)>& edit) {
  std::vector<MarkerAssociation> associations = document.associations();
  if (!document.hasTrial() || marker < 0 || marker >= document.trial()->markerCount()) {
    return associations;
  }
  const std::string label =
      MarkerSet::stripSubject(document.trial()->labels()[static_cast<size_t>(marker)]);
  auto found = std::find_if(associations.begin(), associations.end(),
                            [&label](const MarkerAssociation& a) { return a.label == label; });
  if (found == associations.end()) {
    MarkerAssociation association;
    association.label = label;
    association.segment = document.segmentNameOfMarker(marker).toStdString();
    associations.push_back(std::move(association));
    found = associations.end() - 1;
  }
  edit(&*found);
  return associations;
}

std::unique_ptr<QUndoCommand> makeRestoreCommand(Document* document, const Project& project,
                                                 const QString& text) {
  auto command = std::make_unique<QUndoCommand>(text);
  std::optional<SkeletonTemplate> skeleton;
  if (project.skeletonTemplate) skeleton = project.skeletonTemplate->value;
  std::optional<MarkerSet> markerSet;
  if (project.markerSet) markerSet = project.markerSet->value;
  new TemplateEditCommand(document, std::move(skeleton), text, command.get());
  new MarkerSetEditCommand(document, std::move(markerSet), text, command.get());
  new PartitionEditCommand(document, project.partition, text, 0, command.get());
  new AssociationsEditCommand(document, project.associations, text, command.get());
  new SolverSettingsEditCommand(document, solverSettingsOf(project), text, command.get());
  return command;
}

}  // namespace skelfit::app
