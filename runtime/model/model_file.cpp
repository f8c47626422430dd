#include "embodied/model/model_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cstdarg>
#include <cstdio>
#include <cstring>

#include "embodied/model/byte_reader.h"
#include "embodied/model/model_spec.h"
#include "embodied/core/half.h"
#include "embodied/model/utf8.h"

namespace ep::model {
namespace {

constexpr uint8_t kMagic[8] = {'E', 'P', 'M', 'O', 'D', 'E', 'L', 0};
constexpr uint8_t kFooterMagic[8] = {'E', 'P', 'M', 'O', 'D', 'E', 'N', 'D'};
// Bounds that no real model reaches; they keep hostile counts from costing time or memory.
constexpr uint32_t kMaxHyperEntries = 4096;
constexpr uint32_t kMaxClasses = 1u << 16;
constexpr uint32_t kMaxClassNameBytes = 256;
constexpr uint32_t kMaxBlobs = 16;
constexpr uint32_t kMaxTensors = 1u << 16;
constexpr uint32_t kMaxNameBytes = 256;
constexpr uint64_t kMaxElements = uint64_t(1) << 40;

Status corrupt(const char* fmt, ...) __attribute__((format(printf, 1, 2)));
Status corrupt(const char* fmt, ...) {
  char buf[Status::kMessageCapacity];
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, args);
  va_end(args);
  return Status(StatusCode::kCorruptData, buf);
}

struct Header {
  uint8_t magic[8];
  uint32_t version, kind, header_bytes, alignment;
  uint64_t file_bytes;
  uint64_t variant_offset;
  uint32_t variant_bytes, variant_reserved;
  uint64_t hyper_offset;
  uint32_t hyper_bytes, hyper_count;
  uint64_t classes_offset;
  uint32_t classes_bytes, class_count;
  uint64_t blobs_offset;
  uint32_t blobs_bytes, blob_count;
  uint64_t tensors_offset;
  uint32_t tensors_bytes, tensor_count;
  uint64_t data_offset, data_bytes;
};
static_assert(sizeof(Header) == kHeaderBytes, "header layout");

struct Section {
  const char* name;
  uint64_t offset, bytes;
};

}  // namespace

uint64_t TensorView::element_count() const {
  uint64_t n = 1;
  for (uint32_t i = 0; i < ndim; ++i) n *= shape[i];
  return n;
}

std::string TensorView::shape_string() const {
  std::string s = "[";
  for (uint32_t i = 0; i < ndim; ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

struct ModelFile::State {
  // Storage: a read-only mapping or an owned buffer.
  void* map = nullptr;
  size_t map_bytes = 0;
  std::vector<uint8_t> owned;
  std::span<const uint8_t> bytes;

  Header header{};
  uint32_t crc = 0;
  bool crc_verified = false;
  std::string_view variant;
  HyperTable hyper;
  std::vector<std::string> classes;
  std::vector<Blob> blobs;
  std::vector<TensorView> tensors;
  std::vector<uint32_t> by_name;  // indices into tensors, sorted by name

  ~State() {
    if (map) munmap(map, map_bytes);
  }
};

ModelFile::ModelFile(std::unique_ptr<State> state) : s_(std::move(state)) {}
ModelFile::ModelFile(ModelFile&&) noexcept = default;
ModelFile& ModelFile::operator=(ModelFile&&) noexcept = default;
ModelFile::~ModelFile() = default;

Expected<ModelFile> ModelFile::open(const std::string& path, OpenOptions options) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) {
    return Status::error(errno == ENOENT ? StatusCode::kNotFound : StatusCode::kIoError, "model '%s': cannot open: %s",
                         path.c_str(), std::strerror(errno));
  }
  struct stat st{};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return Status::error(StatusCode::kIoError, "model '%s': not a regular file", path.c_str());
  }
  auto state = std::make_unique<State>();
  const size_t size = static_cast<size_t>(st.st_size);
  if (size > 0) {
    void* p = mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      const int err = errno;
      ::close(fd);
      return Status::error(StatusCode::kIoError, "model '%s': mmap failed: %s", path.c_str(), std::strerror(err));
    }
    state->map = p;
    state->map_bytes = size;
    state->bytes = std::span<const uint8_t>(static_cast<const uint8_t*>(p), size);
  }
  ::close(fd);
  auto m = parse(std::move(state), options);
  if (!m) return m.status().with_context("model '%s'", path.c_str());
  return m;
}

