// model_roundtrip_check MODEL TENSOR_DIR: opens MODEL with the loader and compares every tensor
// with TENSOR_DIR/<name>.npy, the float32 values the converter computed. fp32 tensors must be
// bit-identical; fp16 tensors must equal the fp32 value rounded to the nearest binary16 (within
// half a unit in the last place). The two sets of names must match exactly. Exit 0 on success.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <set>
#include <string>

#include "embodied/io/npy.h"
#include "embodied/model/model_file.h"

namespace {

// Half a binary16 ulp at |x| (subnormal spacing below 2^-14).
double half_ulp_f16(double x) {
  const double a = std::fabs(x);
  if (a < std::ldexp(1.0, -14)) return std::ldexp(1.0, -25);
  int e;
  std::frexp(a, &e);  // a = m * 2^e, m in [0.5, 1)
  return std::ldexp(1.0, e - 1 - 10 - 1);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: model_roundtrip_check MODEL TENSOR_DIR\n");
    return 2;
  }
  auto m = ep::model::ModelFile::open(argv[1]);
  if (!m) {
    std::fprintf(stderr, "loader refused %s: %s\n", argv[1], m.status().message());
    return 1;
  }
  std::set<std::string> dumped;
  for (const auto& e : std::filesystem::directory_iterator(argv[2])) {
    if (e.path().extension() == ".npy") dumped.insert(e.path().stem().string());
  }
  int bad = 0;
  size_t fp16 = 0, fp32 = 0;
  for (const ep::model::TensorView& t : m->tensors()) {
    const std::string name(t.name);
    if (!dumped.erase(name)) {
      std::fprintf(stderr, "%s: in the model file but not among the converter's tensors\n", name.c_str());
      ++bad;
      continue;
    }
    auto npy = ep::io::read_npy((std::filesystem::path(argv[2]) / (name + ".npy")).string());
    if (!npy || npy->header.type != ep::io::NpyType::kFloat32) {
      std::fprintf(stderr, "%s: cannot read its .npy as float32\n", name.c_str());
      ++bad;
      continue;
    }
    const auto& shape = npy->header.shape;
    if (!std::equal(shape.begin(), shape.end(), t.dims().begin(), t.dims().end())) {
      std::fprintf(stderr, "%s: shape %s in the file differs from the converter's\n", name.c_str(), t.shape_string().c_str());
      ++bad;
      continue;
    }
    if (t.dtype == ep::model::DType::kFloat32) {
      ++fp32;
      if (npy->data.size() != t.bytes || std::memcmp(npy->data.data(), t.data, t.bytes) != 0) {
        std::fprintf(stderr, "%s: fp32 bytes differ from the converter's\n", name.c_str());
        ++bad;
      }
      continue;
    }
    ++fp16;
    std::vector<float> got(t.element_count());
    if (!ep::model::ModelFile::read_f32(t, got).is_ok()) {
      ++bad;
      continue;
    }
    const float* want = reinterpret_cast<const float*>(npy->data.data());
    for (size_t i = 0; i < got.size(); ++i) {
      if (!(std::fabs(double(got[i]) - double(want[i])) <= half_ulp_f16(want[i]))) {
        std::fprintf(stderr, "%s[%zu]: fp16 %.9g is not the rounding of %.9g\n", name.c_str(), i, got[i], want[i]);
        ++bad;
        break;
      }
    }
  }
  for (const std::string& n : dumped) {
    std::fprintf(stderr, "%s: computed by the converter but missing from the file\n", n.c_str());
    ++bad;
  }
  std::printf("%s: %zu fp32 and %zu fp16 tensors checked, %d mismatches\n", argv[1], fp32, fp16, bad);
  return bad ? 1 : 0;
}
