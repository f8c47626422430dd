// Fuzzes the model-file loader: arbitrary bytes must give a Status, never a crash or an
// out-of-bounds read. The checksum is skipped so that mutations reach the section, table and
// definition checks behind it; what opens is then read through the public accessors.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "embodied/model/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  ep::model::OpenOptions options;
  options.verify_checksum = false;
  auto m = ep::model::ModelFile::from_bytes(std::vector<uint8_t>(data, data + size), options);
  if (!m) return 0;
  for (const ep::model::HyperValue& v : m->hyper().entries()) (void)m->hyper().format_value(v);
  m->for_each_tensor([&](const ep::model::TensorView& t) {
    std::vector<float> values(t.element_count());
    (void)ep::model::ModelFile::read_f32(t, values);
    (void)m->tensor(t.name);
  });
  (void)m->blob("vocab.json");
  return 0;
}
