#!/usr/bin/env python3
"""Converter and random-checkpoint tests (tiny widths only).

  test_convert.py FIXTURE_DIR ROUNDTRIP_CHECK EMBODIED

FIXTURE_DIR is what make_tiny_models.py wrote. Checks:
  * round trip: converter -> file -> C++ loader gives exactly the converter's tensors
    (bit-exact fp32, fp16 within rounding), for every kind;
  * batch-norm folding against the unfolded PyTorch layers (2D, 3D, transposed, Conv1d, ME);
  * refusals with clear messages (missing, unexpected, mis-shaped keys, wrong kind, no vocab,
    bad overrides, config.json mismatch) and a reduced-width checkpoint converting as 'custom';
  * the random checkpoints: seeded, BN and LayerNorms not identity, the classification prior.
"""

import io
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest
from contextlib import redirect_stderr

import numpy as np
import torch
import torch.nn.functional as F

HERE = os.path.dirname(os.path.abspath(__file__))
TOOLS = os.path.join(HERE, "..", "..", "tools")
sys.path.insert(0, TOOLS)
import convert_checkpoint as cc  # noqa: E402
import make_random_checkpoint as mrc  # noqa: E402
import model_defs as md  # noqa: E402
import model_file as mf  # noqa: E402

FIXTURE, CHECK, EMBODIED = sys.argv[1], sys.argv[2], sys.argv[3]
PY = sys.executable


def sd_of(kind):
    return torch.load(os.path.join(FIXTURE, f"{kind}.pth"), map_location="cpu")["state_dict"]


def reader(kind, suffix=""):
    return mf.ModelFileReader(os.path.join(FIXTURE, f"{kind}{suffix}.epm"))


def quiet_convert(*args, **kw):
    with redirect_stderr(io.StringIO()):
        return cc.convert(*args, **kw)


def bn_eval(x, sd, prefix, dims):
    """Applies a frozen BatchNorm with the checkpoint's statistics via torch's own module."""
    c = sd[prefix + ".weight"].numel()
    bn = {1: torch.nn.BatchNorm1d, 2: torch.nn.BatchNorm2d, 3: torch.nn.BatchNorm3d}[dims](c, eps=1e-5)
    bn.load_state_dict({k: sd[prefix + "." + k] for k in ("weight", "bias", "running_mean", "running_var",
                                                         "num_batches_tracked")})
    return bn.eval()(x)


class RoundTrip(unittest.TestCase):
    def test_loader_returns_the_converter_tensors(self):
        for kind in md.KINDS:
            r = subprocess.run([CHECK, os.path.join(FIXTURE, f"{kind}.epm"), os.path.join(FIXTURE, f"{kind}.tensors")],
                               capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr + r.stdout)
            self.assertIn("0 mismatches", r.stdout)
        r = subprocess.run([CHECK, os.path.join(FIXTURE, "grounding-fp16.epm"),
                            os.path.join(FIXTURE, "grounding.tensors")], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr + r.stdout)
        self.assertIn(" 0 fp32 and 563 fp16", r.stdout)

    def test_file_carries_definition_and_vocab(self):
        d = reader("detection")
        self.assertEqual((d.kind, d.variant, len(d.class_names)), ("detection", "tiny", 284))
        self.assertEqual(d.class_names[:2], ["adhesive tape", "air conditioner"])
        self.assertEqual(d.hyper["mode.continuous.pts_prune_threshold"], 20000)
        self.assertEqual(d.hyper["mode.multiview.pts_prune_threshold"], 100000)
        o = reader("occupancy")
        self.assertEqual((o.class_names[0], o.class_names[1], len(o.class_names)), ("empty", "floor", 81))
        g = reader("grounding")
        self.assertEqual((g.hyper["text.num_heads"], g.hyper["decoder.num_heads"]), (12, 8))
        self.assertIn("vocab.json", g.blobs)
        self.assertIn("merges.txt", g.blobs)
        self.assertEqual(len(json.loads(g.blobs["vocab.json"])), 50265)


