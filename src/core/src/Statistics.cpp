#include "skelfit/core/Statistics.h"

#include <algorithm>
#include <limits>

namespace skelfit {

double median(std::vector<double> values) {
  if (values.empty()) return std::numeric_limits<double>::quiet_NaN();
  const size_t middle = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + middle, values.end());
  double m = values[middle];
  if (values.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(values.begin(), values.begin() + middle));
  }
  return m;
}

}  // namespace skelfit
