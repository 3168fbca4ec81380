#include "skelfit/app/view/SceneColors.h"

#include "skelfit/app/document/Document.h"

namespace skelfit::app {

viz::Color markerColor(const Document& document, int marker) {
  return viz::segmentColor(document.segmentOfMarker(marker));
}

viz::Color rigidSetColor(const Document& document, int marker) {
  const std::vector<int> sets = document.rigidSetsOfMarker(marker);
  if (sets.size() > 1) return sharedSetColor();
  return viz::segmentColor(sets.empty() ? -1 : sets.front());
}

viz::Color sharedSetColor() { return {1.0, 1.0, 1.0}; }

QColor toQColor(const viz::Color& color) {
  return QColor::fromRgbF(color.red, color.green, color.blue);
}

}  // namespace skelfit::app
