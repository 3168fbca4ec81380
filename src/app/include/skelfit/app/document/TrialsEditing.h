#pragma once
// Undoable edits of a document's session trials: adding trial files, removing a trial, relinking
// a trial whose file moved. Each is a SessionTrialsEditCommand holding the list before and after
// the edit. A solve recorded in between (Document::setSessionTrialSolve) is not an edit and
// survives undo and redo: applying a list keeps the current solve state of every trial whose id
// and file digest are unchanged.

#include <QString>
#include <QStringList>
#include <memory>
#include <string>
#include <vector>

#include "skelfit/app/document/DocumentCommands.h"
#include "skelfit/core/Project.h"

namespace skelfit::app {

/// Replaces the document's session trials.
class SessionTrialsEditCommand : public DocumentValueCommand<std::vector<SessionTrial>> {
 public:
  /// `before` is the document's list now.
  SessionTrialsEditCommand(Document* document, std::vector<SessionTrial> after, const QString& text,
                           QUndoCommand* parent = nullptr);

 protected:
  void apply(const std::vector<SessionTrial>& value) override;
};

/// The command adding trial files (ids from their names, made unique; name: the file's stem).
/// Null and `why` ("FILE: already in the project as \"walk\"", "FILE: cannot read it: ...") when a
/// file cannot be added; nothing is added then.
std::unique_ptr<QUndoCommand> makeAddTrialsCommand(Document* document, const QStringList& files,
                                                   QString* why);

/// The command removing a session trial; null for an unknown id.
std::unique_ptr<QUndoCommand> makeRemoveTrialCommand(Document* document, const std::string& id);

/// The command pointing a session trial at another file (its digest and size recomputed). Null
/// and `why` for an unknown id, an unreadable file or a file another trial already uses.
std::unique_ptr<QUndoCommand> makeRelinkTrialCommand(Document* document, const std::string& id,
                                                     const QString& file, QString* why);

}  // namespace skelfit::app
