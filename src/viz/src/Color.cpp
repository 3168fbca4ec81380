#include "skelfit/viz/Color.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace skelfit::viz {

namespace {

// Twelve hues that stay apart from each other and from the grey of unassigned markers on the
// dark background of the view. Consecutive entries differ strongly, because consecutive segment
// indices are neighbours in the skeleton tree.
constexpr std::array<Color, 12> kPalette = {{
    {0.90, 0.33, 0.29},  // red
    {0.30, 0.62, 0.95},  // blue
    {0.98, 0.73, 0.22},  // amber
    {0.55, 0.36, 0.90},  // violet
    {0.40, 0.80, 0.38},  // green
    {0.95, 0.45, 0.72},  // pink
    {0.22, 0.78, 0.77},  // teal
    {0.98, 0.55, 0.20},  // orange
    {0.70, 0.85, 0.30},  // lime
    {0.60, 0.45, 0.30},  // brown
    {0.55, 0.88, 0.98},  // sky
    {0.88, 0.62, 0.95},  // lilac
}};

}  // namespace

int paletteSize() { return static_cast<int>(kPalette.size()); }

Color segmentColor(int segmentIndex) {
  if (segmentIndex < 0) return unassignedColor();
  return kPalette[static_cast<size_t>(segmentIndex) % kPalette.size()];
}

Color unassignedColor() { return {0.62, 0.63, 0.65}; }

Color selectionColor() { return {1.0, 0.95, 0.35}; }

void toBytes(const Color& color, unsigned char bytes[3]) {
  const auto channel = [](double value) {
    return static_cast<unsigned char>(std::lround(std::clamp(value, 0.0, 1.0) * 255.0));
  };
  bytes[0] = channel(color.red);
  bytes[1] = channel(color.green);
  bytes[2] = channel(color.blue);
}

}  // namespace skelfit::viz
