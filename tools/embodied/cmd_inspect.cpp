// embodied inspect MODEL [--tensors]: validates a model file fully (model/model_file.h) and
// prints `key: value` lines, `kind` first. Exit 0 only for a valid file; otherwise 1 with the
// reason on stderr (2 for usage errors).
#include <cinttypes>
#include <cstdio>
#include <optional>
#include <string>

#include "embodied/model/model_file.h"
#include "tools/embodied/command.h"
#include "tools/embodied/command_line.h"

namespace ep::cli {

int cmd_inspect(int argc, char** argv) {
  CommandLine cl("inspect",
                 "Validates MODEL (header, layout, checksum, every tensor against its network) and prints kind, variant,\n"
                 "hyper-parameters, class count, blobs, tensor count, bytes per dtype and checksum status as `key: value` lines.");
  std::string path;
  bool list_tensors = false;
  cl.app().add_option("MODEL", path, "the model file")->required()->type_name("FILE");
  cl.app().add_flag("--tensors", list_tensors, "also list every tensor");
  if (std::optional<int> done = cl.parse(argc, argv)) return *done;
  auto m = model::ModelFile::open(path);
  if (!m) {
    std::fprintf(stderr, "embodied inspect: invalid model file: %s\n", m.status().message());
    return 1;
  }
  std::printf("kind: %s\n", model::model_kind_name(m->kind()));
  std::printf("variant: %.*s\n", int(m->variant().size()), m->variant().data());
  std::printf("format_version: %u\n", m->format_version());
  std::printf("file_bytes: %" PRIu64 "\n", m->file_bytes());
  std::printf("alignment: %u\n", m->alignment());
  for (const model::HyperValue& v : m->hyper().entries()) {
    std::printf("%s: %s\n", v.key.c_str(), m->hyper().format_value(v).c_str());
  }
  std::printf("class_count: %zu\n", m->class_names().size());
  for (const model::Blob& b : m->blobs()) {
    std::printf("blob.%.*s: %zu bytes\n", int(b.name.size()), b.name.data(), b.bytes.size());
  }
  std::printf("tensor_count: %zu\n", m->tensors().size());
  std::printf("bytes.fp32: %" PRIu64 "\n", m->bytes_of(model::DType::kFloat32));
  std::printf("bytes.fp16: %" PRIu64 "\n", m->bytes_of(model::DType::kFloat16));
  if (list_tensors) {
    m->for_each_tensor([](const model::TensorView& t) {
      std::printf("tensor.%.*s: %s %s @%" PRIu64 "\n", int(t.name.size()), t.name.data(), model::dtype_name(t.dtype),
                  t.shape_string().c_str(), t.offset);
    });
  }
  std::printf("checksum: crc32 %08x %s\n", m->checksum(), m->checksum_verified() ? "ok" : "not verified");
  return 0;
}

}  // namespace ep::cli
