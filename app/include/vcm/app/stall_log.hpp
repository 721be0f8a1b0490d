// Loop gaps longer than a threshold, each with the time it began: what tells a stall of one
// process from a stall of the whole machine (both processes' gaps then end at the same instant on
// the shared steady clock), and which stall came before a hold.
#pragma once

#include <cstddef>
#include <vector>

namespace vcm::app {

struct Stall {
  double t_s = 0.0;  ///< when the gap began [s since the loop's clock origin]
  double ms = 0.0;   ///< its length [ms]
};

class StallLog {
 public:
  /// The first kMaxKept gaps are kept; all are counted.
  static constexpr std::size_t kMaxKept = 4096;

  /// Gaps longer than threshold_ms [ms] are stalls. Reserves its storage here: note() does not
  /// allocate. Throws std::invalid_argument unless threshold_ms > 0 and finite.
  explicit StallLog(double threshold_ms);

  /// A gap of `ms` [ms] that began at `t_s` [s].
  void note(double t_s, double ms) {
    if (!(ms > threshold_ms_)) return;
    ++total_;
    if (kept_.size() < kMaxKept) kept_.push_back({t_s, ms});
  }

  double threshold_ms() const { return threshold_ms_; }
  long total() const { return total_; }
  const std::vector<Stall>& kept() const { return kept_; }

 private:
  double threshold_ms_;
  long total_ = 0;
  std::vector<Stall> kept_;
};

}  // namespace vcm::app