Expected<ModelFile> ModelFile::from_bytes(std::vector<uint8_t> bytes, OpenOptions options) {
  auto state = std::make_unique<State>();
  state->owned = std::move(bytes);
  state->bytes = std::span<const uint8_t>(state->owned.data(), state->owned.size());
  return parse(std::move(state), options);
}

namespace {

Status parse_header(std::span<const uint8_t> b, Header* h) {
  if (b.size() < kHeaderBytes + kFooterBytes) {
    return corrupt("file is %zu bytes, shorter than the %zu-byte header and %zu-byte footer", b.size(), kHeaderBytes,
                   kFooterBytes);
  }
  std::memcpy(h, b.data(), sizeof(Header));
  if (std::memcmp(h->magic, kMagic, sizeof(kMagic)) != 0) return corrupt("not a model file (magic 'EPMODEL' missing)");
  if (h->version != kFormatVersion) {
    return Status::error(StatusCode::kUnsupported, "format version %u, this build reads version %u", h->version,
                         kFormatVersion);
  }
  if (!is_known_kind(h->kind)) return corrupt("unknown model kind %u at offset 12", h->kind);
  if (h->header_bytes != kHeaderBytes) return corrupt("header size %u, expected %zu", h->header_bytes, kHeaderBytes);
  if (h->alignment < 64 || h->alignment > 65536 || (h->alignment & (h->alignment - 1)) != 0) {
    return corrupt("data alignment %u is not a power of two in [64, 65536]", h->alignment);
  }
  if (h->file_bytes != b.size()) {
    return corrupt("file is %zu bytes but its header says %" PRIu64 " (truncated or padded)", b.size(), h->file_bytes);
  }
  if (std::memcmp(b.data() + b.size() - kFooterBytes, kFooterMagic, sizeof(kFooterMagic)) != 0) {
    return corrupt("footer magic 'EPMODEND' missing at offset %zu", b.size() - kFooterBytes);
  }
  uint32_t reserved;
  std::memcpy(&reserved, b.data() + b.size() - 4, 4);
  if (h->variant_reserved != 0 || reserved != 0) return corrupt("reserved header or footer field is not 0");
  return Status::ok();
}

// Every section inside [header end, data start), data inside [data start, footer), no overlaps.
Status check_layout(const Header& h, size_t size) {
  const uint64_t footer = size - kFooterBytes;
  if (h.data_offset % h.alignment != 0) return corrupt("data offset %" PRIu64 " is not aligned", h.data_offset);
  if (h.data_offset < kHeaderBytes || h.data_offset > footer || h.data_bytes != footer - h.data_offset) {
    return corrupt("data section [%" PRIu64 ", +%" PRIu64 ") does not end at the footer (offset %" PRIu64 ")",
                   h.data_offset, h.data_bytes, footer);
  }
  Section s[] = {{"variant", h.variant_offset, h.variant_bytes},
                 {"hyper-parameter", h.hyper_offset, h.hyper_bytes},
                 {"class-name", h.classes_offset, h.classes_bytes},
                 {"blob", h.blobs_offset, h.blobs_bytes},
                 {"tensor-table", h.tensors_offset, h.tensors_bytes}};
  for (const Section& x : s) {
    if (x.bytes == 0) {
      if (x.offset != 0) return corrupt("empty %s section has offset %" PRIu64 " (must be 0)", x.name, x.offset);
      continue;
    }
    if (x.offset < kHeaderBytes || x.offset > h.data_offset || x.bytes > h.data_offset - x.offset) {
      return corrupt("%s section [%" PRIu64 ", +%" PRIu64 ") lies outside the metadata area [%zu, %" PRIu64 ")",
                     x.name, x.offset, x.bytes, kHeaderBytes, h.data_offset);
    }
  }
  std::sort(std::begin(s), std::end(s), [](const Section& a, const Section& b) { return a.offset < b.offset; });
  for (size_t i = 0; i + 1 < std::size(s); ++i) {
    if (s[i].bytes && s[i + 1].bytes && s[i].offset + s[i].bytes > s[i + 1].offset) {
      return corrupt("%s and %s sections overlap", s[i].name, s[i + 1].name);
    }
  }
  if (h.variant_bytes == 0 || h.variant_bytes > 64) return corrupt("variant name is %u bytes (1 to 64)", h.variant_bytes);
  if (h.hyper_count > kMaxHyperEntries) return corrupt("%u hyper-parameters (at most %u)", h.hyper_count, kMaxHyperEntries);
  if (h.class_count > kMaxClasses) return corrupt("%u class names (at most %u)", h.class_count, kMaxClasses);
  if (h.blob_count > kMaxBlobs) return corrupt("%u blobs (at most %u)", h.blob_count, kMaxBlobs);
  if (h.tensor_count > kMaxTensors) return corrupt("%u tensors (at most %u)", h.tensor_count, kMaxTensors);
  if ((h.hyper_bytes == 0) != (h.hyper_count == 0) || (h.classes_bytes == 0) != (h.class_count == 0) ||
      (h.blobs_bytes == 0) != (h.blob_count == 0) || (h.tensors_bytes == 0) != (h.tensor_count == 0)) {
    return corrupt("a section's size and entry count disagree about it being empty");
  }
  return Status::ok();
}

Status parse_classes(std::span<const uint8_t> b, uint32_t count, std::vector<std::string>* out) {
  ByteReader r(b);
  for (uint32_t i = 0; i < count; ++i) {
    uint32_t len = 0;
    std::string_view s;
    if (!r.read(&len) || len == 0 || len > kMaxClassNameBytes || !r.read_text(len, &s)) {
      return corrupt("class name %u runs past its section or has a bad length", i);
    }
    if (!is_clean_utf8(s)) return corrupt("class name %u is not clean UTF-8", i);
    out->emplace_back(s);
  }
  if (r.remaining() != 0) return corrupt("class-name section has %zu bytes after its %u names", r.remaining(), count);
  return Status::ok();
}

Status parse_blobs(std::span<const uint8_t> b, uint32_t count, std::vector<Blob>* out) {
  ByteReader r(b);
  for (uint32_t i = 0; i < count; ++i) {
    uint16_t name_bytes = 0, reserved = 0;
    uint32_t bytes = 0;
    Blob blob;
    if (!r.read(&name_bytes) || !r.read(&reserved) || !r.read(&bytes) || name_bytes == 0 || name_bytes > 64 ||
        !r.read_text(name_bytes, &blob.name) || !r.read_bytes(bytes, &blob.bytes)) {
      return corrupt("blob %u runs past its section or has a bad name length", i);
    }
    if (reserved != 0 || !is_identifier(blob.name)) return corrupt("blob %u: bad name or reserved field", i);
    for (const Blob& o : *out) {
      if (o.name == blob.name) return corrupt("blob '%.*s' appears twice", int(blob.name.size()), blob.name.data());
    }
    out->push_back(blob);
  }
  if (r.remaining() != 0) return corrupt("blob section has %zu bytes after its %u blobs", r.remaining(), count);
  return Status::ok();
}

Status parse_tensors(std::span<const uint8_t> file, const Header& h, std::vector<TensorView>* out) {
  ByteReader r(file.subspan(h.tensors_offset, h.tensors_bytes));
  const uint64_t data_end = h.data_offset + h.data_bytes;
  uint64_t prev_end = h.data_offset;
  for (uint32_t i = 0; i < h.tensor_count; ++i) {
    uint16_t name_bytes = 0;
    uint8_t dtype = 0, ndim = 0;
    uint32_t reserved = 0;
    TensorView t;
    if (!r.read(&name_bytes) || !r.read(&dtype) || !r.read(&ndim) || !r.read(&reserved) || !r.read(&t.offset) ||
        !r.read(&t.bytes)) {
      return corrupt("tensor table entry %u runs past the table", i);
    }
    if (ndim > kMaxDims) return corrupt("tensor entry %u has %u dimensions (at most %zu)", i, ndim, kMaxDims);
    t.ndim = ndim;
    for (uint32_t d = 0; d < ndim; ++d) {
      if (!r.read(&t.shape[d])) return corrupt("tensor table entry %u runs past the table", i);
    }
    if (name_bytes == 0 || name_bytes > kMaxNameBytes || !r.read_text(name_bytes, &t.name) || !is_identifier(t.name)) {
      return corrupt("tensor entry %u: name missing, too long, past the table or not [A-Za-z0-9._-]", i);
    }
    const int nl = int(t.name.size());
    const char* n = t.name.data();
    if (reserved != 0) return corrupt("tensor '%.*s': reserved field is not 0", nl, n);
    if (!is_known_dtype(dtype)) return corrupt("tensor '%.*s': unknown dtype %u (1 = fp32, 2 = fp16)", nl, n, dtype);
    t.dtype = static_cast<DType>(dtype);
    uint64_t elements = 1;
    for (uint32_t d = 0; d < ndim; ++d) {
      if (t.shape[d] == 0 || t.shape[d] > kMaxElements || elements > kMaxElements / t.shape[d]) {
        return corrupt("tensor '%.*s': dimension %u is 0 or the shape is implausibly large", nl, n, d);
      }
      elements *= t.shape[d];
    }
    if (t.bytes != elements * dtype_size(t.dtype)) {
      return corrupt("tensor '%.*s': %" PRIu64 " bytes, but shape %s of %s needs %" PRIu64, nl, n, t.bytes,
                     t.shape_string().c_str(), dtype_name(t.dtype), elements * dtype_size(t.dtype));
    }
    if (t.offset % h.alignment != 0) return corrupt("tensor '%.*s': offset %" PRIu64 " is not aligned to %u", nl, n, t.offset, h.alignment);
    if (t.offset < prev_end || t.offset > data_end || t.bytes > data_end - t.offset) {
      return corrupt("tensor '%.*s': bytes [%" PRIu64 ", +%" PRIu64 ") overlap the previous tensor or leave the data "
                     "section [%" PRIu64 ", %" PRIu64 ")", nl, n, t.offset, t.bytes, h.data_offset, data_end);
    }
    prev_end = t.offset + t.bytes;
    t.data = file.data() + t.offset;
    out->push_back(t);
  }
  if (r.remaining() != 0) return corrupt("tensor table has %zu bytes after its %u entries", r.remaining(), h.tensor_count);
  return Status::ok();
}

std::string dims_string(const std::vector<uint64_t>& v) {
  std::string s = "[";
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

}  // namespace

Expected<ModelFile> ModelFile::parse(std::unique_ptr<State> s, OpenOptions options) {
  const std::span<const uint8_t> b = s->bytes;
  Header& h = s->header;
  EP_RETURN_IF_ERROR(parse_header(b, &h));
  std::memcpy(&s->crc, b.data() + b.size() - 8, 4);
  if (options.verify_checksum) {
    // In slices whose pages are released as soon as they are summed: the checksum reads every
    // page, and a multi-GB file would otherwise be resident whole for a moment (tensors are read
    // again one piece at a time when the networks load).
    constexpr size_t kSlice = size_t(64) << 20;
    const size_t summed = b.size() - kFooterBytes;
    uLong crc = crc32_z(0, nullptr, 0);
    for (size_t at = 0; at < summed; at += kSlice) {
      const size_t n = std::min(kSlice, summed - at);
      crc = crc32_z(crc, b.data() + at, n);
      if (s->map) madvise(static_cast<uint8_t*>(s->map) + at, n, MADV_DONTNEED);  // kSlice: whole pages
    }
    if (uint32_t(crc) != s->crc) return corrupt("checksum mismatch: footer says %08x, contents give %08x", s->crc, uint32_t(crc));
    s->crc_verified = true;
  }
  EP_RETURN_IF_ERROR(check_layout(h, b.size()));

  s->variant = std::string_view(reinterpret_cast<const char*>(b.data() + h.variant_offset), h.variant_bytes);
  if (!is_identifier(s->variant)) return corrupt("variant name is not [A-Za-z0-9._-]");
  auto hyper = HyperTable::parse(b.subspan(h.hyper_offset, h.hyper_bytes), h.hyper_count);
  if (!hyper) return hyper.status();
  s->hyper = std::move(hyper).value();
  EP_RETURN_IF_ERROR(parse_classes(b.subspan(h.classes_offset, h.classes_bytes), h.class_count, &s->classes));
  EP_RETURN_IF_ERROR(parse_blobs(b.subspan(h.blobs_offset, h.blobs_bytes), h.blob_count, &s->blobs));
  EP_RETURN_IF_ERROR(parse_tensors(b, h, &s->tensors));

  s->by_name.resize(s->tensors.size());
  for (uint32_t i = 0; i < s->by_name.size(); ++i) s->by_name[i] = i;
  std::sort(s->by_name.begin(), s->by_name.end(),
            [&](uint32_t a, uint32_t c) { return s->tensors[a].name < s->tensors[c].name; });
  for (size_t i = 0; i + 1 < s->by_name.size(); ++i) {
    const std::string_view n = s->tensors[s->by_name[i]].name;
    if (n == s->tensors[s->by_name[i + 1]].name) return corrupt("tensor '%.*s' appears twice", int(n.size()), n.data());
  }

  // The network definition: every expected tensor present with its shape, nothing else.
  const ModelKind kind = static_cast<ModelKind>(h.kind);
  auto expected = expected_tensors(kind, s->hyper);
  if (!expected) return expected.status().with_context("%s hyper-parameters", model_kind_name(kind));
  ModelFile m(std::move(s));
  for (const TensorSpec& e : *expected) {
    auto t = m.tensor(e.name);
    if (!t) {
      return corrupt("tensor '%s' is missing (the %s network needs shape %s)", e.name.c_str(), model_kind_name(kind),
                     dims_string(e.shape).c_str());
    }
    if (!std::equal(t->dims().begin(), t->dims().end(), e.shape.begin(), e.shape.end())) {
      return corrupt("tensor '%s' has shape %s, the %s network needs %s", e.name.c_str(), t->shape_string().c_str(),
                     model_kind_name(kind), dims_string(e.shape).c_str());
    }
  }
  if (expected->size() != m.s_->tensors.size()) {
    for (const TensorView& t : m.s_->tensors) {
      const bool known = std::any_of(expected->begin(), expected->end(), [&](const TensorSpec& e) { return e.name == t.name; });
      if (!known) {
        return corrupt("unexpected tensor '%.*s' (not part of the %s network)", int(t.name.size()), t.name.data(),
                       model_kind_name(kind));
      }
    }
  }
  if (kind != ModelKind::kGrounding) {
    auto classes = m.get_int("num_classes");
    if (!classes) return classes.status();
    if (uint64_t(*classes) != m.s_->classes.size()) {
      return corrupt("%zu class names for num_classes %" PRId64, m.s_->classes.size(), *classes);
    }
  } else {
    for (const char* name : {"vocab.json", "merges.txt"}) {
      if (!m.blob(name)) return corrupt("grounding model lacks the tokenizer blob '%s'", name);
    }
  }
  return m;
}

ModelKind ModelFile::kind() const { return static_cast<ModelKind>(s_->header.kind); }
std::string_view ModelFile::variant() const { return s_->variant; }
uint64_t ModelFile::file_bytes() const { return s_->header.file_bytes; }
uint32_t ModelFile::alignment() const { return s_->header.alignment; }
void ModelFile::release_pages(uint64_t offset, uint64_t bytes) const {
  if (!s_->map || offset >= s_->map_bytes) return;
  const uint64_t page = uint64_t(sysconf(_SC_PAGESIZE));
  const uint64_t end = bytes > s_->map_bytes - offset ? s_->map_bytes : offset + bytes;
  const uint64_t first = offset / page * page;
  const uint64_t last = std::min<uint64_t>((end + page - 1) / page * page, (s_->map_bytes + page - 1) / page * page);
  madvise(static_cast<uint8_t*>(s_->map) + first, last - first, MADV_DONTNEED);
}

uint32_t ModelFile::checksum() const { return s_->crc; }
bool ModelFile::checksum_verified() const { return s_->crc_verified; }
const HyperTable& ModelFile::hyper() const { return s_->hyper; }
const std::vector<std::string>& ModelFile::class_names() const { return s_->classes; }
std::span<const Blob> ModelFile::blobs() const { return s_->blobs; }
std::span<const TensorView> ModelFile::tensors() const { return s_->tensors; }

Expected<std::span<const uint8_t>> ModelFile::blob(std::string_view name) const {
  for (const Blob& b : s_->blobs) {
    if (b.name == name) return b.bytes;
  }
  return Status::error(StatusCode::kNotFound, "model has no blob '%.*s'", int(name.size()), name.data());
}

Expected<TensorView> ModelFile::tensor(std::string_view name) const {
  auto it = std::lower_bound(s_->by_name.begin(), s_->by_name.end(), name,
                             [&](uint32_t i, std::string_view n) { return s_->tensors[i].name < n; });
  if (it == s_->by_name.end() || s_->tensors[*it].name != name) {
    return Status::error(StatusCode::kNotFound, "model has no tensor '%.*s'", int(name.size()), name.data());
  }
  return s_->tensors[*it];
}

uint64_t ModelFile::bytes_of(DType dtype) const {
  uint64_t n = 0;
  for (const TensorView& t : s_->tensors) n += t.dtype == dtype ? t.bytes : 0;
  return n;
}

Status ModelFile::read_f32(const TensorView& t, std::span<float> out) {
  if (out.size() != t.element_count()) {
    return Status::error(StatusCode::kInvalidArgument, "tensor '%.*s' has %" PRIu64 " values, the buffer %zu",
                         int(t.name.size()), t.name.data(), t.element_count(), out.size());
  }
  if (t.dtype == DType::kFloat32) {
    std::memcpy(out.data(), t.data, t.bytes);
  } else {
    const uint8_t* p = static_cast<const uint8_t*>(t.data);
    for (size_t i = 0; i < out.size(); ++i) {
      uint16_t v;
      std::memcpy(&v, p + 2 * i, 2);
      out[i] = half_to_float(v);
    }
  }
  return Status::ok();
}

Status ModelFile::read_f32(std::string_view name, std::span<float> out) const {
  EP_ASSIGN_OR_RETURN(TensorView t, tensor(name));
  return read_f32(t, out);
}

Expected<std::vector<float>> ModelFile::tensor_f32(std::string_view name) const {
  EP_ASSIGN_OR_RETURN(TensorView t, tensor(name));
  std::vector<float> out(t.element_count());
  EP_RETURN_IF_ERROR(read_f32(t, out));
  return out;
}

}  // namespace ep::model
