// The model-file loader: valid tiny files of every kind, and a corrupted-file matrix
// (truncations, flipped bytes, wrong version or kind, shapes and hyper-parameters that do not
// match the network, offsets past the end, overlaps, misalignment, random mutations). Every
// corrupted file must give a clear error, never a crash (the matrix also runs under ASan).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "embodied/core/half.h"
#include "embodied/model/model_file.h"
#include "embodied/model/model_spec.h"

namespace ep::model {
namespace {

std::string fixture(const char* name) { return std::string(EP_TINY_MODEL_DIR) + "/" + name; }

std::vector<uint8_t> read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// An independent bitwise CRC32 (zlib polynomial), to re-seal patched files.
uint32_t crc32_reference(const uint8_t* p, size_t n) {
  static uint32_t table[256];
  static bool init = false;
  if (!init) {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xedb88320u ^ (c >> 1) : c >> 1;
      table[i] = c;
    }
    init = true;
  }
  uint32_t c = 0xffffffffu;
  for (size_t i = 0; i < n; ++i) c = table[(c ^ p[i]) & 0xff] ^ (c >> 8);
  return c ^ 0xffffffffu;
}

template <typename T>
T get(const std::vector<uint8_t>& b, size_t off) {
  T v;
  std::memcpy(&v, b.data() + off, sizeof(T));
  return v;
}
template <typename T>
void put(std::vector<uint8_t>& b, size_t off, T v) {
  std::memcpy(b.data() + off, &v, sizeof(T));
}

void reseal(std::vector<uint8_t>& b) { put<uint32_t>(b, b.size() - 8, crc32_reference(b.data(), b.size() - 16)); }

struct Entry {
  size_t at = 0;  // where the entry starts in the file
  std::string name;
  uint64_t offset = 0, bytes = 0;
  std::vector<uint64_t> dims;
};

// Walks the tensor table as FORMAT.md §5 lays it out.
std::vector<Entry> table(const std::vector<uint8_t>& b) {
  std::vector<Entry> out;
  size_t p = get<uint64_t>(b, 96);
  const uint32_t count = get<uint32_t>(b, 108);
  for (uint32_t i = 0; i < count; ++i) {
    Entry e;
    e.at = p;
    const uint16_t nl = get<uint16_t>(b, p);
    const uint8_t nd = b[p + 3];
    e.offset = get<uint64_t>(b, p + 8);
    e.bytes = get<uint64_t>(b, p + 16);
    for (uint8_t d = 0; d < nd; ++d) e.dims.push_back(get<uint64_t>(b, p + 24 + 8 * d));
    e.name.assign(reinterpret_cast<const char*>(b.data() + p + 24 + 8 * nd), nl);
    p += 24 + 8 * nd + nl;
    out.push_back(e);
  }
  return out;
}

Entry entry(const std::vector<Entry>& t, const std::string& name) {
  for (const Entry& e : t) {
    if (e.name == name) return e;
  }
  ADD_FAILURE() << "no tensor " << name;
  return t.front();
}

// Offset of the entry header of hyper-parameter `key` (FORMAT.md §2).
size_t hyper_entry(const std::vector<uint8_t>& b, const std::string& key) {
  size_t p = get<uint64_t>(b, 48);
  const uint32_t count = get<uint32_t>(b, 60);
  for (uint32_t i = 0; i < count; ++i) {
    const uint16_t kl = get<uint16_t>(b, p);
    const uint8_t type = b[p + 2];
    const uint32_t n = get<uint32_t>(b, p + 4);
    if (std::string(reinterpret_cast<const char*>(b.data() + p + 8), kl) == key) return p;
    size_t payload = 0;
    if (type == 1 || type == 2 || type == 4 || type == 5) payload = 8 * size_t(n);
    if (type == 3) payload = n;
    if (type == 6) {
      size_t q = p + 8 + kl;
      for (uint32_t k = 0; k < n; ++k) q += 4 + get<uint32_t>(b, q);
      payload = q - (p + 8 + kl);
    }
    p += 8 + kl + payload;
  }
  ADD_FAILURE() << "no hyper-parameter " << key;
  return 0;
}

// Opens patched bytes; expects a refusal whose message contains `want` (if given).
// Expects `b` to be refused with a message (containing `want` when given); returns the refusal.
Status refusal(std::vector<uint8_t> b, const char* want = nullptr, OpenOptions o = {}) {
  auto m = ModelFile::from_bytes(std::move(b), o);
  EXPECT_FALSE(m.has_value()) << "a corrupted file was accepted (" << (want ? want : "") << ")";
  if (m.has_value()) return Status::ok();
  EXPECT_GT(std::strlen(m.status().message()), 10u);
  if (want) {
    EXPECT_NE(std::string(m.status().message()).find(want), std::string::npos) << m.status().message();
  }
  return m.status();
}

void refuse(std::vector<uint8_t> b, const char* want = nullptr, OpenOptions o = {}) {
  (void)refusal(std::move(b), want, o);
}

class ModelFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    good_ = read_all(fixture("detection.epm"));
    if (good_.empty()) GTEST_SKIP() << "fixture missing: run the model_make_tiny test (ctest -R model)";
    ASSERT_TRUE(ModelFile::from_bytes(good_).has_value());
  }
  std::vector<uint8_t> good_;
};

