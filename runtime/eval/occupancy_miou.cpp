#include "embodied/eval/occupancy_miou.h"

#include <limits>

namespace ep::eval {

OccupancyMiou::OccupancyMiou(int num_classes)
    : num_classes_(num_classes), tp_(num_classes, 0), gt_(num_classes, 0), pred_(num_classes, 0) {}

Expected<OccupancyMiou> OccupancyMiou::create(int num_classes) {
  if (num_classes < 2 || num_classes > 255) {
    return Status::error(StatusCode::kInvalidArgument, "occupancy mIoU: %d classes, expected 2..255", num_classes);
  }
  return OccupancyMiou(num_classes);
}

Status OccupancyMiou::add_sample(std::span<const uint8_t> gt, std::span<const uint8_t> pred) {
  if (gt.size() != pred.size()) {
    return Status::error(StatusCode::kInvalidArgument, "occupancy mIoU sample %zu: %zu ground-truth cells, %zu predicted",
                         samples_, gt.size(), pred.size());
  }
  for (size_t i = 0; i < gt.size(); ++i) {
    if (gt[i] >= num_classes_ && gt[i] != kOccupancyIgnore) {
      return Status::error(StatusCode::kInvalidArgument, "occupancy mIoU sample %zu cell %zu: ground truth %u",
                           samples_, i, gt[i]);
    }
    if (pred[i] >= num_classes_) {
      return Status::error(StatusCode::kInvalidArgument, "occupancy mIoU sample %zu cell %zu: prediction %u",
                           samples_, i, pred[i]);
    }
  }
  for (size_t i = 0; i < gt.size(); ++i) {
    const uint8_t g = gt[i], p = pred[i];
    if (g == kOccupancyIgnore) continue;
    // Row 0: occupied against free.
    tp_[0] += (g != 0 && p != 0);
    gt_[0] += (g != 0);
    pred_[0] += (p != 0);
    if (g != 0) ++gt_[g];
    if (p != 0) ++pred_[p];
    if (g != 0 && g == p) ++tp_[g];
  }
  ++samples_;
  return Status::ok();
}

std::vector<OccupancyClassIou> OccupancyMiou::per_class() const {
  std::vector<OccupancyClassIou> out(num_classes_);
  for (int j = 0; j < num_classes_; ++j) {
    OccupancyClassIou& c = out[j];
    c.label = j;
    c.true_positive = tp_[j], c.ground_truth = gt_[j], c.predicted = pred_[j];
    const uint64_t uni = gt_[j] + pred_[j] - tp_[j];
    c.valid = uni > 0;
    c.iou = c.valid ? static_cast<double>(tp_[j]) / static_cast<double>(uni) : std::numeric_limits<double>::quiet_NaN();
  }
  return out;
}

double OccupancyMiou::mean_iou() const {
  double sum = 0;
  int n = 0;
  for (const OccupancyClassIou& c : per_class()) {
    if (c.valid) sum += c.iou, ++n;
  }
  return n ? sum / n : std::numeric_limits<double>::quiet_NaN();
}

Expected<std::vector<uint8_t>> occupancy_ground_truth(std::array<int, 3> shape, std::span<const OccupiedCell> cells,
                                                      std::span<const uint8_t> visible, int num_classes) {
  for (int k = 0; k < 3; ++k) {
    if (shape[k] <= 0) return Status::error(StatusCode::kInvalidArgument, "occupancy grid: shape[%d] = %d", k, shape[k]);
  }
  const size_t count = static_cast<size_t>(shape[0]) * shape[1] * shape[2];
  if (!visible.empty() && visible.size() != count) {
    return Status::error(StatusCode::kInvalidArgument, "occupancy grid: visibility mask has %zu cells, grid %zu",
                         visible.size(), count);
  }
  std::vector<uint8_t> grid(count, 0);
  for (size_t i = 0; i < cells.size(); ++i) {
    const OccupiedCell& c = cells[i];
    if (c.x < 0 || c.y < 0 || c.z < 0 || c.x >= shape[0] || c.y >= shape[1] || c.z >= shape[2]) {
      return Status::error(StatusCode::kInvalidArgument, "occupancy grid: row %zu cell (%d, %d, %d) outside %dx%dx%d", i,
                           c.x, c.y, c.z, shape[0], shape[1], shape[2]);
    }
    const size_t at = (static_cast<size_t>(c.x) * shape[1] + c.y) * shape[2] + c.z;
    grid[at] = (c.label >= 1 && c.label < num_classes) ? static_cast<uint8_t>(c.label) : kOccupancyIgnore;
  }
  for (size_t i = 0; i < visible.size(); ++i) {
    if (!visible[i]) grid[i] = kOccupancyIgnore;
  }
  return grid;
}

}  // namespace ep::eval
