"""The grounding reference (epref/roberta.py, epref/grounding.py, ground.py) at tiny width:
RoBERTa against torch.nn.TransformerEncoderLayer built from the same keys, RoBERTa's position
ids, mmcv's key_pos fallback, the decoder's indifference to query order, the neck's token
layout, and the CLI's answers on real views (long and invalid prompts included)."""
import json
import math
import os
import subprocess
import sys
import tempfile
import unittest

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

import refcase
from epref.checkpoint import Params
from epref import grounding as gr
from epref.roberta import embeddings, position_ids, roberta_forward

_SD = None


def tiny_grounding():
    global _SD
    if _SD is None:
        import make_random_checkpoint as mrc
        _SD = mrc.make_checkpoint("grounding", "tiny", 5)["state_dict"]
    return _SD


def encoder_layer(sd, i, heads, eps):
    """RoBERTa layer i as torch's own post-norm TransformerEncoderLayer (GELU)."""
    pre = f"text_encoder.encoder.layer.{i}."
    h = sd[pre + "attention.self.query.weight"].shape[0]
    inter = sd[pre + "intermediate.dense.weight"].shape[0]
    m = nn.TransformerEncoderLayer(h, heads, inter, dropout=0.0, activation="gelu", layer_norm_eps=eps,
                                   batch_first=True, norm_first=False)
    m.self_attn.in_proj_weight.data.copy_(torch.cat([sd[pre + f"attention.self.{n}.weight"]
                                                     for n in ("query", "key", "value")]))
    m.self_attn.in_proj_bias.data.copy_(torch.cat([sd[pre + f"attention.self.{n}.bias"]
                                                   for n in ("query", "key", "value")]))
    m.self_attn.out_proj.weight.data.copy_(sd[pre + "attention.output.dense.weight"])
    m.self_attn.out_proj.bias.data.copy_(sd[pre + "attention.output.dense.bias"])
    m.norm1.weight.data.copy_(sd[pre + "attention.output.LayerNorm.weight"])
    m.norm1.bias.data.copy_(sd[pre + "attention.output.LayerNorm.bias"])
    m.linear1.weight.data.copy_(sd[pre + "intermediate.dense.weight"])
    m.linear1.bias.data.copy_(sd[pre + "intermediate.dense.bias"])
    m.linear2.weight.data.copy_(sd[pre + "output.dense.weight"])
    m.linear2.bias.data.copy_(sd[pre + "output.dense.bias"])
    m.norm2.weight.data.copy_(sd[pre + "output.LayerNorm.weight"])
    m.norm2.bias.data.copy_(sd[pre + "output.LayerNorm.bias"])
    return m.eval()


class RoBERTa(unittest.TestCase):
    def test_position_ids_count_real_tokens_from_two(self):
        ids = torch.tensor([[0, 5, 8, 2, 1, 1], [0, 7, 2, 1, 1, 1]])
        self.assertEqual(position_ids(ids).tolist(), [[2, 3, 4, 5, 1, 1], [2, 3, 4, 1, 1, 1]])

    def test_matches_torch_encoder_layers(self):
        sd = tiny_grounding()
        p = Params(sd)
        ids = torch.tensor([[0, 26559, 5, 3428, 14, 16, 8099, 7, 5, 2103, 2],
                            [0, 627, 12045, 2, 1, 1, 1, 1, 1, 1, 1]])
        mask = (ids != 1).long()
        got = roberta_forward(ids, mask, p, heads=12)
        x = embeddings(ids, p)
        for i in range(12):
            x = encoder_layer(sd, i, 12, 1e-5)(x, src_key_padding_mask=mask == 0)
        valid = mask.bool()
        np.testing.assert_allclose(got[valid].numpy(), x[valid].numpy(), rtol=1e-4, atol=1e-5)
        # a prompt alone equals its row of the padded batch (the runtime encodes one at a time)
        alone = roberta_forward(ids[1:, :4], mask[1:, :4], p, heads=12)
        np.testing.assert_allclose(alone[0].numpy(), got[1, :4].numpy(), rtol=1e-5, atol=1e-6)

    def test_embeddings_by_hand(self):
        sd = tiny_grounding()
        p = Params(sd)
        ids = torch.tensor([[0, 31414, 232, 2]])
        e = "text_encoder.embeddings."
        raw = (sd[e + "word_embeddings.weight"][ids[0]] + sd[e + "token_type_embeddings.weight"][0]
               + sd[e + "position_embeddings.weight"][torch.tensor([2, 3, 4, 5])])
        want = F.layer_norm(raw, (raw.shape[-1],), sd[e + "LayerNorm.weight"], sd[e + "LayerNorm.bias"], 1e-5)
        np.testing.assert_allclose(embeddings(ids, p)[0].numpy(), want.numpy(), rtol=1e-5, atol=1e-6)


