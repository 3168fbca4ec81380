#pragma once
// Colours of the studio's 3D scene: one per skeleton segment, and the fixed ones for unassigned
// markers, selection and the lab frame.

namespace skelfit::viz {

/// An RGB colour with components in [0, 1].
struct Color {
  double red = 0.0;
  double green = 0.0;
  double blue = 0.0;

  friend bool operator==(const Color&, const Color&) = default;
};

/// A colour for the segment with this index (a template articulation index). Neighbouring
/// indices get clearly different hues; the palette repeats after paletteSize() segments.
/// Negative indices give unassignedColor().
Color segmentColor(int segmentIndex);

/// Number of distinct colours segmentColor() cycles through.
int paletteSize();

/// Markers that no marker-set entry claims.
Color unassignedColor();

/// Highlight of the selected marker and its trajectory.
Color selectionColor();

/// The colour as 8-bit channels (rounded), for image comparisons.
void toBytes(const Color& color, unsigned char bytes[3]);

}  // namespace skelfit::viz