TEST_F(ModelFileTest, OpensTinyModelsOfEveryKind) {
  struct Case {
    const char* file;
    ModelKind kind;
    size_t tensors, classes;
  } cases[] = {{"detection.epm", ModelKind::kDetection, 209, 284},
               {"occupancy.epm", ModelKind::kOccupancy, 218, 81},
               {"grounding.epm", ModelKind::kGrounding, 563, 0},
               {"grounding-fp16.epm", ModelKind::kGrounding, 563, 0}};
  for (const Case& c : cases) {
    auto m = ModelFile::open(fixture(c.file));
    ASSERT_TRUE(m.has_value()) << c.file << ": " << m.status().message();
    EXPECT_EQ(m->kind(), c.kind);
    EXPECT_EQ(m->variant(), "tiny");
    EXPECT_TRUE(m->checksum_verified());
    EXPECT_EQ(m->tensors().size(), c.tensors);
    EXPECT_EQ(m->class_names().size(), c.classes);
    size_t values = 0;
    m->for_each_tensor([&](const TensorView& t) {
      EXPECT_EQ(t.offset % m->alignment(), 0u) << t.name;
      std::vector<float> v(t.element_count());
      ASSERT_TRUE(ModelFile::read_f32(t, v).is_ok());
      for (float x : v) ASSERT_TRUE(std::isfinite(x)) << t.name;
      values += v.size();
    });
    EXPECT_GT(values, 100000u);
  }
}

