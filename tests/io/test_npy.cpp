// .npy reading against files numpy wrote (the fixture tests/io/write_numpy_files.py, in
// $EP_NUMPY_DIR): every accepted dtype, shape and format version, and the files to refuse; the
// writer against numpy reading back what it wrote; and truncated or broken headers.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "embodied/io/npy.h"

namespace ep::io {
namespace {

std::string numpy_file(const char* name) {
  const char* dir = std::getenv("EP_NUMPY_DIR");
  return std::string(dir ? dir : "") + "/" + name;
}

std::string temp_path(const char* name) { return (std::filesystem::temp_directory_path() / name).string(); }

template <class T>
std::vector<T> elements(const NpyArray& a) {
  std::vector<T> v(a.header.element_count());
  EXPECT_EQ(a.data.size(), v.size() * sizeof(T));
  if (!v.empty()) std::memcpy(v.data(), a.data.data(), v.size() * sizeof(T));
  return v;
}

// Element i of the fixture's float arrays: i / 4 - 1.
std::vector<float> quarter_ramp(size_t n) {
  std::vector<float> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = float(i) / 4 - 1;
  return v;
}

NpyArray read_ok(const char* name) {
  auto a = read_npy(numpy_file(name));
  EXPECT_TRUE(a.has_value()) << name << ": " << a.status().message();
  return a.has_value() ? *a : NpyArray{};
}

TEST(Npy, TheFixtureIsThere) {
  ASSERT_NE(std::getenv("EP_NUMPY_DIR"), nullptr) << "run through CTest (the numpy_files fixture)";
  ASSERT_TRUE(std::filesystem::exists(numpy_file("f4_2x3.npy"))) << numpy_file("f4_2x3.npy");
}

TEST(Npy, ReadsEveryDtypeNumpyWrites) {
  NpyArray f4 = read_ok("f4_2x3.npy");
  EXPECT_EQ(f4.header.type, NpyType::kFloat32);
  EXPECT_EQ(f4.header.shape, (std::vector<uint64_t>{2, 3}));
  EXPECT_EQ(elements<float>(f4), quarter_ramp(6));

  NpyArray i4 = read_ok("i4_5.npy");
  EXPECT_EQ(i4.header.type, NpyType::kInt32);
  EXPECT_EQ(i4.header.shape, std::vector<uint64_t>{5});
  EXPECT_EQ(elements<int32_t>(i4), (std::vector<int32_t>{-2, -1, 0, 1, 2}));

  NpyArray i8 = read_ok("i8_2x2.npy");
  EXPECT_EQ(i8.header.type, NpyType::kInt64);
  EXPECT_EQ(elements<int64_t>(i8), (std::vector<int64_t>{int64_t(1) << 40, -3, 0, 7}));

  NpyArray u1 = read_ok("u1_3x4x2.npy");
  EXPECT_EQ(u1.header.type, NpyType::kUint8);
  EXPECT_EQ(u1.header.shape, (std::vector<uint64_t>{3, 4, 2}));
  std::vector<uint8_t> ramp(24);
  for (size_t i = 0; i < ramp.size(); ++i) ramp[i] = uint8_t(i);
  EXPECT_EQ(elements<uint8_t>(u1), ramp);

  NpyArray u2 = read_ok("u2_3.npy");
  EXPECT_EQ(u2.header.type, NpyType::kUint16);
  EXPECT_EQ(elements<uint16_t>(u2), (std::vector<uint16_t>{0, 1, 65535}));

  NpyArray f8 = read_ok("f8_4x3.npy");
  EXPECT_EQ(f8.header.type, NpyType::kFloat64);
  std::vector<double> eighths(12);
  for (size_t i = 0; i < eighths.size(); ++i) eighths[i] = double(i) * 0.125;
  EXPECT_EQ(elements<double>(f8), eighths);
}

TEST(Npy, ReadsMatricesAsFloat32FromFloat32AndFloat64) {
  size_t rows = 0;
  auto f4 = read_npy_matrix_f32(numpy_file("f4_2x3.npy"), 3, &rows);
  ASSERT_TRUE(f4.has_value()) << f4.status().message();
  EXPECT_EQ(rows, 2u);
  EXPECT_EQ(*f4, quarter_ramp(6));
  auto f8 = read_npy_matrix_f32(numpy_file("f8_4x3.npy"), 0, &rows);
  ASSERT_TRUE(f8.has_value()) << f8.status().message();
  EXPECT_EQ(rows, 4u);
  EXPECT_EQ(f8->at(11), 11 * 0.125f);
  EXPECT_EQ(read_npy_matrix_f32(numpy_file("f4_2x3.npy"), 4, &rows).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(read_npy_matrix_f32(numpy_file("i4_5.npy"), 0, &rows).status().code(), StatusCode::kInvalidArgument);
  auto empty = read_npy_matrix_f32(numpy_file("f4_0x3.npy"), 3, &rows);
  ASSERT_TRUE(empty.has_value()) << empty.status().message();
  EXPECT_EQ(rows, 0u);
  EXPECT_TRUE(empty->empty());
}

TEST(Npy, ReadsFormatVersionsTwoAndThreeAndOddShapes) {
  for (const char* name : {"f4_v2.npy", "f4_v3.npy", "f4_transposed.npy"}) {
    NpyArray a = read_ok(name);
    EXPECT_EQ(a.header.shape, (std::vector<uint64_t>{2, 3})) << name;
    if (std::string(name) != "f4_transposed.npy") {
      EXPECT_EQ(elements<float>(a), quarter_ramp(6)) << name;
    }
  }
  // The transposed 3 x 2 ramp, stored in C order: row r holds elements r, r + 2, r + 4.
  EXPECT_EQ(elements<float>(read_ok("f4_transposed.npy")), (std::vector<float>{-1, -0.5f, 0, -0.75f, -0.25f, 0.25f}));
  NpyArray scalar = read_ok("f4_scalar.npy");
  EXPECT_TRUE(scalar.header.shape.empty());
  EXPECT_EQ(elements<float>(scalar), std::vector<float>{2.5f});
  NpyArray empty = read_ok("f4_0x3.npy");
  EXPECT_EQ(empty.header.shape, (std::vector<uint64_t>{0, 3}));
  EXPECT_TRUE(empty.data.empty());
}

TEST(Npy, RefusesWhatItCannotReadAsIs) {
  for (const char* name : {"f4_big_endian.npy", "f4_fortran.npy", "f2.npy", "bool.npy", "structured.npy"}) {
    auto a = read_npy(numpy_file(name));
    ASSERT_FALSE(a.has_value()) << name;
    EXPECT_EQ(a.status().code(), StatusCode::kUnsupported) << name << ": " << a.status().message();
  }
  auto cut = read_npy(numpy_file("f4_cut.npy"));
  ASSERT_FALSE(cut.has_value());
  EXPECT_EQ(cut.status().code(), StatusCode::kCorruptData) << cut.status().message();
  EXPECT_NE(std::string(cut.status().message()).find("data shorter than its shape"), std::string::npos)
      << cut.status().message();
  EXPECT_EQ(read_npy("/nonexistent/file.npy").status().code(), StatusCode::kNotFound);
}

// numpy reads what write_npy wrote: dtype, shape and values.
TEST(Npy, NumpyReadsWhatTheWriterWrote) {
  const std::string f4 = temp_path("ep_test_npy_written_f4.npy"), i4 = temp_path("ep_test_npy_written_i4.npy");
  const std::vector<float> m = quarter_ramp(6);
  const uint64_t shape[] = {2, 3};
  ASSERT_TRUE(write_npy(f4, NpyType::kFloat32, shape, m.data()).is_ok());
  const std::vector<int32_t> v = {7, -8, 9};
  const uint64_t s1[] = {3};
  ASSERT_TRUE(write_npy(i4, NpyType::kInt32, s1, v.data()).is_ok());
  const std::string cmd = "/usr/bin/python3 -c \"import numpy, sys\nfor p in sys.argv[1:]:\n a = numpy.load(p)\n"
                          " print(a.dtype.str, a.shape, a.tolist())\" '" + f4 + "' '" + i4 + "' 2>&1";
  std::string out;
  if (FILE* p = popen(cmd.c_str(), "r")) {
    char buf[512];
    while (std::fgets(buf, sizeof buf, p)) out += buf;
    EXPECT_EQ(pclose(p), 0) << out;
  }
  EXPECT_EQ(out,
            "<f4 (2, 3) [[-1.0, -0.75, -0.5], [-0.25, 0.0, 0.25]]\n"
            "<i4 (3,) [7, -8, 9]\n");
  std::filesystem::remove(f4);
  std::filesystem::remove(i4);
}

TEST(Npy, RejectsTruncatedAndMalformedHeaders) {
  std::ifstream f(numpy_file("f4_2x3.npy"), std::ios::binary);
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(f)), {});
  ASSERT_GT(bytes.size(), 128u);
  for (size_t cut = 0; cut < bytes.size(); ++cut) {
    EXPECT_FALSE(parse_npy_header(std::span<const uint8_t>(bytes.data(), cut)).has_value()) << cut;
  }
  EXPECT_TRUE(parse_npy_header(bytes).has_value());
  auto bad = bytes;
  bad[20] = 'X';  // the quote that opens descr's value: the dtype is no longer '<f4'
  const auto broken = parse_npy_header(bad);
  ASSERT_FALSE(broken.has_value());
  EXPECT_NE(std::string(broken.status().message()).find("dtype"), std::string::npos) << broken.status().message();
  bad = bytes;
  bad[6] = 4;  // format version 4.0 does not exist
  EXPECT_EQ(parse_npy_header(bad).status().code(), StatusCode::kCorruptData);
}

}  // namespace
}  // namespace ep::io
