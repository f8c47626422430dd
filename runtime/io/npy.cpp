#include "embodied/io/npy.h"

#include <cstdio>
#include <cstring>
#include <string_view>

namespace ep::io {
namespace {

constexpr uint8_t kMagic[6] = {0x93, 'N', 'U', 'M', 'P', 'Y'};

Status corrupt(const char* what) { return Status::error(StatusCode::kCorruptData, "npy: %s", what); }

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\n')) s.remove_suffix(1);
  return s;
}

// Finds the value text after 'key': in a Python dict literal.
bool dict_value(std::string_view dict, std::string_view key, std::string_view* value) {
  std::string quoted = "'" + std::string(key) + "'";
  size_t k = dict.find(quoted);
  if (k == std::string_view::npos) return false;
  size_t colon = dict.find(':', k + quoted.size());
  if (colon == std::string_view::npos) return false;
  std::string_view rest = dict.substr(colon + 1);
  rest = trim(rest);
  size_t end = 0;
  if (!rest.empty() && rest[0] == '(') {
    end = rest.find(')');
    if (end == std::string_view::npos) return false;
    ++end;
  } else if (!rest.empty() && rest[0] == '\'') {
    end = rest.find('\'', 1);
    if (end == std::string_view::npos) return false;
    ++end;
  } else {
    end = rest.find_first_of(",}");
    if (end == std::string_view::npos) return false;
  }
  *value = trim(rest.substr(0, end));
  return true;
}

}  // namespace

size_t npy_type_size(NpyType t) {
  switch (t) {
    case NpyType::kFloat32: case NpyType::kInt32: return 4;
    case NpyType::kFloat64: case NpyType::kInt64: return 8;
    case NpyType::kUint8: return 1;
    case NpyType::kUint16: return 2;
  }
  return 0;
}

uint64_t NpyHeader::element_count() const {
  uint64_t n = 1;
  for (uint64_t d : shape) n *= d;
  return n;
}

Expected<NpyHeader> parse_npy_header(std::span<const uint8_t> b) {
  if (b.size() < 10 || std::memcmp(b.data(), kMagic, 6) != 0) return corrupt("not a .npy file (magic missing)");
  const uint8_t major = b[6];
  size_t header_len = 0, pos = 0;
  if (major == 1) {
    header_len = b[8] | (size_t(b[9]) << 8);
    pos = 10;
  } else if (major == 2 || major == 3) {
    if (b.size() < 12) return corrupt("truncated header");
    header_len = b[8] | (size_t(b[9]) << 8) | (size_t(b[10]) << 16) | (size_t(b[11]) << 24);
    pos = 12;
  } else {
    return corrupt("unsupported format version");
  }
  if (header_len > (1u << 20) || pos + header_len > b.size()) return corrupt("header length runs past the file");
  std::string_view dict(reinterpret_cast<const char*>(b.data() + pos), header_len);
  NpyHeader h;
  std::string_view descr, fortran, shape;
  if (!dict_value(dict, "descr", &descr) || !dict_value(dict, "fortran_order", &fortran) ||
      !dict_value(dict, "shape", &shape)) {
    return corrupt("header lacks descr, fortran_order or shape");
  }
  if (descr == "'<f4'") h.type = NpyType::kFloat32;
  else if (descr == "'<f8'") h.type = NpyType::kFloat64;
  else if (descr == "'<i4'") h.type = NpyType::kInt32;
  else if (descr == "'<i8'") h.type = NpyType::kInt64;
  else if (descr == "'|u1'" || descr == "'<u1'") h.type = NpyType::kUint8;
  else if (descr == "'<u2'") h.type = NpyType::kUint16;
  else return Status::error(StatusCode::kUnsupported, "npy: dtype %.*s not supported", int(descr.size()), descr.data());
  if (fortran != "False") return Status(StatusCode::kUnsupported, "npy: Fortran order not supported");
  if (shape.size() < 2 || shape.front() != '(' || shape.back() != ')') return corrupt("malformed shape");
  std::string_view dims = shape.substr(1, shape.size() - 2);
  uint64_t count = 1;
  while (!dims.empty()) {
    size_t comma = dims.find(',');
    std::string_view d = trim(dims.substr(0, comma));
    if (!d.empty()) {
      uint64_t v = 0;
      for (char c : d) {
        if (c < '0' || c > '9') return corrupt("malformed shape");
        v = v * 10 + uint64_t(c - '0');
        if (v > (1ull << 40)) return corrupt("shape implausibly large");
      }
      h.shape.push_back(v);
      count *= v;
      if (count > (1ull << 40)) return corrupt("shape implausibly large");
    }
    if (comma == std::string_view::npos) break;
    dims.remove_prefix(comma + 1);
  }
  if (h.shape.size() > 8) return corrupt("too many dimensions");
  h.data_offset = pos + header_len;
  if (count * npy_type_size(h.type) > b.size() - h.data_offset) return corrupt("data shorter than its shape");
  return h;
}

