// embodied inspect MODEL [--tensors]: validates a model file fully (model/model_file.h) and
// prints `key: value` lines, `kind` first. Exit 0 only for a valid file; otherwise 1 with the
// reason on stderr (2 for usage errors).
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <string>

#include "embodied/model/model_file.h"
#include "tools/embodied/command.h"

namespace ep::cli {
namespace {

void usage() {
  std::fprintf(stderr,
               "usage: embodied inspect MODEL [--tensors]\n"
               "  Validates MODEL (header, layout, checksum, every tensor against its network) and prints\n"
               "  kind, variant, hyper-parameters, class count, blobs, tensor count, bytes per dtype and\n"
               "  checksum status as `key: value` lines. --tensors also lists every tensor.\n");
}

}  // namespace

int cmd_inspect(int argc, char** argv) {
  const char* path = nullptr;
  bool list_tensors = false;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      usage();
      return 0;
    } else if (!std::strcmp(argv[i], "--tensors")) {
      list_tensors = true;
    } else if (argv[i][0] == '-' || path) {
      std::fprintf(stderr, "embodied inspect: unexpected argument '%s'\n", argv[i]);
      usage();
      return 2;
    } else {
      path = argv[i];
    }
  }
  if (!path) {
    usage();
    return 2;
  }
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
