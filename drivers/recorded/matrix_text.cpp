#include "recorded/matrix_text.h"

#include <cmath>

#include "recorded/text_numbers.h"

namespace ep::drivers {

Expected<Eigen::Matrix4d> parse_matrix_text(std::string_view text, const char* what, int* size_out) {
  text::LineReader lines(text);
  std::string_view line;
  double rows[4][4] = {};
  int n_rows = 0, n_cols = 0;
  while (lines.next(&line)) {
    if (text::is_blank_or_comment(line)) continue;
    double v[4];
    int count = 0;
    if (!text::parse_numbers(line, v, 4, &count))
      return Status::error(StatusCode::kCorruptData, "%s: line %zu is not a row of at most 4 numbers", what,
                           lines.line_number());
    if (n_rows == 0) {
      if (count != 3 && count != 4)
        return Status::error(StatusCode::kCorruptData, "%s: line %zu has %d numbers; a 3x3 or 4x4 matrix is expected",
                             what, lines.line_number(), count);
      n_cols = count;
    } else if (count != n_cols) {
      return Status::error(StatusCode::kCorruptData, "%s: line %zu has %d numbers, the first row had %d", what,
                           lines.line_number(), count, n_cols);
    }
    if (n_rows == n_cols)
      return Status::error(StatusCode::kCorruptData, "%s: more than %d rows (line %zu)", what, n_cols,
                           lines.line_number());
    for (int c = 0; c < count; ++c) {
      if (!std::isfinite(v[c]))
        return Status::error(StatusCode::kCorruptData, "%s: line %zu holds a non-finite value", what,
                             lines.line_number());
      rows[n_rows][c] = v[c];
    }
    ++n_rows;
  }
  if (n_rows == 0) return Status::error(StatusCode::kCorruptData, "%s: no matrix rows", what);
  if (n_rows != n_cols)
    return Status::error(StatusCode::kCorruptData, "%s: %d rows of %d numbers; a square 3x3 or 4x4 is expected", what,
                         n_rows, n_cols);
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  for (int r = 0; r < n_rows; ++r)
    for (int c = 0; c < n_cols; ++c) m(r, c) = rows[r][c];
  if (size_out) *size_out = n_rows;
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
  int count = 0;
  text::LineReader lines(s);
  std::string_view line;
  while (lines.next(&line)) {
    if (text::is_blank_or_comment(line)) continue;
    if (!text::parse_numbers(line, v, 3, &count) || count != 3)
      return Status::error(StatusCode::kCorruptData, "%s: line %zu: three numbers expected", path.c_str(),
                           lines.line_number());
    for (double x : v)
      if (!std::isfinite(x)) return Status::error(StatusCode::kCorruptData, "%s: non-finite value", path.c_str());
    return Eigen::Vector3d(v[0], v[1], v[2]);
  }
  return Status::error(StatusCode::kCorruptData, "%s: empty", path.c_str());
}

}  // namespace ep::drivers