class Decoder(unittest.TestCase):
    def setUp(self):
        self.sd = tiny_grounding()
        self.p = Params(self.sd)
        self.d = self.sd["text_feat_map.weight"].shape[0]
        g = torch.Generator().manual_seed(3)
        self.feats = torch.randn(300, self.d, generator=g)
        self.coords = torch.randint(-300, 300, (300, 3), generator=g).to(torch.int32) * 0.01
        self.key_pos = gr.position_embedding(self.coords, self.p, "decoder.cross_posembed")
        self.text = torch.randn(1, 9, self.d, generator=g)

    def test_text_keys_get_query_pos_only_at_equal_length(self):
        q = torch.randn(1, 5, self.d)
        pos = torch.randn(1, 5, self.d)
        pre = "decoder.layers.0.cross_attn_text"
        for length, quirk in ((5, True), (4, False)):
            text = torch.randn(1, length, self.d)
            got = gr.attention(q, text, text, self.p, pre, 8, query_pos=pos)
            keys = text + pos if quirk else text
            want = gr.attention(q, keys, text, self.p, pre, 8, query_pos=pos, key_pos=torch.zeros_like(text))
            np.testing.assert_allclose(got.numpy(), want.numpy(), rtol=1e-5, atol=1e-6)

    def test_query_order_does_not_matter(self):
        """Each query's result is independent of the order of the selected queries."""
        text_mask = torch.ones(1, 9, dtype=torch.bool)
        p = self.p
        idx = gr.top_rows(gr.contrastive(self.feats[None], self.text, text_mask, p)[0].max(-1).values, 256)
        outs = []
        for order in (torch.arange(256), torch.randperm(256, generator=torch.Generator().manual_seed(1))):
            sel = idx[order]
            seeds = self.coords[sel]
            boxes = gr.decode_boxes(seeds, gr.reg_branch(self.feats[sel], p))
            q = self.feats[sel][None]
            for l in range(6):
                qp = gr.position_embedding(boxes[None], p, "decoder.self_posembed")
                q = gr.decoder_layer(q, qp, self.feats[None], self.key_pos[None], self.text, None, p,
                                     f"decoder.layers.{l}", 8)
                boxes = gr.decode_boxes(seeds, gr.reg_branch(q[0], p))
            inv = torch.argsort(order)
            outs.append((q[0][inv], boxes[inv]))
        np.testing.assert_allclose(outs[0][0].numpy(), outs[1][0].numpy(), rtol=1e-4, atol=1e-5)
        np.testing.assert_allclose(outs[0][1].numpy(), outs[1][1].numpy(), rtol=1e-4, atol=1e-5)

    def test_boxes_decode_from_the_seed(self):
        seeds = torch.tensor([[1.0, 2.0, 3.0]])
        delta = torch.tensor([[0.1, -0.2, 0.3, math.log(2.0), -10.0, 0.0, 0.5, -0.6, 3.5]])
        box = gr.decode_boxes(seeds, delta)[0].tolist()
        want = [1.1, 1.8, 3.3, 2.0, 0.02, 1.0, 0.5, -0.6, 3.5]
        np.testing.assert_allclose(box, want, rtol=1e-6, atol=1e-6)

    def test_contrastive_pads_to_256_with_minus_inf(self):
        text_mask = torch.tensor([[True] * 7 + [False] * 2])
        out = gr.contrastive(self.feats[None, :3], self.text, text_mask, self.p)
        self.assertEqual(tuple(out.shape), (1, 3, 256))
        self.assertTrue(torch.isinf(out[0, :, 7:]).all())
        want = self.feats[:3] @ self.text[0, :7].t() / math.sqrt(self.d) + self.sd["bbox_head.cls_branches.0.bias"]
        np.testing.assert_allclose(out[0, :, :7].numpy(), want.numpy(), rtol=1e-6, atol=1e-6)


