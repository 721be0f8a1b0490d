// Statistics for A/B trials: paired comparisons of two controllers on the same scenarios and
// seeds (mean difference, percentile bootstrap confidence interval, win rate).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace vcm::app {

/// Percentile bootstrap interval of the mean of `values`: `resamples` resamples with
/// replacement drawn from a fixed-seed generator (deterministic), interval [(1-level)/2,
/// (1+level)/2]. Throws std::invalid_argument on empty values, resamples < 100 or a level outside
/// (0, 1).
struct Interval {
  double lo = 0.0;
  double hi = 0.0;
};
Interval bootstrap_mean_ci(const std::vector<double>& values, double level = 0.95,
                           int resamples = 10000, uint64_t seed = 12345);

/// Which way is better for a metric.
enum class Better { kLower, kHigher };

/// Paired comparison of B against A on matched pairs (a[i], b[i]).
struct PairedComparison {
  size_t n = 0;  ///< pairs
  double mean_a = 0.0;
  double mean_b = 0.0;
  double mean_diff = 0.0;  ///< mean of b - a
  Interval ci;             ///< 95 % bootstrap interval of mean_diff
  double win_rate = 0.0;   ///< share of pairs where B is strictly better than A
  double tie_rate = 0.0;   ///< share of pairs with equal values
};

/// Throws std::invalid_argument when the sizes differ or there are no pairs.
PairedComparison compare_paired(const std::vector<double>& a, const std::vector<double>& b,
                                Better better);

}  // namespace vcm::app
