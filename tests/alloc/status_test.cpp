// SPDX-License-Identifier: MIT
#include "alloc/status.hpp"

#include <gtest/gtest.h>

#include <string>

#include "no_allocation.hpp"

namespace glossy {
namespace {

Status Fails(int x) {
  if (x < 0) return Status::Error(ErrorCode::kOutOfRange, "x=%d is negative", x);
  return Status::Ok();
}

Status Chain(int x) {
  GLOSSY_RETURN_IF_ERROR(Fails(x));
  return Status::Error(ErrorCode::kNotFound, "reached the end");
}

Result<int> Half(int x) {
  if (x % 2 != 0) return Status::Error(ErrorCode::kInvalidArgument, "%d is odd", x);
  return x / 2;
}

TEST(Status, OkAndErrorCarryCodeAndMessage) {
  EXPECT_TRUE(Status::Ok().ok());
  const Status s = Fails(-3);
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), ErrorCode::kOutOfRange);
  EXPECT_EQ(s.message(), "x=-3 is negative");
  EXPECT_EQ(ErrorCodeName(s.code()), "out_of_range");
}

TEST(Status, ReturnIfErrorPropagatesTheFirstError) {
  EXPECT_EQ(Chain(-1).code(), ErrorCode::kOutOfRange);
  EXPECT_EQ(Chain(1).code(), ErrorCode::kNotFound);
}

TEST(Status, LongMessagesAreTruncatedVisibly) {
  const std::string long_text(500, 'x');
  const Status s = Status::Error(ErrorCode::kIoError, "%s", long_text.c_str());
  EXPECT_EQ(s.message().size(), Status::kMaxMessage);
  EXPECT_EQ(s.message().substr(s.message().size() - 3), "...");
}

TEST(Status, CreatingErrorsDoesNotTouchTheHeap) {
  testing::ScopedNoAllocation guard("status");
  for (int i = 0; i < 100; ++i) {
    const Status s =
        Status::Error(ErrorCode::kDataLoss, "record %d at byte %d is corrupt", i, i * 7);
    ASSERT_FALSE(s.ok());
  }
}

TEST(Result, HoldsValueOrError) {
  Result<int> a = Half(8);
  ASSERT_TRUE(a.ok());
  EXPECT_EQ(*a, 4);
  Result<int> b = Half(7);
  ASSERT_FALSE(b.ok());
  EXPECT_EQ(b.status().message(), "7 is odd");
}

TEST(ResultDeathTest, ValueOfAFailedResultAssertsWithTheMessage) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        Result<int> r = Half(5);
        (void)r.value();
      },
      "5 is odd");
}

}  // namespace
}  // namespace glossy
