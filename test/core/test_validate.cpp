#include "vcm/core/validate.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace vcm::check {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(Validate, Predicates) {
  EXPECT_TRUE(positive(1e-9));
  EXPECT_FALSE(positive(0.0));
  EXPECT_FALSE(positive(kInf));
  EXPECT_FALSE(positive(kNan));
  EXPECT_TRUE(nonnegative(0.0));
  EXPECT_FALSE(nonnegative(-1e-12));
  EXPECT_FALSE(nonnegative(kNan));
  EXPECT_TRUE(in_range(1.0, 1.0, 2.0));
  EXPECT_TRUE(in_range(2.0, 1.0, 2.0));
  EXPECT_FALSE(in_range(2.0000001, 1.0, 2.0));
  EXPECT_FALSE(in_range(kNan, -kInf, kInf));
  EXPECT_TRUE(fraction(0.0));
  EXPECT_TRUE(fraction(1.0));
  EXPECT_FALSE(fraction(1.5));
  EXPECT_FALSE(finite(-kInf));
}

TEST(Validate, FieldsNameOwnerAndField) {
  const Fields f("FooOptions");
  EXPECT_NO_THROW(f.require(true, "rate_hz", "must be > 0"));
  try {
    f.require(false, "rate_hz", "must be > 0");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "FooOptions.rate_hz: must be > 0");
  }
  EXPECT_THROW(f.fail("x", "y"), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::check