class Folding(unittest.TestCase):
    """Folded layers in the file against the unfolded layers run by PyTorch."""

    def assertClose(self, a, b, what):
        err = (a - b).abs().max().item()
        scale = b.abs().max().item()
        self.assertLess(err, 1e-5 * max(1.0, scale), f"{what}: max error {err} (scale {scale})")

    def test_dense_2d_conv_bn(self):
        sd, r = sd_of("detection"), reader("detection")
        g = torch.Generator().manual_seed(0)
        for key, bn, stride, pad in (("backbone.conv1.weight", "backbone.bn1", 2, 3),
                                     ("backbone.layer2.0.conv2.weight", "backbone.layer2.0.bn2", 2, 1),
                                     ("backbone.layer1.0.downsample.0.weight", "backbone.layer1.0.downsample.1", 1, 0)):
            w = sd[key]
            x = torch.randn(1, w.shape[1], 17, 19, generator=g)
            ref = bn_eval(F.conv2d(x, w, stride=stride, padding=pad), sd, bn, 2)
            wf = torch.from_numpy(r.tensor(key).copy())
            bf = torch.from_numpy(r.tensor(key[:-len(".weight")] + ".bias").copy())
            self.assertClose(F.conv2d(x, wf, bf, stride=stride, padding=pad), ref, key)

    def test_dense_3d_and_transposed_conv_bn(self):
        sd, r = sd_of("occupancy"), reader("occupancy")
        g = torch.Generator().manual_seed(1)
        key, bn = "neck_3d.down_layer_0.0.conv1.weight", "neck_3d.down_layer_0.0.norm1"
        x = torch.randn(1, sd[key].shape[1], 6, 5, 4, generator=g)
        ref = bn_eval(F.conv3d(x, sd[key], padding=1), sd, bn, 3)
        got = F.conv3d(x, torch.from_numpy(r.tensor(key).copy()),
                       torch.from_numpy(r.tensor("neck_3d.down_layer_0.0.conv1.bias").copy()), padding=1)
        self.assertClose(got, ref, key)
        key, bn = "neck_3d.up_block_1.0.weight", "neck_3d.up_block_1.1"
        x = torch.randn(1, sd[key].shape[0], 3, 4, 2, generator=g)
        ref = bn_eval(F.conv_transpose3d(x, sd[key], stride=2), sd, bn, 3)
        got = F.conv_transpose3d(x, torch.from_numpy(r.tensor(key).copy()),
                                 torch.from_numpy(r.tensor("neck_3d.up_block_1.0.bias").copy()), stride=2)
        self.assertClose(got, ref, key)

    def test_sparse_kernels_bn(self):
        """ME convolution = sum over kernel offsets of rows @ W[k]; BN1d on the output rows."""
        sd, r = sd_of("detection"), reader("detection")
        g = torch.Generator().manual_seed(2)
        for key, bn in (("backbone_3d.layer2.0.conv1.kernel", "backbone_3d.layer2.0.norm1.bn"),
                        ("backbone_3d.layer3.0.downsample.0.kernel", "backbone_3d.layer3.0.downsample.1.bn"),
                        ("bbox_head.up_block_2.0.kernel", "bbox_head.up_block_2.1.bn"),
                        ("bbox_head.out_block_3.0.kernel", "bbox_head.out_block_3.1.bn")):
            k = sd[key]
            rows = torch.randn(k.shape[0], 13, k.shape[1], generator=g)  # one input row set per offset
            present = torch.rand(k.shape[0], 13, 1, generator=g) < 0.4   # most neighbours absent
            x = rows * present
            ref = bn_eval(torch.einsum("kni,kio->no", x, k), sd, bn, 1)
            kf = torch.from_numpy(r.tensor(key).copy())
            bf = torch.from_numpy(r.tensor(key[:-len(".kernel")] + ".bias").copy())
            self.assertClose(torch.einsum("kni,kio->no", x, kf) + bf, ref, key)
            # A row with no contributing input is exactly the folded bias.
            self.assertClose(torch.einsum("kni,kio->no", torch.zeros_like(x), kf) + bf,
                             bn_eval(torch.zeros(13, k.shape[2]), sd, bn, 1), key + " (empty row)")

    def test_conv1d_with_bias_and_bn(self):
        sd, r = sd_of("grounding"), reader("grounding")
        p = "decoder.self_posembed.position_embedding_head."
        x = torch.randn(2, 9, 7, generator=torch.Generator().manual_seed(3))
        ref = bn_eval(F.conv1d(x, sd[p + "0.weight"], sd[p + "0.bias"]), sd, p + "1", 1)
        got = F.conv1d(x, torch.from_numpy(r.tensor(p + "0.weight").copy()), torch.from_numpy(r.tensor(p + "0.bias").copy()))
        self.assertClose(got, ref, p + "0")

    def test_unfolded_tensors_are_copied_exactly(self):
        sd, r = sd_of("detection"), reader("detection")
        self.assertTrue(np.array_equal(r.tensor("backbone_3d.norm1.weight"), sd["backbone_3d.norm1.weight"].numpy().ravel()))
        self.assertTrue(np.array_equal(r.tensor("bbox_head.conv_cls.bias"), sd["bbox_head.conv_cls.bias"].numpy().ravel()))
        self.assertEqual(r.tensor("bbox_head.scales.0.scale").shape, ())
        self.assertNotIn("backbone.bn1.weight", r.tensors)