TEST_F(ModelFileTest, GettersAndTensorLookup) {
  auto m = ModelFile::from_bytes(good_);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(*m->get_int("num_classes"), 284);
  EXPECT_DOUBLE_EQ(*m->get_float("test.score_thr"), 0.01);
  EXPECT_DOUBLE_EQ(*m->get_float("num_classes"), 284.0);  // ints read as floats
  EXPECT_EQ(*m->get_string("default_mode"), "multiview");
  EXPECT_EQ(*m->get_int("mode.continuous.pts_prune_threshold"), 20000);
  EXPECT_EQ(*m->get_int_list("sparse.stage_channels"), (std::vector<int64_t>{8, 16, 32, 64}));
  EXPECT_EQ(m->class_names().front(), "adhesive tape");
  EXPECT_EQ(m->class_names().back(), "wrap");
  auto missing = m->get_int("no.such.key");
  ASSERT_FALSE(missing.has_value());
  EXPECT_STREQ(missing.status().message(), "hyper-parameter 'no.such.key' is missing");
  auto wrong = m->get_int("test.iou_thr");
  ASSERT_FALSE(wrong.has_value());
  EXPECT_STREQ(wrong.status().message(), "hyper-parameter 'test.iou_thr' has type float, expected int");
  auto t = m->tensor("backbone_3d.conv1.kernel");
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->shape_string(), "[27, 3, 8]");
  EXPECT_EQ(t->dtype, DType::kFloat32);
  EXPECT_FALSE(m->tensor("backbone.bn1.weight").has_value());  // folded away
  auto scale = m->tensor("bbox_head.scales.0.scale");
  ASSERT_TRUE(scale.has_value());
  EXPECT_EQ(scale->ndim, 0u);
  EXPECT_EQ(scale->element_count(), 1u);
  std::vector<float> small(3);
  EXPECT_FALSE(m->read_f32("backbone_3d.conv1.kernel", small).is_ok());
  auto nf = ModelFile::open(fixture("does-not-exist.epm"));
  ASSERT_FALSE(nf.has_value());
  EXPECT_EQ(nf.status().code(), StatusCode::kNotFound);
  EXPECT_FALSE(ModelFile::open(EP_TINY_MODEL_DIR).has_value());  // a directory
}

TEST_F(ModelFileTest, Fp16FileAndHalfConversion) {
  auto m = ModelFile::open(fixture("grounding-fp16.epm"));
  ASSERT_TRUE(m.has_value()) << m.status().message();
  EXPECT_EQ(m->bytes_of(DType::kFloat32), 0u);
  EXPECT_GT(m->bytes_of(DType::kFloat16), 1000000u);
  auto blob = m->blob("vocab.json");
  ASSERT_TRUE(blob.has_value());
  EXPECT_EQ(blob->front(), '{');
  // Every binary16 value against an arithmetic decoding.
  for (uint32_t h = 0; h < 65536; ++h) {
    const int s = h >> 15, e = (h >> 10) & 31, f = h & 1023;
    const float got = half_to_float(uint16_t(h));
    if (e == 31) {
      EXPECT_TRUE(f ? std::isnan(got) : std::isinf(got)) << h;
      continue;
    }
    const double mag = e ? std::ldexp(1.0 + f / 1024.0, e - 15) : std::ldexp(f / 1024.0, -14);
    const float want = float(s ? -mag : mag);
    ASSERT_EQ(std::memcmp(&got, &want, 4), 0) << "half " << h;
  }
}

TEST_F(ModelFileTest, TruncatedAtManyOffsets) {
  std::vector<size_t> cuts;
  for (size_t n = 0; n <= 400; ++n) cuts.push_back(n);
  for (size_t k = 1; k < 100; ++k) cuts.push_back(good_.size() * k / 100);
  for (size_t n : {good_.size() - 1, good_.size() - 8, good_.size() - 16, good_.size() - 17}) cuts.push_back(n);
  for (size_t n : cuts) {
    Status s = refusal(std::vector<uint8_t>(good_.begin(), good_.begin() + n));
    EXPECT_EQ(s.code(), StatusCode::kCorruptData) << "cut at " << n << ": " << s.message();
  }
  std::vector<uint8_t> longer = good_;
  longer.push_back(0);
  refuse(longer, "truncated or padded");
}

TEST_F(ModelFileTest, FlippedBytesInHeaderTableDataAndFooter) {
  const uint64_t data_offset = get<uint64_t>(good_, 112);
  std::vector<size_t> at;
  for (size_t i = 0; i < 128; ++i) at.push_back(i);                                    // header
  for (size_t k = 0; k < 64; ++k) at.push_back(128 + (data_offset - 128) * k / 64);     // metadata, table
  for (size_t k = 0; k < 32; ++k) at.push_back(data_offset + (good_.size() - 16 - data_offset) * k / 32);  // data
  for (size_t i = good_.size() - 16; i < good_.size(); ++i) at.push_back(i);            // footer
  for (size_t i : at) {
    for (uint8_t mask : {uint8_t(0x01), uint8_t(0x80)}) {
      if (mask == 0x80 && i >= 128 && i < good_.size() - 16) continue;  // one flip suffices behind the CRC
      std::vector<uint8_t> b = good_;
      b[i] ^= mask;
      Status s = refusal(std::move(b));
      if (i >= 128 && i < good_.size() - 16) {
        EXPECT_NE(std::string(s.message()).find("checksum mismatch"), std::string::npos) << i << ": " << s.message();
      }
    }
  }
}

