// The q-quantile (0..1) of a sample, by nth_element on a copy: the latency
// summaries the services log at exit.  0 for an empty sample.
#ifndef COMMON_QUANTILE_H_
#define COMMON_QUANTILE_H_

#include <algorithm>
#include <cstddef>
#include <vector>

namespace tag {

template <typename T>
double Quantile(std::vector<T> values, double q) {
  if (values.empty()) return 0.0;
  const size_t i = std::min(values.size() - 1, static_cast<size_t>(q * values.size()));
  std::nth_element(values.begin(), values.begin() + i, values.end());
  return static_cast<double>(values[i]);
}

}  // namespace tag

#endif  // COMMON_QUANTILE_H_
