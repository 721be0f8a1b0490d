#include "vcm/app/stats.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "vcm/sim/random.hpp"

namespace vcm::app {
namespace {

double quantile_sorted(const std::vector<double>& v, double q) {
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

}  // namespace

Interval bootstrap_mean_ci(const std::vector<double>& values, double level, int resamples,
                           uint64_t seed) {
  if (values.empty()) throw std::invalid_argument("bootstrap_mean_ci: no values");
  if (resamples < 100) throw std::invalid_argument("bootstrap_mean_ci: resamples must be >= 100");
  if (!(level > 0.0 && level < 1.0)) {
    throw std::invalid_argument("bootstrap_mean_ci: level must be in (0, 1)");
  }
  sim::Rng rng(seed);
  const size_t n = values.size();
  std::vector<double> means(static_cast<size_t>(resamples));
  for (int r = 0; r < resamples; ++r) {
    double sum = 0.0;
    for (size_t k = 0; k < n; ++k) {
      sum += values[static_cast<size_t>(rng.next_u64() % n)];
    }
    means[static_cast<size_t>(r)] = sum / static_cast<double>(n);
  }
  std::sort(means.begin(), means.end());
  return {quantile_sorted(means, 0.5 * (1.0 - level)), quantile_sorted(means, 0.5 * (1.0 + level))};
}

PairedComparison compare_paired(const std::vector<double>& a, const std::vector<double>& b,
                                Better better) {
  if (a.size() != b.size()) throw std::invalid_argument("compare_paired: sizes differ");
  if (a.empty()) throw std::invalid_argument("compare_paired: no pairs");
  PairedComparison c;
  c.n = a.size();
  std::vector<double> d(a.size());
  size_t wins = 0, ties = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    d[i] = b[i] - a[i];
    c.mean_a += a[i];
    c.mean_b += b[i];
    if (b[i] == a[i]) {
      ++ties;
    } else if (better == Better::kLower ? b[i] < a[i] : b[i] > a[i]) {
      ++wins;
    }
  }
  const double n = static_cast<double>(c.n);
  c.mean_a /= n;
  c.mean_b /= n;
  c.mean_diff = c.mean_b - c.mean_a;
  c.ci = bootstrap_mean_ci(d);
  c.win_rate = static_cast<double>(wins) / n;
  c.tie_rate = static_cast<double>(ties) / n;
  return c;
}

}  // namespace vcm::app