Expected<NpyArray> read_npy(const std::string& path) {
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return Status::error(StatusCode::kNotFound, "npy: cannot open '%s'", path.c_str());
  std::vector<uint8_t> bytes;
  uint8_t buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof(buf), f)) > 0) bytes.insert(bytes.end(), buf, buf + n);
  std::fclose(f);
  auto h = parse_npy_header(bytes);
  if (!h) return h.status().with_context("'%s'", path.c_str());
  NpyArray a;
  a.header = *h;
  const size_t data_bytes = h->element_count() * npy_type_size(h->type);
  a.data.assign(bytes.begin() + h->data_offset, bytes.begin() + h->data_offset + data_bytes);
  return a;
}

Expected<std::vector<float>> read_npy_matrix_f32(const std::string& path, size_t expected_cols, size_t* rows) {
  EP_ASSIGN_OR_RETURN(NpyArray a, read_npy(path));
  if (a.header.shape.size() != 2) return Status::error(StatusCode::kInvalidArgument, "npy '%s': expected a 2-D array", path.c_str());
  if (expected_cols && a.header.shape[1] != expected_cols) {
    return Status::error(StatusCode::kInvalidArgument, "npy '%s': expected %zu columns, found %llu", path.c_str(),
                         expected_cols, static_cast<unsigned long long>(a.header.shape[1]));
  }
  const size_t n = a.header.element_count();
  std::vector<float> out(n);
  if (a.header.type == NpyType::kFloat32) {
    std::memcpy(out.data(), a.data.data(), n * 4);
  } else if (a.header.type == NpyType::kFloat64) {
    for (size_t i = 0; i < n; ++i) {
      double d;
      std::memcpy(&d, a.data.data() + i * 8, 8);
      out[i] = static_cast<float>(d);
    }
  } else {
    return Status::error(StatusCode::kInvalidArgument, "npy '%s': expected float32 or float64", path.c_str());
  }
  if (rows) *rows = a.header.shape[0];
  return out;
}

Status write_npy(const std::string& path, NpyType type, std::span<const uint64_t> shape, const void* data) {
  const char* descr = "<f4";
  switch (type) {
    case NpyType::kFloat32: descr = "<f4"; break;
    case NpyType::kFloat64: descr = "<f8"; break;
    case NpyType::kInt32: descr = "<i4"; break;
    case NpyType::kInt64: descr = "<i8"; break;
    case NpyType::kUint8: descr = "|u1"; break;
    case NpyType::kUint16: descr = "<u2"; break;
  }
  std::string dict = "{'descr': '" + std::string(descr) + "', 'fortran_order': False, 'shape': (";
  uint64_t count = 1;
  for (size_t i = 0; i < shape.size(); ++i) {
    dict += std::to_string(shape[i]);
    dict += shape.size() == 1 || i + 1 < shape.size() ? "," : "";
    if (i + 1 < shape.size()) dict += " ";
    count *= shape[i];
  }
  dict += "), }";
  size_t total = 10 + dict.size() + 1;
  const size_t pad = (64 - total % 64) % 64;
  dict.append(pad, ' ');
  dict += '\n';
  FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) return Status::error(StatusCode::kIoError, "npy: cannot write '%s'", path.c_str());
  uint8_t head[10];
  std::memcpy(head, kMagic, 6);
  head[6] = 1;
  head[7] = 0;
  head[8] = static_cast<uint8_t>(dict.size() & 0xff);
  head[9] = static_cast<uint8_t>(dict.size() >> 8);
  bool ok = std::fwrite(head, 1, 10, f) == 10 && std::fwrite(dict.data(), 1, dict.size(), f) == dict.size();
  const size_t bytes = count * npy_type_size(type);
  ok = ok && (bytes == 0 || std::fwrite(data, 1, bytes, f) == bytes);
  ok = (std::fclose(f) == 0) && ok;
  return ok ? Status::ok() : Status::error(StatusCode::kIoError, "npy: short write to '%s'", path.c_str());
}

}  // namespace ep::io
