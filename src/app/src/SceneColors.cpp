#include "skelfit/app/SceneColors.h"

#include "skelfit/app/Document.h"

namespace skelfit::app {

viz::Color markerColor(const Document& document, int marker) {
  return viz::segmentColor(document.segmentOfMarker(marker));
}

QColor toQColor(const viz::Color& color) {
  return QColor::fromRgbF(color.red, color.green, color.blue);
}

}  // namespace skelfit::app
