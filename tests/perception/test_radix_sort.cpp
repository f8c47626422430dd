#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <vector>

#include "embodied/perception/radix_sort.h"

namespace ep::perception {
namespace {

constexpr uint32_t kSentinel = 0xdeadbeefu;

// Rows numbered in input order, so a stable sort keeps equal keys by ascending id.
std::vector<KeyedRow> rows_with_keys(const std::vector<uint32_t>& keys) {
  std::vector<KeyedRow> rows;
  for (uint32_t i = 0; i < keys.size(); ++i) rows.push_back(KeyedRow{keys[i], i});
  return rows;
}

std::vector<KeyedRow> stable_reference(std::vector<KeyedRow> rows) {
  std::stable_sort(rows.begin(), rows.end(),
                   [](const KeyedRow& a, const KeyedRow& b) { return a.key < b.key; });
  return rows;
}

void expect_same(const KeyedRow* got, const std::vector<KeyedRow>& want) {
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(got[i].key, want[i].key) << "at " << i;
    EXPECT_EQ(got[i].id, want[i].id) << "at " << i;
  }
}

TEST(RadixSort, EmptyInputReturnsDataAndLeavesTmpAlone) {
  KeyedRow data{7, 0};
  KeyedRow tmp{kSentinel, kSentinel};
  EXPECT_EQ(radix_sort(&data, &tmp, 0), &data);
  EXPECT_EQ(tmp.key, kSentinel);
  EXPECT_EQ(tmp.id, kSentinel);
}

TEST(RadixSort, OneElementSkipsEveryPass) {
  KeyedRow data{0x12345678u, 3};
  KeyedRow tmp{kSentinel, kSentinel};
  const KeyedRow* out = radix_sort(&data, &tmp, 1);
  ASSERT_EQ(out, &data);
  EXPECT_EQ(out->key, 0x12345678u);
  EXPECT_EQ(out->id, 3u);
  EXPECT_EQ(tmp.key, kSentinel);
}

TEST(RadixSort, EqualKeysKeepInputOrder) {
  std::vector<KeyedRow> data = rows_with_keys({5, 3, 5, 3, 5, 0x0300, 0x0003, 0x0300});
  std::vector<KeyedRow> tmp(data.size(), KeyedRow{kSentinel, kSentinel});
  const std::vector<KeyedRow> want = stable_reference(data);
  expect_same(radix_sort(data.data(), tmp.data(), uint32_t(data.size())), want);
}

TEST(RadixSort, PassesOverEqualBytesAreSkipped) {
  // Every key the same: nothing moves, the answer stays in data and tmp is never written.
  {
    std::vector<KeyedRow> data = rows_with_keys({0xabcdef01u, 0xabcdef01u, 0xabcdef01u});
    std::vector<KeyedRow> tmp(data.size(), KeyedRow{kSentinel, kSentinel});
    const KeyedRow* out = radix_sort(data.data(), tmp.data(), uint32_t(data.size()));
    EXPECT_EQ(out, data.data());
    expect_same(out, rows_with_keys({0xabcdef01u, 0xabcdef01u, 0xabcdef01u}));
    for (const KeyedRow& t : tmp) EXPECT_EQ(t.key, kSentinel);
  }
  // Keys differing in byte 1 alone: one pass, so the answer is in tmp.
  {
    std::vector<KeyedRow> data = rows_with_keys({0x11220344u, 0x11220144u, 0x11220244u, 0x11220144u});
    std::vector<KeyedRow> tmp(data.size(), KeyedRow{kSentinel, kSentinel});
    const std::vector<KeyedRow> want = stable_reference(data);
    const KeyedRow* out = radix_sort(data.data(), tmp.data(), uint32_t(data.size()));
    EXPECT_EQ(out, tmp.data());
    expect_same(out, want);
  }
  // Keys differing in bytes 0 and 3: two passes, so the answer is back in data.
  {
    std::vector<KeyedRow> data = rows_with_keys({0x02000001u, 0x01000002u, 0x02000000u, 0x01000001u});
    std::vector<KeyedRow> tmp(data.size(), KeyedRow{kSentinel, kSentinel});
    const std::vector<KeyedRow> want = stable_reference(data);
    const KeyedRow* out = radix_sort(data.data(), tmp.data(), uint32_t(data.size()));
    EXPECT_EQ(out, data.data());
    expect_same(out, want);
  }
}

TEST(RadixSort, MatchesStableSortOnRandomKeysWithTies) {
  std::mt19937 rng(17);
  // Few distinct values per byte, so ties occur in every byte and in whole keys.
  std::uniform_int_distribution<uint32_t> byte(0, 3);
  std::vector<uint32_t> keys(2000);
  for (uint32_t& k : keys) k = byte(rng) << 24 | byte(rng) << 16 | byte(rng) << 8 | byte(rng);
  std::vector<KeyedRow> data = rows_with_keys(keys);
  std::vector<KeyedRow> tmp(data.size(), KeyedRow{kSentinel, kSentinel});
  const std::vector<KeyedRow> want = stable_reference(data);
  expect_same(radix_sort(data.data(), tmp.data(), uint32_t(data.size())), want);
}

}  // namespace
}  // namespace ep::perception