@unittest.skipUnless(refcase.data_path("7scenes-redkitchen") and refcase.data_path("roberta-base"),
                     "needs ../shared/data (7scenes-redkitchen, roberta-base)")
class GroundCli(unittest.TestCase):
    def test_answers_on_real_views(self):
        long_prompt = " ".join(["the chair next to the table"] * 60)
        bad = b"the \xff chair".decode("utf-8", "surrogateescape")
        with tempfile.TemporaryDirectory() as tmp:
            ckpt = os.path.join(tmp, "g.pth")
            import make_random_checkpoint as mrc
            mrc.write_checkpoint("grounding", "tiny", 5, ckpt)
            out = os.path.join(tmp, "out.jsonl")
            dump = os.path.join(tmp, "dump")
            script = os.path.join(refcase.SOURCE_DIR, "tools", "reference", "ground.py")
            cmd = [sys.executable, script, "--checkpoint", ckpt, "--vocab", refcase.data_path("roberta-base"),
                   "--source", "frames:" + refcase.data_path("7scenes-redkitchen"), "--every", "30",
                   "--max-frames", "2", "--prompt", "find the chair that is closest to the table",
                   "--prompt", long_prompt, "--prompt", bad, "--out", out, "--dump", dump]
            r = subprocess.run(cmd, capture_output=True)
            self.assertEqual(r.returncode, 0, r.stderr.decode("utf-8", "replace"))
            with open(out, encoding="utf-8") as f:
                lines = [json.loads(l) for l in f]
            self.assertEqual(len(lines), 1)
            g = lines[0]["grounding"]
            self.assertEqual(len(g), 3)
            self.assertEqual(g[0]["tokens"], [0, 26559, 5, 3428, 14, 16, 8099, 7, 5, 2103, 2])
            self.assertFalse(g[0]["truncated"])
            self.assertTrue(0.0 < g[0]["score"] < 1.0)
            self.assertEqual(len(g[0]["topk"]), 9)
            scores = [g[0]["score"]] + [t["score"] for t in g[0]["topk"]]
            self.assertEqual(scores, sorted(scores, reverse=True))
            for k in ("center", "size", "euler_zxy"):
                self.assertEqual(len(g[0]["box"][k]), 3)
            self.assertTrue(all(s >= 0.02 for s in g[0]["box"]["size"]))
            self.assertEqual(len(g[1]["tokens"]), 256)
            self.assertTrue(g[1]["truncated"])
            self.assertEqual(g[1]["tokens"][-1], 2)
            self.assertIn("error", g[2])
            self.assertIsNone(g[2]["box"])
            # the dumps: tokens coarsest level first, at most 1000 rows on the pruned levels
            level = np.load(os.path.join(dump, "visual_level.npy"))
            self.assertTrue((np.diff(level) <= 0).all())
            for l in range(3):
                self.assertLessEqual(int((level == l).sum()), 1000)
            feats = np.load(os.path.join(dump, "visual_feats.npy"))
            self.assertEqual(feats.shape, (len(level), 32))
            self.assertTrue(np.isfinite(feats).all())
            q = np.load(os.path.join(dump, "prompt_00", "query_index.npy"))
            self.assertEqual(len(q), min(256, len(level)))
            enc = np.load(os.path.join(dump, "prompt_00", "enc_scores.npy"))
            self.assertTrue((enc[q].min() >= np.delete(enc, q)).all())
            best = np.load(os.path.join(dump, "prompt_00", "order.npy"))[0]
            boxes = np.load(os.path.join(dump, "prompt_00", "boxes.npy"))
            np.testing.assert_allclose(boxes[best], g[0]["box"]["center"] + g[0]["box"]["size"]
                                       + g[0]["box"]["euler_zxy"], rtol=1e-6, atol=1e-6)


if __name__ == "__main__":
    with torch.no_grad():
        refcase.main()