class Refusals(unittest.TestCase):
    def convert_error(self, kind, sd, **kw):
        with tempfile.TemporaryDirectory() as t, self.assertRaises(cc.ConversionError) as cm:
            quiet_convert(kind, sd, os.path.join(t, "x.epm"), **kw)
        return str(cm.exception)

    def test_missing_unexpected_misshaped(self):
        sd = dict(sd_of("detection"))
        del sd["backbone_3d.layer2.1.conv2.kernel"]
        sd["bbox_head.extra.weight"] = torch.zeros(3)
        sd["backbone.layer1.0.bn1.running_var"] = torch.ones(5)
        msg = self.convert_error("detection", sd)
        self.assertIn("missing keys (1):\n    backbone_3d.layer2.1.conv2.kernel", msg)
        self.assertIn("unexpected keys (1):\n    bbox_head.extra.weight", msg)
        self.assertIn("backbone.layer1.0.bn1.running_var: checkpoint [5], expected [2]", msg)

    def test_wrong_kind(self):
        msg = self.convert_error("occupancy", sd_of("detection"))
        self.assertIn("missing keys", msg)
        self.assertIn("neck.lateral_convs.0.conv.weight", msg)
        self.assertIn("is --kind occupancy right?", msg)

    def test_grounding_needs_vocab(self):
        r = subprocess.run([PY, os.path.join(TOOLS, "convert_checkpoint.py"), "--kind", "grounding", "--checkpoint",
                            os.path.join(FIXTURE, "grounding.pth"), "--out", os.path.join(FIXTURE, "never.epm")],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 1)
        self.assertIn("grounding needs --vocab DIR", r.stderr)

    def test_shared_head_must_be_shared(self):
        sd = dict(sd_of("grounding"))
        sd["bbox_head.reg_branches.3.4.bias"] = sd["bbox_head.reg_branches.3.4.bias"] + 1
        msg = self.convert_error("grounding", sd, vocab_dir=self.vocab())
        self.assertIn("bbox_head.reg_branches.3.4.bias differs from bbox_head.reg_branches.0.4.bias", msg)

    def vocab(self):
        import make_tiny_models
        return make_tiny_models.make_vocab_dir(FIXTURE)

    def test_config_json_is_checked_and_gives_heads(self):
        with tempfile.TemporaryDirectory() as t:
            src = self.vocab()
            for n in ("vocab.json", "merges.txt"):
                with open(os.path.join(src, n), "rb") as a, open(os.path.join(t, n), "wb") as b:
                    b.write(a.read())
            with open(os.path.join(t, "config.json"), "w") as f:
                json.dump({"hidden_size": 768, "num_attention_heads": 12}, f)
            msg = self.convert_error("grounding", sd_of("grounding"), vocab_dir=t)
            self.assertIn("config.json hidden_size = 768 but the checkpoint has text.hidden_size = 96", msg)
            with open(os.path.join(t, "config.json"), "w") as f:
                json.dump({"hidden_size": 96, "num_attention_heads": 6, "layer_norm_eps": 1e-12}, f)
            out = os.path.join(t, "g.epm")
            s = quiet_convert("grounding", sd_of("grounding"), out, vocab_dir=t)
            self.assertEqual(s["variant"], "custom")
            g = mf.ModelFileReader(out)
            self.assertEqual((g.hyper["text.num_heads"], g.hyper["text.layer_norm_eps"]), (6, 1e-12))
            self.assertIn("config.json", g.blobs)

    def test_overrides(self):
        with tempfile.TemporaryDirectory() as t:
            ov = os.path.join(t, "ov.json")
            for body, want in (({"test.score_thr": 0.05, "mode.multiview.n_views": 20, "comment": "x"}, None),
                               ({"num_classes": 10}, "read from the checkpoint's tensor shapes"),
                               ({"test.nms_pre": 0.5}, "'test.nms_pre' must be int"),
                               ({"no.such.key": 1}, "unknown hyper-parameter 'no.such.key'")):
                with open(ov, "w") as f:
                    json.dump(body, f)
                if want:
                    self.assertIn(want, self.convert_error("detection", sd_of("detection"), overrides_path=ov))
                else:
                    out = os.path.join(t, "d.epm")
                    quiet_convert("detection", sd_of("detection"), out, overrides_path=ov)
                    h = mf.ModelFileReader(out).hyper
                    self.assertEqual((h["test.score_thr"], h["mode.multiview.n_views"]), (0.05, 20))

    def test_reduced_width_checkpoint_converts_as_custom(self):
        h = md.variant_hyper("detection", "tiny")
        h.update({"image.stem_channels": 4, "image.stage_planes": [4, 8, 16, 32], "sparse.stem_channels": 16,
                  "sparse.stage_channels": [16, 32, 64, 128], "head.in_channels": [32, 64, 128, 256],
                  "head.out_channels": 8, "image.stage_blocks": [1, 1, 2, 1], "sparse.stage_blocks": [1, 2, 1, 1]})
        sd = mrc.random_state_dict("detection", h, 5)
        with tempfile.TemporaryDirectory() as t:
            out, dump = os.path.join(t, "c.epm"), os.path.join(t, "c.tensors")
            s = quiet_convert("detection", sd, out, dump_dir=dump)
            self.assertEqual(s["variant"], "custom")
            self.assertEqual(s["hyper"]["sparse.stage_blocks"], [1, 2, 1, 1])
            r = subprocess.run([CHECK, out, dump], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)

    def test_cli_ignores_other_top_level_entries_and_writes_fp16(self):
        with tempfile.TemporaryDirectory() as t:
            out = os.path.join(t, "d16.epm")
            r = subprocess.run([PY, os.path.join(TOOLS, "convert_checkpoint.py"), "--kind", "detection",
                                "--checkpoint", os.path.join(FIXTURE, "detection.pth"), "--out", out,
                                "--dtype", "fp16"], capture_output=True, text=True)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("convert: done", r.stderr)
            d = mf.ModelFileReader(out)
            self.assertTrue(all(v[0] == 2 for v in d.tensors.values()))


