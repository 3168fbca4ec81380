#pragma once
// Colours shared by the 3D view and the Qt widgets, so a marker looks the same everywhere.

#include <QColor>

#include "skelfit/viz/Color.h"

namespace skelfit::app {

class Document;

/// The colour a marker is drawn in: its segment's colour, or grey when unassigned.
viz::Color markerColor(const Document& document, int marker);

/// The colour of a marker by rigid set: the colour of the partition's set it belongs to (the
/// set index picks the palette entry), sharedSetColor() when it belongs to several, grey when to
/// none.
viz::Color rigidSetColor(const Document& document, int marker);
/// Markers that belong to several rigid sets (white).
viz::Color sharedSetColor();

/// Converts a viz colour to a QColor.
QColor toQColor(const viz::Color& color);

}  // namespace skelfit::app
