#include "embodied/drivers/recorded/matrix_text.h"

#include <cmath>

#include "embodied/drivers/recorded/text_numbers.h"

namespace ep::drivers {

Expected<Eigen::Matrix4d> parse_matrix_text(std::string_view text, const char* what, int* size_out) {
  // Whitespace- (or comma-) separated numbers in any line layout: 9 make a row-major 3x3, 16 a 4x4.
  text::LineReader lines(text);
  std::string_view line;
  double v[16];
  int n = 0;
  while (lines.next(&line)) {
    if (text::is_blank_or_comment(line)) continue;
    text::FieldReader fields(line);
    std::string_view f;
    while (fields.next(&f)) {
      double x;
      if (!text::parse_double(f, &x))
        return Status::error(StatusCode::kCorruptData, "%s: line %zu: '%.*s' is not a number", what,
                             lines.line_number(), int(f.size() > 32 ? 32 : f.size()), f.data());
      if (!std::isfinite(x))
        return Status::error(StatusCode::kCorruptData, "%s: line %zu holds a non-finite value", what, lines.line_number());
      if (n == 16)
        return Status::error(StatusCode::kCorruptData, "%s: more than 16 numbers (line %zu)", what, lines.line_number());
      v[n++] = x;
    }
  }
  if (n != 9 && n != 16)
    return Status::error(StatusCode::kCorruptData, "%s: %d numbers; a 3x3 (9) or 4x4 (16) matrix is expected", what, n);
  const int size = n == 9 ? 3 : 4;
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int i = 0; i < n; ++i) m(i / size, i % size) = v[i];
  if (size_out) *size_out = size;
  return m;
}

Expected<Eigen::Matrix4d> parse_intrinsics_text(std::string_view text, const char* what) {
  int size = 0;
  EP_ASSIGN_OR_RETURN(Eigen::Matrix4d m, parse_matrix_text(text, what, &size));
  if (!(m(0, 0) > 0) || !(m(1, 1) > 0))
    return Status::error(StatusCode::kCorruptData, "%s: focal lengths must be positive (fx %g, fy %g)", what, m(0, 0),
                         m(1, 1));
  if (m(1, 0) != 0 || m(2, 0) != 0 || m(2, 1) != 0 || std::abs(m(2, 2) - 1) > 1e-9)
    return Status::error(StatusCode::kCorruptData, "%s: not a pinhole matrix (expected rows [fx s cx] [0 fy cy] [0 0 1])",
                         what);
  if (size == 4) {
    const Eigen::Matrix4d id = Eigen::Matrix4d::Identity();
    for (int i = 0; i < 4; ++i) {
      if (i < 3 && (m(i, 3) != 0 || m(3, i) != 0))
        return Status::error(StatusCode::kCorruptData, "%s: a 4x4 intrinsic must have last row and column [0 0 0 1]",
                             what);
    }
    if (m(3, 3) != id(3, 3))
      return Status::error(StatusCode::kCorruptData, "%s: element (3,3) of a 4x4 intrinsic must be 1", what);
  }
  return m;
}

Expected<Eigen::Matrix4d> read_intrinsics_file(const std::string& path) {
  EP_ASSIGN_OR_RETURN(std::string s, text::read_text_file(path, 1 << 16));
  return parse_intrinsics_text(s, path.c_str());
}

Expected<Eigen::Matrix4d> parse_matrix4_text(std::string_view text, const char* what) {
  int size = 0;
  EP_ASSIGN_OR_RETURN(Eigen::Matrix4d m, parse_matrix_text(text, what, &size));
  if (size != 4) return Status::error(StatusCode::kCorruptData, "%s: a 4x4 matrix is expected, found 3x3", what);
  return m;
}

Expected<Eigen::Matrix4d> read_matrix4_file(const std::string& path) {
  EP_ASSIGN_OR_RETURN(std::string s, text::read_text_file(path, 1 << 16));
  return parse_matrix4_text(s, path.c_str());
}

Expected<Eigen::Vector3d> read_vector3_file(const std::string& path) {
  EP_ASSIGN_OR_RETURN(std::string s, text::read_text_file(path, 1 << 16));
  double v[3];
  int n = 0;
  text::LineReader lines(s);
  std::string_view line;
  while (lines.next(&line)) {
    if (text::is_blank_or_comment(line)) continue;
    double row[3];
    int count = 0;
    if (!text::parse_numbers(line, row, 3, &count) || n + count > 3)
      return Status::error(StatusCode::kCorruptData, "%s: line %zu: three numbers in all are expected", path.c_str(),
                           lines.line_number());
    for (int i = 0; i < count; ++i) v[n++] = row[i];
  }
  if (n != 3) return Status::error(StatusCode::kCorruptData, "%s: %d numbers; three expected", path.c_str(), n);
  for (double x : v)
    if (!std::isfinite(x)) return Status::error(StatusCode::kCorruptData, "%s: non-finite value", path.c_str());
  return Eigen::Vector3d(v[0], v[1], v[2]);
}

}  // namespace ep::drivers
