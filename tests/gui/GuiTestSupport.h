#pragma once
// Helpers shared by the studio's GUI tests.

#include <QColor>
#include <QDir>
#include <QImage>
#include <QRect>
#include <QString>
#include <algorithm>
#include <array>
#include <cstdlib>

#include "skelfit/viz/Color.h"

namespace skelfit::test {

/// A fresh, empty directory for one test under the build tree (kept afterwards for inspection).
inline QString guiScratchDirectory(const QString& name) {
  QDir directory(QStringLiteral(SKELFIT_GUI_SCRATCH_DIR) + QLatin1Char('/') + name);
  directory.removeRecursively();
  directory.mkpath(QStringLiteral("."));
  return directory.absolutePath();
}

/// Pixels of a region whose hue and saturation are those of one of the segment colours, per
/// palette entry. Shading darkens a colour but keeps its hue; the grey UI, the dark background,
/// the grey grid, white labels and the pure red, green and blue lab axes are not counted.
inline std::array<int, 12> segmentColouredPixels(const QImage& image, const QRect& region) {
  std::array<int, 12> counts{};
  std::array<QColor, 12> palette;
  for (int i = 0; i < 12; ++i) {
    const skelfit::viz::Color c = skelfit::viz::segmentColor(i);
    palette[i] = QColor::fromRgbF(c.red, c.green, c.blue);
  }
  const QRect area = region.intersected(image.rect());
  for (int y = area.top(); y <= area.bottom(); ++y) {
    for (int x = area.left(); x <= area.right(); ++x) {
      const QColor pixel = image.pixelColor(x, y);
      if (pixel.hsvSaturation() < 90 || pixel.value() < 60) continue;
      int best = -1;
      int bestDistance = 1 << 30;
      for (int i = 0; i < 12; ++i) {
        int hue = std::abs(pixel.hsvHue() - palette[i].hsvHue());
        hue = std::min(hue, 360 - hue);
        const int saturation = std::abs(pixel.hsvSaturation() - palette[i].hsvSaturation());
        const int distance = 4 * hue + saturation;
        if (hue <= 8 && saturation <= 70 && distance < bestDistance) {
          best = i;
          bestDistance = distance;
        }
      }
      if (best >= 0) ++counts[best];
    }
  }
  return counts;
}

}  // namespace skelfit::test
