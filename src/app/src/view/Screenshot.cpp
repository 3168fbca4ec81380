#include "skelfit/app/view/Screenshot.h"

#include <QPixmap>
#include <QWidget>
#include <algorithm>
#include <unordered_set>

namespace skelfit::app {

RegionContent measureRegion(const QImage& image, const QRect& region) {
  RegionContent content;
  const QRect area = region.intersected(image.rect());
  if (area.isEmpty()) return content;
  const QImage rgb = image.convertToFormat(QImage::Format_RGB32);
  std::unordered_set<QRgb> colors;
  int black = 0;
  for (int y = area.top(); y <= area.bottom(); ++y) {
    const auto* line = reinterpret_cast<const QRgb*>(rgb.constScanLine(y));
    for (int x = area.left(); x <= area.right(); ++x) {
      const QRgb pixel = line[x];
      if (qRed(pixel) < 8 && qGreen(pixel) < 8 && qBlue(pixel) < 8) ++black;
      if (colors.size() < 4096) colors.insert(pixel & 0xffffff);
    }
  }
  content.pixels = area.width() * area.height();
  content.distinctColors = static_cast<int>(colors.size());
  content.blackShare = static_cast<double>(black) / content.pixels;
  return content;
}

bool looksRendered(const QImage& image, const QRect& region, QString* why) {
  const RegionContent content = measureRegion(image, region);
  QString reason;
  if (content.pixels == 0) {
    reason = QStringLiteral("the 3D view has no area in the picture");
  } else if (content.blackShare > 0.9) {
    reason = QStringLiteral("the 3D view is black (%1% of its pixels)")
                 .arg(100.0 * content.blackShare, 0, 'f', 0);
  } else if (content.distinctColors < 16) {
    // The background gradient alone has dozens of shades; a flat fill means nothing was drawn.
    reason = QStringLiteral("the 3D view is a flat fill (%1 colours)").arg(content.distinctColors);
  }
  if (why) *why = reason;
  return reason.isEmpty();
}

QImage captureWindow(QWidget* window) { return window->grab().toImage(); }

QRect regionInWindow(const QWidget* child, const QImage& capture) {
  const QWidget* window = child->window();
  const QPoint origin = child->mapTo(window, QPoint(0, 0));
  const double ratio = capture.devicePixelRatio();
  return QRect(static_cast<int>(origin.x() * ratio), static_cast<int>(origin.y() * ratio),
               static_cast<int>(child->width() * ratio), static_cast<int>(child->height() * ratio));
}

}  // namespace skelfit::app