TEST_F(ModelFileTest, WrongVersionAndKind) {
  std::vector<uint8_t> b = good_;
  put<uint32_t>(b, 8, 2);
  EXPECT_EQ(refusal(std::vector<uint8_t>(b), "format version 2, this build reads version 1").code(),
            StatusCode::kUnsupported);
  reseal(b);
  EXPECT_EQ(refusal(std::move(b), "format version 2").code(), StatusCode::kUnsupported);
  for (uint32_t kind : {0u, 4u, 0xffffffffu}) {
    b = good_;
    put<uint32_t>(b, 12, kind);
    reseal(b);
    refuse(std::move(b), "unknown model kind");
  }
  b = good_;
  put<uint32_t>(b, 12, 2);  // a detection file labelled occupancy
  reseal(b);
  refuse(std::move(b), "occupancy hyper-parameters: hyper-parameter 'grid.point_cloud_range' is missing");
  b = good_;
  put<uint32_t>(b, 12, 3);
  reseal(b);
  refuse(std::move(b), "grounding hyper-parameters");
}

TEST_F(ModelFileTest, ShapesThatDoNotMatchTheDefinition) {
  // Same element count, swapped axes: only the definition can tell.
  std::vector<uint8_t> b = good_;
  const Entry e = entry(table(b), "backbone_3d.conv1.kernel");
  put<uint64_t>(b, e.at + 24 + 8, 8);
  put<uint64_t>(b, e.at + 24 + 16, 3);
  reseal(b);
  refuse(std::move(b), "tensor 'backbone_3d.conv1.kernel' has shape [27, 8, 3], the detection network needs [27, 3, 8]");

  // A hyper-parameter that changes what the network expects.
  b = good_;
  put<int64_t>(b, hyper_entry(b, "num_classes") + 8 + 11, 283);
  reseal(b);
  refuse(std::move(b), "tensor 'bbox_head.conv_cls.kernel' has shape [16, 284], the detection network needs [16, 283]");

  // Widths that the fusion cannot produce.
  b = good_;
  put<int64_t>(b, hyper_entry(b, "head.in_channels") + 8 + 16, 17);
  reseal(b);
  refuse(std::move(b), "hyper-parameter 'head.in_channels' is not sparse.stage_channels + 4 * image.stage_planes");

  // A hyper-parameter of the wrong type.
  b = good_;
  b[hyper_entry(b, "num_classes") + 2] = 2;  // int -> float
  reseal(b);
  refuse(std::move(b), "hyper-parameter 'num_classes' has type float, expected int");

  // A renamed tensor: the expected one is missing.
  b = good_;
  const Entry r = entry(table(b), "bbox_head.conv_reg.kernel");
  b[r.at + 24 + 8 * r.dims.size() + 10] = 'X';
  reseal(b);
  refuse(std::move(b), "tensor 'bbox_head.conv_reg.kernel' is missing (the detection network needs shape [16, 12])");

  // Two tensors with one name.
  b = good_;
  const Entry c2 = entry(table(b), "backbone.layer1.0.conv2.weight");
  std::memcpy(b.data() + c2.at + 24 + 8 * c2.dims.size(), "backbone.layer1.0.conv1.weight", 30);
  reseal(b);
  refuse(std::move(b), "tensor 'backbone.layer1.0.conv1.weight' appears twice");
}

