#include "embodied/model/model_spec.h"

#include <string_view>

namespace ep::model {
namespace {

// Upper bounds that keep a hostile file from asking for absurd tensor lists.
constexpr int64_t kMaxChannels = 1 << 16;
constexpr int64_t kMaxBlocks = 64;
constexpr int64_t kMaxStages = 8;

Status bad(std::string_view key, const char* what) {
  return Status::error(StatusCode::kCorruptData, "hyper-parameter '%.*s' %s", int(key.size()), key.data(), what);
}

Expected<int64_t> count(const HyperTable& h, std::string_view key, int64_t lo, int64_t hi) {
  EP_ASSIGN_OR_RETURN(int64_t v, h.get_int(key));
  if (v < lo || v > hi) return bad(key, "is out of range");
  return v;
}

Expected<std::vector<int64_t>> counts(const HyperTable& h, std::string_view key, size_t len_lo, size_t len_hi,
                                      int64_t lo, int64_t hi) {
  EP_ASSIGN_OR_RETURN(std::vector<int64_t> v, h.get_int_list(key));
  if (v.size() < len_lo || v.size() > len_hi) return bad(key, "has the wrong number of values");
  for (int64_t x : v) {
    if (x < lo || x > hi) return bad(key, "has a value out of range");
  }
  return v;
}

Status need_floats(const HyperTable& h, std::string_view key, size_t len) {
  EP_ASSIGN_OR_RETURN(std::vector<double> v, h.get_float_list(key));
  if (v.size() != len) return bad(key, "has the wrong number of values");
  return Status::ok();
}

Status need_float(const HyperTable& h, std::string_view key) { return h.get_float(key).status(); }
Status need_int(const HyperTable& h, std::string_view key) { return h.get_int(key).status(); }
Status need_string(const HyperTable& h, std::string_view key) { return h.get_string(key).status(); }

// Widths shared by every kind.
struct Backbones {
  int64_t image_stem = 0;
  std::vector<int64_t> image_planes, image_blocks;
  int64_t sparse_in = 0, sparse_stem = 0;
  std::vector<int64_t> sparse_chans, sparse_blocks;
};

Expected<Backbones> read_backbones(const HyperTable& h) {
  Backbones b;
  EP_ASSIGN_OR_RETURN(b.image_stem, count(h, "image.stem_channels", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(b.image_planes, counts(h, "image.stage_planes", 1, kMaxStages, 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(b.image_blocks, counts(h, "image.stage_blocks", 1, kMaxStages, 1, kMaxBlocks));
  if (b.image_blocks.size() != b.image_planes.size()) return bad("image.stage_blocks", "does not match image.stage_planes");
  EP_ASSIGN_OR_RETURN(b.sparse_in, count(h, "sparse.in_channels", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(b.sparse_stem, count(h, "sparse.stem_channels", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(b.sparse_chans, counts(h, "sparse.stage_channels", 1, kMaxStages, 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(b.sparse_blocks, counts(h, "sparse.stage_blocks", 1, kMaxStages, 1, kMaxBlocks));
  if (b.sparse_blocks.size() != b.sparse_chans.size()) return bad("sparse.stage_blocks", "does not match sparse.stage_channels");
  return b;
}

Status check_common(const HyperTable& h) {
  EP_RETURN_IF_ERROR(count(h, "image.height", 1, 1 << 14).status());
  EP_RETURN_IF_ERROR(count(h, "image.width", 1, 1 << 14).status());
  EP_RETURN_IF_ERROR(need_floats(h, "image.mean", 3));
  EP_RETURN_IF_ERROR(need_floats(h, "image.std", 3));
  EP_RETURN_IF_ERROR(need_int(h, "image.bgr_to_rgb"));
  EP_RETURN_IF_ERROR(need_int(h, "image.pad_size_divisor"));
  EP_RETURN_IF_ERROR(count(h, "points.per_view", 1, int64_t(1) << 32).status());
  EP_RETURN_IF_ERROR(need_int(h, "points.use_xyz_feat"));
  EP_RETURN_IF_ERROR(need_float(h, "bn.eps"));
  EP_RETURN_IF_ERROR(need_float(h, "sparse.instance_norm_eps"));
  return Status::ok();
}

// Each name in `modes` must have its keys; default_mode must be one of them.
Status check_modes(const HyperTable& h, bool has_prune) {
  EP_ASSIGN_OR_RETURN(std::vector<std::string> modes, h.get_string_list("modes"));
  if (modes.empty()) return bad("modes", "is empty");
  EP_ASSIGN_OR_RETURN(std::string def, h.get_string("default_mode"));
  bool found = false;
  for (const std::string& m : modes) {
    found = found || m == def;
    const std::string p = "mode." + m + ".";
    EP_RETURN_IF_ERROR(count(h, p + "n_views", 1, 1 << 16).status());
    EP_RETURN_IF_ERROR(count(h, p + "max_points", 0, int64_t(1) << 32).status());
    if (has_prune) EP_RETURN_IF_ERROR(count(h, p + "pts_prune_threshold", 1, int64_t(1) << 32).status());
  }
  if (!found) return bad("default_mode", "is not one of 'modes'");
  return Status::ok();
}

class TensorList {
 public:
  void add(std::string name, std::vector<uint64_t> shape) { list.push_back({std::move(name), std::move(shape)}); }
  // A conv whose batch norm was folded (or that has its own bias): weight then `<stem>.bias`.
  void conv(const std::string& key, std::vector<uint64_t> shape, uint64_t out_channels) {
    add(key, std::move(shape));
    add(key.substr(0, key.rfind('.')) + ".bias", {out_channels});
  }
  std::vector<TensorSpec> list;
};

using u64 = uint64_t;

void resnet50_2d(TensorList& t, const Backbones& b) {
  const std::string p = "backbone.";
  t.conv(p + "conv1.weight", {u64(b.image_stem), 3, 7, 7}, b.image_stem);
  u64 cin = b.image_stem;
  for (size_t s = 0; s < b.image_planes.size(); ++s) {
    const u64 planes = b.image_planes[s];
    const int stride = s == 0 ? 1 : 2;
    for (int64_t k = 0; k < b.image_blocks[s]; ++k) {
      const std::string lp = p + "layer" + std::to_string(s + 1) + "." + std::to_string(k) + ".";
      t.conv(lp + "conv1.weight", {planes, cin, 1, 1}, planes);
      t.conv(lp + "conv2.weight", {planes, planes, 3, 3}, planes);
      t.conv(lp + "conv3.weight", {4 * planes, planes, 1, 1}, 4 * planes);
      if (k == 0 && (stride != 1 || cin != 4 * planes)) t.conv(lp + "downsample.0.weight", {4 * planes, cin, 1, 1}, 4 * planes);
      cin = 4 * planes;
    }
  }
}

void mink_resnet(TensorList& t, const Backbones& b) {
  const std::string p = "backbone_3d.";
  t.add(p + "conv1.kernel", {27, u64(b.sparse_in), u64(b.sparse_stem)});
  t.add(p + "norm1.weight", {u64(b.sparse_stem)});
  t.add(p + "norm1.bias", {u64(b.sparse_stem)});
  u64 c = b.sparse_stem;
  for (size_t s = 0; s < b.sparse_chans.size(); ++s) {
    const u64 planes = b.sparse_chans[s];
    for (int64_t k = 0; k < b.sparse_blocks[s]; ++k) {
      const std::string lp = p + "layer" + std::to_string(s + 1) + "." + std::to_string(k) + ".";
      t.conv(lp + "conv1.kernel", {27, c, planes}, planes);
      t.conv(lp + "conv2.kernel", {27, planes, planes}, planes);
      if (k == 0) t.conv(lp + "downsample.0.kernel", {1, c, planes}, planes);
      c = planes;
    }
  }
}

void mink_top_down(TensorList& t, const std::string& p, const std::vector<int64_t>& in, u64 out) {
  for (size_t i = 0; i < in.size(); ++i) {
    const std::string n = std::to_string(i);
    if (i > 0) {
      const u64 c = in[i], cp = in[i - 1];
      t.conv(p + "up_block_" + n + ".0.kernel", {8, c, cp}, cp);
      t.conv(p + "up_block_" + n + ".3.kernel", {27, cp, cp}, cp);
    }
    t.conv(p + "out_block_" + n + ".0.kernel", {27, u64(in[i]), out}, out);
  }
}

Status check_fused(std::string_view key, const std::vector<int64_t>& fused, const Backbones& b) {
  if (fused.size() != b.sparse_chans.size() || fused.size() != b.image_planes.size()) {
    return bad(key, "needs one width per backbone stage");
  }
  for (size_t i = 0; i < fused.size(); ++i) {
    if (fused[i] != b.sparse_chans[i] + 4 * b.image_planes[i]) {
      return bad(key, "is not sparse.stage_channels + 4 * image.stage_planes (fused [sparse, image])");
    }
  }
  return Status::ok();
}

Expected<std::vector<TensorSpec>> detection(const HyperTable& h) {
  EP_RETURN_IF_ERROR(check_common(h));
  EP_RETURN_IF_ERROR(need_float(h, "voxel_size"));
  EP_RETURN_IF_ERROR(count(h, "test.nms_pre", 1, int64_t(1) << 32).status());
  EP_RETURN_IF_ERROR(need_float(h, "test.iou_thr"));
  EP_RETURN_IF_ERROR(need_float(h, "test.score_thr"));
  EP_RETURN_IF_ERROR(check_modes(h, true));
  EP_ASSIGN_OR_RETURN(Backbones b, read_backbones(h));
  EP_ASSIGN_OR_RETURN(std::vector<int64_t> in, counts(h, "head.in_channels", 1, kMaxStages, 1, 2 * kMaxChannels));
  EP_RETURN_IF_ERROR(check_fused("head.in_channels", in, b));
  EP_ASSIGN_OR_RETURN(const u64 out, count(h, "head.out_channels", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(const u64 reg, count(h, "head.num_reg_outs", 1, 64));
  EP_ASSIGN_OR_RETURN(const u64 classes, count(h, "num_classes", 1, 100000));
  TensorList t;
  resnet50_2d(t, b);
  mink_resnet(t, b);
  mink_top_down(t, "bbox_head.", in, out);
  t.add("bbox_head.conv_center.kernel", {out, 1});
  t.add("bbox_head.conv_reg.kernel", {out, reg});
  t.conv("bbox_head.conv_cls.kernel", {out, classes}, classes);
  for (size_t i = 0; i < in.size(); ++i) t.add("bbox_head.scales." + std::to_string(i) + ".scale", {});
  return t.list;
}

Expected<std::vector<TensorSpec>> occupancy(const HyperTable& h) {
  EP_RETURN_IF_ERROR(check_common(h));
  EP_RETURN_IF_ERROR(need_floats(h, "grid.point_cloud_range", 6));
  EP_RETURN_IF_ERROR(need_floats(h, "grid.prior_range", 6));
  EP_RETURN_IF_ERROR(counts(h, "grid.n_voxels", 3, 3, 1, 4096).status());
  EP_RETURN_IF_ERROR(need_floats(h, "grid.origin", 3));
  EP_RETURN_IF_ERROR(need_floats(h, "sparse.voxel_size", 3));
  EP_RETURN_IF_ERROR(count(h, "sparse.voxel_stride", 1, 1 << 16).status());
  EP_RETURN_IF_ERROR(need_int(h, "points.range_filter_min_points"));
  EP_RETURN_IF_ERROR(check_modes(h, false));
  EP_ASSIGN_OR_RETURN(Backbones b, read_backbones(h));
  EP_ASSIGN_OR_RETURN(const u64 fpn, count(h, "fpn.out_channels", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(const int64_t used_level, count(h, "fpn.used_level", 0, 0));  // only P2 is supported
  (void)used_level;
  EP_ASSIGN_OR_RETURN(const int64_t c0, count(h, "neck.in_channels", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(std::vector<int64_t> nblocks, counts(h, "neck.n_blocks", 1, 6, 1, kMaxBlocks));
  EP_ASSIGN_OR_RETURN(const u64 out, count(h, "neck.out_channels", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(const u64 classes, count(h, "num_classes", 1, 100000));
  if (c0 != int64_t(fpn) + b.sparse_chans.back()) {
    return bad("neck.in_channels", "is not fpn.out_channels + the last sparse width ([image, points] volume)");
  }
  TensorList t;
  resnet50_2d(t, b);
  for (size_t i = 0; i < b.image_planes.size(); ++i) {
    t.conv("neck.lateral_convs." + std::to_string(i) + ".conv.weight", {fpn, 4 * u64(b.image_planes[i]), 1, 1}, fpn);
  }
  t.conv("neck.fpn_convs.0.conv.weight", {fpn, fpn, 3, 3}, fpn);
  mink_resnet(t, b);
  std::vector<u64> ch;
  for (size_t i = 0; i < nblocks.size(); ++i) ch.push_back(u64(c0) << i);
  for (size_t i = 0; i < nblocks.size(); ++i) {
    const std::string n = std::to_string(i);
    for (int64_t k = 0; k < nblocks[i]; ++k) {
      const std::string lp = "neck_3d.down_layer_" + n + "." + std::to_string(k) + ".";
      const u64 cin = (i > 0 && k == 0) ? ch[i - 1] : ch[i];
      t.conv(lp + "conv1.weight", {ch[i], cin, 3, 3, 3}, ch[i]);
      t.conv(lp + "conv2.weight", {ch[i], ch[i], 3, 3, 3}, ch[i]);
      if (i > 0 && k == 0) t.conv(lp + "downsample.0.weight", {ch[i], cin, 1, 1, 1}, ch[i]);
    }
    if (i > 0) {
      t.conv("neck_3d.up_block_" + n + ".0.weight", {ch[i], ch[i - 1], 2, 2, 2}, ch[i - 1]);
      t.conv("neck_3d.up_block_" + n + ".3.weight", {ch[i - 1], ch[i - 1], 3, 3, 3}, ch[i - 1]);
    }
    if (i == 0) t.conv("neck_3d.out_block_0.0.weight", {out, ch[0], 3, 3, 3}, out);
  }
  t.add("bbox_head.occ.0.weight", {classes, out, 1, 1, 1});
  return t.list;
}

Expected<std::vector<TensorSpec>> grounding(const HyperTable& h) {
  EP_RETURN_IF_ERROR(check_common(h));
  EP_RETURN_IF_ERROR(need_float(h, "voxel_size"));
  EP_RETURN_IF_ERROR(count(h, "n_views", 1, 1 << 16).status());
  EP_RETURN_IF_ERROR(count(h, "max_points", 0, int64_t(1) << 32).status());
  EP_RETURN_IF_ERROR(count(h, "neck.pts_prune_threshold", 1, int64_t(1) << 32).status());
  EP_RETURN_IF_ERROR(need_int(h, "text.pad_token_id"));
  EP_RETURN_IF_ERROR(need_int(h, "text.bos_token_id"));
  EP_RETURN_IF_ERROR(need_int(h, "text.eos_token_id"));
  EP_RETURN_IF_ERROR(count(h, "text.max_text_len", 1, 1 << 16).status());
  EP_RETURN_IF_ERROR(need_string(h, "text.hidden_act"));
  EP_RETURN_IF_ERROR(need_float(h, "text.layer_norm_eps"));
  EP_RETURN_IF_ERROR(count(h, "decoder.num_queries", 1, 1 << 16).status());
  EP_RETURN_IF_ERROR(need_float(h, "decoder.layer_norm_eps"));
  EP_RETURN_IF_ERROR(need_string(h, "head.box_coder"));
  EP_RETURN_IF_ERROR(need_float(h, "head.min_size"));
  EP_ASSIGN_OR_RETURN(Backbones b, read_backbones(h));
  EP_ASSIGN_OR_RETURN(std::vector<int64_t> in, counts(h, "neck.in_channels", 1, kMaxStages, 1, 2 * kMaxChannels));
  EP_RETURN_IF_ERROR(check_fused("neck.in_channels", in, b));
  EP_ASSIGN_OR_RETURN(const u64 nout, count(h, "neck.out_channels", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(const u64 ncls, count(h, "neck.num_classes", 1, 1024));
  EP_ASSIGN_OR_RETURN(const u64 V, count(h, "text.vocab_size", 1, 1 << 20));
  EP_ASSIGN_OR_RETURN(const u64 P, count(h, "text.max_position_embeddings", 1, 1 << 16));
  EP_ASSIGN_OR_RETURN(const u64 T, count(h, "text.type_vocab_size", 1, 1 << 10));
  EP_ASSIGN_OR_RETURN(const u64 H, count(h, "text.hidden_size", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(const int64_t L, count(h, "text.num_layers", 1, kMaxBlocks));
  EP_ASSIGN_OR_RETURN(const u64 I, count(h, "text.intermediate_size", 1, 4 * kMaxChannels));
  EP_ASSIGN_OR_RETURN(const int64_t text_heads, count(h, "text.num_heads", 1, 1024));
  EP_ASSIGN_OR_RETURN(const int64_t DL, count(h, "decoder.num_layers", 1, kMaxBlocks));
  EP_ASSIGN_OR_RETURN(const u64 D, count(h, "decoder.embed_dims", 1, kMaxChannels));
  EP_ASSIGN_OR_RETURN(const u64 F, count(h, "decoder.ffn_channels", 1, 4 * kMaxChannels));
  EP_ASSIGN_OR_RETURN(const int64_t dec_heads, count(h, "decoder.num_heads", 1, 1024));
  EP_ASSIGN_OR_RETURN(const u64 R, count(h, "head.num_reg_outs", 1, 64));
  EP_RETURN_IF_ERROR(count(h, "head.num_pred_layers", 1, kMaxBlocks).status());
  if (H % u64(text_heads) != 0) return bad("text.num_heads", "does not divide text.hidden_size");
  if (D % u64(dec_heads) != 0) return bad("decoder.num_heads", "does not divide decoder.embed_dims");
  TensorList t;
  resnet50_2d(t, b);
  mink_resnet(t, b);
  mink_top_down(t, "neck_3d.", in, nout);
  t.conv("neck_3d.conv_cls.kernel", {nout, ncls}, ncls);
  const std::string e = "text_encoder.embeddings.";
  t.add(e + "word_embeddings.weight", {V, H});
  t.add(e + "position_embeddings.weight", {P, H});
  t.add(e + "token_type_embeddings.weight", {T, H});
  t.add(e + "LayerNorm.weight", {H});
  t.add(e + "LayerNorm.bias", {H});
  for (int64_t i = 0; i < L; ++i) {
    const std::string lp = "text_encoder.encoder.layer." + std::to_string(i) + ".";
    for (const char* n : {"query", "key", "value"}) t.conv(lp + "attention.self." + n + ".weight", {H, H}, H);
    t.conv(lp + "attention.output.dense.weight", {H, H}, H);
    t.add(lp + "attention.output.LayerNorm.weight", {H});
    t.add(lp + "attention.output.LayerNorm.bias", {H});
    t.conv(lp + "intermediate.dense.weight", {I, H}, I);
    t.conv(lp + "output.dense.weight", {H, I}, H);
    t.add(lp + "output.LayerNorm.weight", {H});
    t.add(lp + "output.LayerNorm.bias", {H});
  }
  t.conv("text_feat_map.weight", {D, H}, D);
  for (int64_t i = 0; i < DL; ++i) {
    const std::string lp = "decoder.layers." + std::to_string(i) + ".";
    for (const char* a : {"self_attn", "cross_attn_text", "cross_attn"}) {
      const std::string ap = lp + a + ".attn.";
      t.add(ap + "in_proj_weight", {3 * D, D});
      t.add(ap + "in_proj_bias", {3 * D});
      t.conv(ap + "out_proj.weight", {D, D}, D);
    }
    t.conv(lp + "ffn.layers.0.0.weight", {F, D}, F);
    t.conv(lp + "ffn.layers.1.weight", {D, F}, D);
    for (int n = 0; n < 4; ++n) {
      t.add(lp + "norms." + std::to_string(n) + ".weight", {D});
      t.add(lp + "norms." + std::to_string(n) + ".bias", {D});
    }
  }
  for (const char* pe : {"decoder.self_posembed.", "decoder.cross_posembed."}) {
    const u64 cin = std::string_view(pe) == "decoder.self_posembed." ? 9 : 3;
    t.conv(std::string(pe) + "position_embedding_head.0.weight", {D, cin, 1}, D);
    t.conv(std::string(pe) + "position_embedding_head.3.weight", {D, D, 1}, D);
  }
  t.add("decoder.norm.weight", {D});
  t.add("decoder.norm.bias", {D});
  t.add("bbox_head.cls_branches.0.bias", {1});
  t.conv("bbox_head.reg_branches.0.0.weight", {D, D}, D);
  t.conv("bbox_head.reg_branches.0.2.weight", {D, D}, D);
  t.conv("bbox_head.reg_branches.0.4.weight", {R, D}, R);
  return t.list;
}

}  // namespace

Expected<std::vector<TensorSpec>> expected_tensors(ModelKind kind, const HyperTable& hyper) {
  switch (kind) {
    case ModelKind::kDetection: return detection(hyper);
    case ModelKind::kOccupancy: return occupancy(hyper);
    case ModelKind::kGrounding: return grounding(hyper);
  }
  return Status(StatusCode::kCorruptData, "unknown model kind");
}

Status check_hyper(ModelKind kind, const HyperTable& hyper) { return expected_tensors(kind, hyper).status(); }

}  // namespace ep::model
