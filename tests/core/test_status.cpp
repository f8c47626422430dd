#include <gtest/gtest.h>

#include <string>

#include "embodied/core/status.h"

namespace ep {
namespace {

Expected<int> parse_positive(int v) {
  if (v <= 0) return Status::error(StatusCode::kInvalidArgument, "value %d is not positive", v);
  return v;
}

Status chain(int v) {
  EP_ASSIGN_OR_RETURN(int x, parse_positive(v));
  if (x > 10) return Status(StatusCode::kOutOfRange, "too big");
  return Status::ok();
}

TEST(Status, OkAndErrorsCarryCodeAndMessage) {
  EXPECT_TRUE(Status::ok().is_ok());
  Status s = Status::error(StatusCode::kCorruptData, "tensor '%s' at %d", "w", 7);
  EXPECT_FALSE(s.is_ok());
  EXPECT_EQ(s.code(), StatusCode::kCorruptData);
  EXPECT_STREQ(s.message(), "tensor 'w' at 7");
  Status c = s.with_context("loading %s", "model.epm");
  EXPECT_EQ(c.code(), StatusCode::kCorruptData);
  EXPECT_STREQ(c.message(), "loading model.epm: tensor 'w' at 7");
}

TEST(Status, LongMessagesAreTruncatedNotOverflowed) {
  std::string big(1000, 'x');
  Status s = Status::error(StatusCode::kInternal, "%s", big.c_str());
  EXPECT_EQ(std::string(s.message()).size(), Status::kMessageCapacity - 1);
}

TEST(Expected, PropagatesThroughMacros) {
  EXPECT_TRUE(chain(3).is_ok());
  EXPECT_EQ(chain(-1).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(chain(11).code(), StatusCode::kOutOfRange);
  Expected<std::string> e(std::string("abc"));
  Expected<std::string> copy = e;
  EXPECT_EQ(*copy, "abc");
  Expected<int> bad(Status::ok());  // an ok status cannot be an error
  EXPECT_FALSE(bad.has_value());
  EXPECT_EQ(bad.status().code(), StatusCode::kInternal);
}

}  // namespace
}  // namespace ep