TEST_F(ModelFileTest, OffsetsPastTheEndOverlapsAndMisalignment) {
  const std::vector<Entry> t = table(good_);
  std::vector<uint8_t> b = good_;
  put<uint64_t>(b, t[5].at + 8, (good_.size() + 4096) / 256 * 256);
  reseal(b);
  refuse(std::move(b), "leave the data section");

  b = good_;
  put<uint64_t>(b, t.back().at + 16, t.back().bytes + 4);  // bytes past the end and off the shape
  reseal(b);
  refuse(std::move(b), "needs");

  b = good_;
  put<uint64_t>(b, t[7].at + 8, t[6].offset);  // on top of the previous tensor
  reseal(b);
  refuse(std::move(b), "overlap the previous tensor");

  b = good_;
  put<uint64_t>(b, t[7].at + 8, t[7].offset + 64);
  reseal(b);
  refuse(std::move(b), "is not aligned to 256");

  b = good_;
  put<uint64_t>(b, t[2].at + 24, uint64_t(1) << 40);  // a 4-D weight
  put<uint64_t>(b, t[2].at + 32, uint64_t(1) << 40);
  reseal(b);
  refuse(std::move(b), "implausibly large");

  b = good_;
  b[t[4].at + 2] = 9;  // dtype
  reseal(b);
  refuse(std::move(b), "unknown dtype 9");

  b = good_;
  b[t[6].at + 3] = 7;  // ndim
  reseal(b);
  refuse(std::move(b), "7 dimensions");

  b = good_;
  put<uint64_t>(b, 48, good_.size());  // hyper section past the end
  reseal(b);
  refuse(std::move(b), "hyper-parameter section");

  b = good_;
  put<uint64_t>(b, 96, get<uint64_t>(b, 48));  // tensor table on top of the hyper section
  reseal(b);
  refuse(std::move(b), "overlap");

  b = good_;
  put<uint32_t>(b, 108, 70000);
  reseal(b);
  refuse(std::move(b), "at most 65536");

  b = good_;
  put<uint64_t>(b, 24, 1ull << 60);
  reseal(b);
  refuse(std::move(b), "truncated or padded");

  b = good_;
  put<uint32_t>(b, 20, 48);
  reseal(b);
  refuse(std::move(b), "alignment 48");

  b = good_;
  put<uint64_t>(b, 112, get<uint64_t>(b, 112) + 256);
  reseal(b);
  refuse(std::move(b), "does not end at the footer");

  b = good_;
  std::memcpy(b.data() + b.size() - 16, "EPMODENX", 8);
  reseal(b);
  refuse(std::move(b), "footer magic");

  b = good_;
  b[0] = 'X';
  refuse(std::move(b), "not a model file");
}

TEST_F(ModelFileTest, RandomMutationsNeverCrash) {
  // Resealed mutations reach the parsers behind the checksum; ASan builds check the bounds.
  const uint64_t data_offset = get<uint64_t>(good_, 112);
  std::mt19937 rng(1234);
  int refused = 0;
  for (int i = 0; i < 150; ++i) {
    std::vector<uint8_t> b = good_;
    const int n = 1 + int(rng() % 6);
    for (int k = 0; k < n; ++k) b[rng() % data_offset] = uint8_t(rng());
    reseal(b);
    auto m = ModelFile::from_bytes(std::move(b));
    if (!m) {
      ++refused;
      EXPECT_GT(std::strlen(m.status().message()), 10u);
    }
  }
  EXPECT_GT(refused, 75);  // some mutations only change a value or a class name
}

TEST(ModelSpec, ExpectedTensorCountsPerKind) {
  HyperTable h;
  EXPECT_FALSE(expected_tensors(ModelKind::kDetection, h).has_value());
  auto s = expected_tensors(ModelKind::kDetection, h);
  EXPECT_NE(std::string(s.status().message()).find("is missing"), std::string::npos);
}

}  // namespace
}  // namespace ep::model
