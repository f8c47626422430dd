// The barrier decisions of a graph, on byte ranges alone: no Vulkan device is involved.
#include <gtest/gtest.h>

#include <vector>

#include "embodied/vk/hazard_tracker.h"

namespace ep::vk {
namespace {

BufferRange r(uint32_t block, uint64_t begin, uint64_t end) { return {block, begin, end}; }

// One command's accesses; true when it needed a barrier.
bool cmd(HazardTracker& t, std::vector<BufferRange> reads, std::vector<BufferRange> writes) {
  return t.access(reads, writes);
}

TEST(HazardTracker, ReadAfterWriteWaits) {
  HazardTracker t;
  EXPECT_FALSE(cmd(t, {}, {r(0, 0, 100)}));
  EXPECT_TRUE(cmd(t, {r(0, 50, 60)}, {}));
}

TEST(HazardTracker, WriteAfterReadWaits) {
  HazardTracker t;
  EXPECT_FALSE(cmd(t, {r(0, 0, 100)}, {}));
  EXPECT_TRUE(cmd(t, {}, {r(0, 99, 200)}));
}

TEST(HazardTracker, WriteAfterWriteWaits) {
  HazardTracker t;
  EXPECT_FALSE(cmd(t, {}, {r(2, 256, 512)}));
  EXPECT_TRUE(cmd(t, {}, {r(2, 0, 257)}));
}

TEST(HazardTracker, ReadsAfterReadsNeverWait) {
  HazardTracker t;
  for (int i = 0; i < 4; ++i) EXPECT_FALSE(cmd(t, {r(0, 0, 100), r(1, 0, 100)}, {})) << i;
}

TEST(HazardTracker, TouchingRangesAndOtherBlocksDoNotWait) {
  HazardTracker t;
  EXPECT_FALSE(cmd(t, {}, {r(0, 0, 100)}));
  EXPECT_FALSE(cmd(t, {r(0, 100, 200)}, {}));   // starts where the write ends
  EXPECT_FALSE(cmd(t, {}, {r(0, 200, 300)}));   // after the read, touching it
  EXPECT_FALSE(cmd(t, {r(1, 0, 100)}, {r(1, 100, 200)}));  // same bytes, another block
  EXPECT_TRUE(cmd(t, {r(0, 99, 100)}, {}));     // the last byte of the first write
}

TEST(HazardTracker, AReadWriteBindingDoesNotWaitForItself) {
  HazardTracker t;
  EXPECT_FALSE(cmd(t, {r(0, 0, 64)}, {r(0, 0, 64)}));
  EXPECT_TRUE(cmd(t, {r(0, 0, 64)}, {r(0, 0, 64)}));  // but the next one does
}

TEST(HazardTracker, ABarrierForgetsWhatCameBeforeIt) {
  HazardTracker t;
  EXPECT_FALSE(cmd(t, {}, {r(0, 0, 100)}));
  EXPECT_TRUE(cmd(t, {r(0, 0, 100)}, {}));
  // The write is behind the barrier now: another read of it needs none...
  EXPECT_FALSE(cmd(t, {r(0, 0, 100)}, {}));
  // ...but writing what was read since the barrier does.
  EXPECT_TRUE(cmd(t, {}, {r(0, 10, 20)}));
  t.barrier();
  EXPECT_FALSE(cmd(t, {r(0, 10, 20)}, {}));
}

TEST(HazardTracker, ConflictsKeepsNothing) {
  HazardTracker t;
  const std::vector<BufferRange> w{r(0, 0, 8)};
  EXPECT_FALSE(t.conflicts({}, w));
  EXPECT_FALSE(t.conflicts(w, {}));
  EXPECT_FALSE(cmd(t, {}, w));
  EXPECT_TRUE(t.conflicts(w, {}));
  EXPECT_TRUE(t.conflicts({}, w));
  EXPECT_FALSE(t.conflicts({}, {}));
}

// The sequence of GraphTest.BarriersOnlyWhereCommandsDepend: c = a + b, d = a + a, e = c + d,
// a = e + e; barriers before the third (reads c, d) and the fourth (writes a, reads e).
TEST(HazardTracker, IndependentOpsShareABarrierInterval) {
  HazardTracker t;
  const BufferRange a = r(0, 0, 4096), b = r(0, 4096, 8192), c = r(0, 8192, 12288), d = r(0, 12288, 16384),
                    e = r(0, 16384, 20480);
  std::vector<bool> barriers;
  barriers.push_back(cmd(t, {a, b}, {c}));
  barriers.push_back(cmd(t, {a, a}, {d}));
  barriers.push_back(cmd(t, {c, d}, {e}));
  barriers.push_back(cmd(t, {e, e}, {a}));
  EXPECT_EQ(barriers, (std::vector<bool>{false, false, true, true}));
}

}  // namespace
}  // namespace ep::vk