class RandomCheckpoints(unittest.TestCase):
    def test_seeded_and_meaningful(self):
        h = md.variant_hyper("detection", "tiny")
        a = mrc.random_state_dict("detection", h, 7)
        b = mrc.random_state_dict("detection", h, 7)
        c = mrc.random_state_dict("detection", h, 8)
        self.assertTrue(all(torch.equal(a[k], b[k]) for k in a))
        self.assertFalse(torch.equal(a["backbone.conv1.weight"], c["backbone.conv1.weight"]))
        var = a["backbone.layer1.0.bn3.running_var"]
        self.assertTrue(bool((var > 0).all()) and not torch.allclose(var, torch.ones_like(var)))
        self.assertFalse(torch.allclose(a["backbone.layer1.0.bn3.weight"], torch.ones(64 // 8)))
        self.assertTrue(torch.allclose(a["bbox_head.conv_cls.bias"], torch.full((1, 284), -math.log(99))))
        self.assertGreater(a["bbox_head.conv_reg.kernel"].abs().max().item(), 0.05)
        g = sd_of("grounding")
        self.assertFalse(torch.allclose(g["decoder.norm.weight"], torch.ones(32)))
        self.assertGreater(g["bbox_head.reg_branches.0.4.weight"].abs().max().item(), 0.05)
        self.assertAlmostEqual(g["bbox_head.cls_branches.0.bias"].item(), -4.59512, places=4)

    def test_every_kind_meaningful(self):
        # issue 3 and CONFIRMED.md 8/16: BN statistics and affine random (running_var > 0), every
        # LayerNorm and regression layer random, classification biases at the prior, all finite
        for kind in md.KINDS:
            sd = sd_of(kind)
            entries = md.layout(kind, md.variant_hyper(kind, "tiny"))
            self.assertTrue(all(torch.isfinite(v).all() for v in sd.values() if v.is_floating_point()), kind)
            bns = [e.bn for e in entries if isinstance(e, md.Conv) and e.bn]
            self.assertGreater(len(bns), 10, kind)
            for b in bns:
                w, bias, mean, var = (sd[f"{b}.{n}"] for n in ("weight", "bias", "running_mean", "running_var"))
                self.assertTrue(bool((var > 0).all()), b)
                for t, ident in ((w, 1.0), (bias, 0.0), (mean, 0.0), (var, 1.0)):
                    self.assertGreater((t - ident).abs().mean().item(), 0.02, b)
            norms = [e.key for e in entries if isinstance(e, md.Param) and e.init == "ln_weight"]
            for k in norms:
                self.assertGreater((sd[k] - 1).abs().mean().item(), 0.05, k)
                self.assertGreater(sd[k.replace("weight", "bias")].abs().mean().item(), 0.02, k)
            for e in entries:
                if isinstance(e, md.Conv) and e.bias_init == "prior":
                    self.assertTrue(torch.allclose(sd[e.bias_key], torch.tensor(mrc.PRIOR)), e.key)
                if isinstance(e, md.Conv) and e.init == "reg":
                    self.assertGreater(sd[e.key].std().item(), 0.02, e.key)

    def test_scale_per_fan_in(self):
        # every layer has a known init, and std^2 * fan_in is the same at both widths: the
        # variance a layer passes on does not depend on the width
        for kind in md.KINDS:
            per_width = [{e.key: mrc.conv_std(e) ** 2 * mrc.conv_fan_in(e)
                          for e in md.layout(kind, md.variant_hyper(kind, v)) if isinstance(e, md.Conv)}
                         for v in ("tiny", "official")]
            self.assertEqual(per_width[0].keys(), per_width[1].keys())
            for k, v in per_width[0].items():
                self.assertAlmostEqual(v, per_width[1][k], places=5, msg=k)

    def test_official_key_counts(self):
        # The spec's key counts for the official checkpoints (D1: 646, D2: 1067).
        for kind, n in (("occupancy", 646), ("grounding", 1067), ("detection", 605)):
            keys = md.checkpoint_keys(md.layout(kind, md.variant_hyper(kind, "official")))
            self.assertEqual(len(keys), n, kind)


class Inspect(unittest.TestCase):
    def test_valid_and_corrupted(self):
        path = os.path.join(FIXTURE, "grounding-fp16.epm")
        r = subprocess.run([EMBODIED, "inspect", path], capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        lines = r.stdout.splitlines()
        self.assertEqual(lines[0], "kind: grounding")
        for want in ("variant: tiny", "tensor_count: 563", "bytes.fp32: 0", "decoder.num_heads: 8", "blob.vocab.json:"):
            self.assertTrue(any(l.startswith(want) for l in lines), want)
        self.assertTrue(lines[-1].startswith("checksum: crc32 ") and lines[-1].endswith(" ok"))
        with open(path, "rb") as f:
            raw = bytearray(f.read())
        with tempfile.TemporaryDirectory() as t:
            for what, data in (("flipped", raw[:5000] + bytes([raw[5000] ^ 1]) + raw[5001:]),
                               ("truncated", raw[:-1])):
                bad = os.path.join(t, what + ".epm")
                with open(bad, "wb") as f:
                    f.write(data)
                r = subprocess.run([EMBODIED, "inspect", bad], capture_output=True, text=True)
                self.assertNotEqual(r.returncode, 0, what)
                self.assertEqual(r.stdout, "", what)
                self.assertIn("invalid model file", r.stderr, what)
                self.assertIn("checksum mismatch" if what == "flipped" else "truncated or padded", r.stderr, what)


if __name__ == "__main__":
    torch.set_num_threads(1)
    unittest.main(argv=[sys.argv[0], "-v"])
