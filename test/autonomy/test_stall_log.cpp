#include "vcm/app/stall_log.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace vcm::app {
namespace {

TEST(StallLog, KeepsOnlyGapsPastTheThresholdWithTheirStart) {
  StallLog log(75.0);
  log.note(1.0, 50.0);
  log.note(2.0, 75.0);  // at the threshold: not a stall
  log.note(3.0, 75.5);
  log.note(4.0, NAN);
  log.note(5.0, 400.0);
  ASSERT_EQ(log.total(), 2);
  ASSERT_EQ(log.kept().size(), 2u);
  EXPECT_DOUBLE_EQ(log.kept()[0].t_s, 3.0);
  EXPECT_DOUBLE_EQ(log.kept()[0].ms, 75.5);
  EXPECT_DOUBLE_EQ(log.kept()[1].t_s, 5.0);
  EXPECT_DOUBLE_EQ(log.kept()[1].ms, 400.0);
}

TEST(StallLog, CountsAllButKeepsTheFirstWithoutAllocating) {
  StallLog log(1.0);
  const Stall* storage = log.kept().data();
  const long n = static_cast<long>(StallLog::kMaxKept) + 10;
  for (long i = 0; i < n; ++i) log.note(static_cast<double>(i), 2.0);
  EXPECT_EQ(log.total(), n);
  EXPECT_EQ(log.kept().size(), StallLog::kMaxKept);
  EXPECT_EQ(log.kept().data(), storage) << "note() reallocated";
  EXPECT_DOUBLE_EQ(log.kept().back().t_s, static_cast<double>(StallLog::kMaxKept - 1));
}

TEST(StallLog, ThresholdMustBePositive) {
  EXPECT_THROW(StallLog(0.0), std::invalid_argument);
  EXPECT_THROW(StallLog(-1.0), std::invalid_argument);
  EXPECT_THROW(StallLog(NAN), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::app
