#pragma once
// Small statistics of value lists shared by the solver and the fit's quality judgement.

#include <vector>

namespace skelfit {

/// The median of `values` (the mean of the two middle ones for an even count); NaN when empty.
double median(std::vector<double> values);

}  // namespace skelfit
