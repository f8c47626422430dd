// A validated model file (models/FORMAT.md): header, hyper-parameters, class names, blobs
// (the grounding tokenizer files) and a tensor table over data aligned for direct upload.
//
// open() checks every field before anything is used: magic, version, kind, sizes, that every
// section and tensor lies inside the file without overlaps, alignment, dtypes, the CRC32, and
// every tensor's presence and shape against the network that the kind and hyper-parameters
// define (model_spec.h). Any mismatch is a Status naming the field or tensor; a ModelFile that
// exists is valid. The bytes are mapped read-only (or owned, for from_bytes) and stay put while
// the ModelFile lives, so TensorView::data can be uploaded directly.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "embodied/core/status.h"
#include "embodied/model/hyper_table.h"
#include "embodied/model/model_kind.h"

namespace ep::model {

constexpr uint32_t kFormatVersion = 1;
constexpr size_t kHeaderBytes = 128;
constexpr size_t kFooterBytes = 16;
constexpr size_t kMaxDims = 6;

struct TensorView {
  std::string_view name;
  DType dtype = DType::kFloat32;
  uint32_t ndim = 0;
  std::array<uint64_t, kMaxDims> shape{};
  uint64_t offset = 0;  // from the start of the file; a multiple of the file's alignment
  uint64_t bytes = 0;
  const void* data = nullptr;

  std::span<const uint64_t> dims() const { return {shape.data(), ndim}; }
  uint64_t element_count() const;
  std::string shape_string() const;  // "[27, 3, 64]"
};

struct Blob {
  std::string_view name;
  std::span<const uint8_t> bytes;
};

struct OpenOptions {
  bool verify_checksum = true;  // off only for fuzzing the parsers behind it
};

class ModelFile {
 public:
  static Expected<ModelFile> open(const std::string& path, OpenOptions options = {});
  static Expected<ModelFile> from_bytes(std::vector<uint8_t> bytes, OpenOptions options = {});

  ModelFile(ModelFile&&) noexcept;
  ModelFile& operator=(ModelFile&&) noexcept;
  ModelFile(const ModelFile&) = delete;
  ModelFile& operator=(const ModelFile&) = delete;
  ~ModelFile();

  ModelKind kind() const;
  uint32_t format_version() const { return kFormatVersion; }
  std::string_view variant() const;
  uint64_t file_bytes() const;
  uint32_t alignment() const;
  uint32_t checksum() const;      // the CRC32 stored in the footer
  bool checksum_verified() const;  // true unless opened with verify_checksum = false

  const HyperTable& hyper() const;
  Expected<int64_t> get_int(std::string_view key) const { return hyper().get_int(key); }
  Expected<double> get_float(std::string_view key) const { return hyper().get_float(key); }
  Expected<std::string> get_string(std::string_view key) const { return hyper().get_string(key); }
  Expected<std::vector<int64_t>> get_int_list(std::string_view key) const { return hyper().get_int_list(key); }
  Expected<std::vector<double>> get_float_list(std::string_view key) const { return hyper().get_float_list(key); }
  Expected<std::vector<std::string>> get_string_list(std::string_view key) const {
    return hyper().get_string_list(key);
  }

  const std::vector<std::string>& class_names() const;
  std::span<const Blob> blobs() const;
  Expected<std::span<const uint8_t>> blob(std::string_view name) const;

  std::span<const TensorView> tensors() const;  // in file (offset) order
  Expected<TensorView> tensor(std::string_view name) const;
  template <typename F>
  void for_each_tensor(F&& f) const {
    for (const TensorView& t : tensors()) f(t);
  }
  uint64_t bytes_of(DType dtype) const;  // tensor bytes stored as that dtype

  // Copies a tensor into `out` as fp32 (fp16 converted); out.size() must equal its element count.
  static Status read_f32(const TensorView& t, std::span<float> out);
  Status read_f32(std::string_view name, std::span<float> out) const;
  Expected<std::vector<float>> tensor_f32(std::string_view name) const;

  // Drops the resident pages of the mapped file that hold [offset, offset + bytes) (whole pages
  // around it), so that what was read once (the checksum pass, a tensor already uploaded) does
  // not stay in the process's resident set. Every byte stays readable: a later access reads the
  // page from the file again. No-op for a file made from bytes.
  void release_pages(uint64_t offset = 0, uint64_t bytes = ~uint64_t(0)) const;
  void release_pages(const TensorView& t) const { release_pages(t.offset, t.bytes); }

 private:
  struct State;
  explicit ModelFile(std::unique_ptr<State> state);
  static Expected<ModelFile> parse(std::unique_ptr<State> state, OpenOptions options);
  std::unique_ptr<State> s_;
};

}  // namespace ep::model
