#pragma once
// Capturing the main window, 3D view included, and telling a rendered view from a blank one.

#include <QImage>
#include <QRect>
#include <QString>

class QWidget;

namespace skelfit::app {

/// Counts that tell whether a region of an image shows a rendered scene.
struct RegionContent {
  int pixels = 0;
  /// Number of distinct colours (capped at 4096).
  int distinctColors = 0;
  /// Share of pixels that are black or nearly so (all channels below 8).
  double blackShare = 0.0;
};

/// Measures a region of an image (clipped to the image).
RegionContent measureRegion(const QImage& image, const QRect& region);

/// True when a region looks like a rendered 3D scene rather than an empty, black or flat fill;
/// otherwise false and why.
bool looksRendered(const QImage& image, const QRect& region, QString* why);

/// Grabs a top-level window with its OpenGL children composited in.
QImage captureWindow(QWidget* window);

/// Where a child widget lies in its window's capture (device pixels).
QRect regionInWindow(const QWidget* child, const QImage& capture);

}  // namespace skelfit::app
