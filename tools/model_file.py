"""Writer and reader of the model file format (models/FORMAT.md, version 1).

The C++ loader is runtime/model/model_file.cpp; this module is the converter's writer and a
reader for tests. Everything is little-endian.
"""

import math
import struct
import zlib
from typing import Dict, Iterable, List, Optional, Tuple

import numpy as np

MAGIC = b"EPMODEL\0"
FOOTER_MAGIC = b"EPMODEND"
VERSION = 1
HEADER_BYTES = 128
FOOTER_BYTES = 16
ALIGNMENT = 256
KIND_IDS = {"detection": 1, "occupancy": 2, "grounding": 3}
KIND_NAMES = {v: k for k, v in KIND_IDS.items()}
DTYPE_IDS = {"fp32": 1, "fp16": 2}
DTYPE_NUMPY = {1: np.dtype("<f4"), 2: np.dtype("<f2")}
MAX_NDIM = 6

T_INT, T_FLOAT, T_STRING, T_INT_LIST, T_FLOAT_LIST, T_STRING_LIST = 1, 2, 3, 4, 5, 6

HEADER = struct.Struct("<8sIIII Q QII QII QII QII QII QQ")
assert HEADER.size == HEADER_BYTES
TENSOR_ENTRY = struct.Struct("<HBBIQQ")


def _align(n: int, a: int) -> int:
    return (n + a - 1) // a * a


def encode_hyper(hyper: Dict[str, object]) -> bytes:
    out = bytearray()
    for key, v in hyper.items():
        kb = key.encode("utf-8")
        if isinstance(v, bool):
            v = int(v)
        if isinstance(v, int):
            out += struct.pack("<HBBI", len(kb), T_INT, 0, 1) + kb + struct.pack("<q", v)
        elif isinstance(v, float):
            out += struct.pack("<HBBI", len(kb), T_FLOAT, 0, 1) + kb + struct.pack("<d", v)
        elif isinstance(v, str):
            vb = v.encode("utf-8")
            out += struct.pack("<HBBI", len(kb), T_STRING, 0, len(vb)) + kb + vb
        elif isinstance(v, (list, tuple)):
            if all(isinstance(x, str) for x in v) and v:
                out += struct.pack("<HBBI", len(kb), T_STRING_LIST, 0, len(v)) + kb
                for s in v:
                    sb = s.encode("utf-8")
                    out += struct.pack("<I", len(sb)) + sb
            elif all(isinstance(x, int) and not isinstance(x, bool) for x in v):
                out += struct.pack("<HBBI", len(kb), T_INT_LIST, 0, len(v)) + kb
                out += struct.pack(f"<{len(v)}q", *v)
            elif all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
                out += struct.pack("<HBBI", len(kb), T_FLOAT_LIST, 0, len(v)) + kb
                out += struct.pack(f"<{len(v)}d", *[float(x) for x in v])
            else:
                raise ValueError(f"hyper-parameter '{key}': lists must be all ints, all numbers or all strings")
        else:
            raise ValueError(f"hyper-parameter '{key}': unsupported value type {type(v).__name__}")
    return bytes(out)


def encode_strings(strings: Iterable[str]) -> bytes:
    out = bytearray()
    for s in strings:
        b = s.encode("utf-8")
        out += struct.pack("<I", len(b)) + b
    return bytes(out)


def encode_blobs(blobs: Dict[str, bytes]) -> bytes:
    out = bytearray()
    for name, data in blobs.items():
        nb = name.encode("utf-8")
        out += struct.pack("<HHI", len(nb), 0, len(data)) + nb + data
    return bytes(out)


def write_model_file(path: str, kind: str, variant: str, hyper: Dict[str, object], class_names: List[str],
                     blobs: Dict[str, bytes], tensors: list, dtype: str = "fp32",
                     log=None, alignment: int = ALIGNMENT) -> Dict[str, object]:
    """Writes the file and returns a summary. `tensors` holds (name, array) or (name, shape,
    produce) entries: produce() returns the float array when the writer reaches it, so large
    models never need all their tensors in memory at once. Values are stored as `dtype`."""
    tensors = [(t[0], tuple(t[1].shape), (lambda a=t[1]: a)) if len(t) == 2 else (t[0], tuple(t[1]), t[2])
               for t in tensors]
    dt = DTYPE_IDS[dtype]
    npdt = DTYPE_NUMPY[dt]
    vb = variant.encode("utf-8")
    hb = encode_hyper(hyper)
    cb = encode_strings(class_names)
    bb = encode_blobs(blobs)
    # Table size first (it does not depend on the offsets), then the offsets.
    names = [n.encode("utf-8") for n, _, _ in tensors]
    tbytes = sum(TENSOR_ENTRY.size + 8 * len(shape) + len(nb) for nb, (_, shape, _) in zip(names, tensors))
    pos = HEADER_BYTES
    sections = []
    for blob in (vb, hb, cb, bb):
        sections.append((pos if blob else 0, len(blob)))
        pos += len(blob)
    tensors_offset = pos
    pos += tbytes
    data_offset = _align(pos, alignment)
    offsets = []
    cur = data_offset
    sizes = [math.prod(shape) * npdt.itemsize for _, shape, _ in tensors]
    for n in sizes:
        offsets.append(cur)
        cur = _align(cur + n, alignment)
    data_end = offsets[-1] + sizes[-1] if tensors else data_offset
    data_bytes = data_end - data_offset
    file_bytes = data_end + FOOTER_BYTES

    table = bytearray()
    for nb, (_, shape, _), off, n in zip(names, tensors, offsets, sizes):
        if len(shape) > MAX_NDIM:
            raise ValueError("too many dimensions")
        table += TENSOR_ENTRY.pack(len(nb), dt, len(shape), 0, off, n)
        table += struct.pack(f"<{len(shape)}Q", *shape) + nb
    assert len(table) == tbytes
    header = HEADER.pack(MAGIC, VERSION, KIND_IDS[kind], HEADER_BYTES, alignment, file_bytes,
                         sections[0][0], sections[0][1], 0,
                         sections[1][0], len(hb), len(hyper),
                         sections[2][0], len(cb), len(class_names),
                         sections[3][0], len(bb), len(blobs),
                         tensors_offset if tensors else 0, tbytes, len(tensors),
                         data_offset, data_bytes)
    crc = 0
    written = 0
    with open(path, "wb") as f:
        def put(b):
            nonlocal crc, written
            f.write(b)
            crc = zlib.crc32(b, crc)
            written += len(b)

        put(header)
        put(vb + hb + cb + bb + bytes(table))
        put(bytes(data_offset - written))
        total = sum(sizes)
        done = 0
        next_report = 0
        for (name, shape, produce), off, n in zip(tensors, offsets, sizes):
            a = produce()
            if tuple(a.shape) != shape:
                raise ValueError(f"tensor {name}: produced shape {tuple(a.shape)}, declared {shape}")
            put(bytes(off - written))
            put(np.ascontiguousarray(a, dtype=npdt).tobytes())
            done += n
            if log and total > 200_000_000 and done >= next_report:
                log(f"  wrote {done / 1e6:.0f} / {total / 1e6:.0f} MB")
                next_report = done + total // 10
        assert written == data_end
        f.write(FOOTER_MAGIC + struct.pack("<II", crc & 0xFFFFFFFF, 0))
    return {"file_bytes": file_bytes, "crc32": crc & 0xFFFFFFFF, "tensor_count": len(tensors)}


class ModelFileReader:
    """Minimal reader for tests and tools (the C++ loader is the validating one)."""

    def __init__(self, path: str):
        with open(path, "rb") as f:
            self.raw = f.read()
        r = self.raw
        h = HEADER.unpack_from(r, 0)
        (magic, self.version, kind, hbytes, self.alignment, fbytes, voff, vlen, _, hoff, hlen, hcount,
         coff, clen, ccount, boff, blen, bcount, toff, tlen, tcount, self.data_offset, self.data_bytes) = h
        if magic != MAGIC or fbytes != len(r) or r[-16:-8] != FOOTER_MAGIC:
            raise ValueError(f"{path}: not a complete model file")
        self.crc32 = struct.unpack_from("<I", r, len(r) - 8)[0]
        if zlib.crc32(r[:-16]) & 0xFFFFFFFF != self.crc32:
            raise ValueError(f"{path}: checksum mismatch")
        self.kind = KIND_NAMES[kind]
        self.variant = r[voff:voff + vlen].decode("utf-8")
        self.hyper = self._hyper(hoff, hcount)
        self.class_names = self._strings(coff, ccount)
        self.blobs = {}
        p = boff
        for _ in range(bcount):
            nl, _, n = struct.unpack_from("<HHI", r, p)
            p += 8
            name = r[p:p + nl].decode("utf-8")
            p += nl
            self.blobs[name] = r[p:p + n]
            p += n
        self.tensors = {}
        p = toff
        for _ in range(tcount):
            nl, dt, nd, _, off, nb = TENSOR_ENTRY.unpack_from(r, p)
            p += TENSOR_ENTRY.size
            dims = struct.unpack_from(f"<{nd}Q", r, p)
            p += 8 * nd
            name = r[p:p + nl].decode("utf-8")
            p += nl
            self.tensors[name] = (dt, tuple(dims), off, nb)

    def _strings(self, p, n):
        out = []
        for _ in range(n):
            (ln,) = struct.unpack_from("<I", self.raw, p)
            out.append(self.raw[p + 4:p + 4 + ln].decode("utf-8"))
            p += 4 + ln
        return out

    def _hyper(self, p, n):
        r, out = self.raw, {}
        for _ in range(n):
            kl, t, _, count = struct.unpack_from("<HBBI", r, p)
            p += 8
            key = r[p:p + kl].decode("utf-8")
            p += kl
            if t == T_INT:
                out[key] = struct.unpack_from("<q", r, p)[0]; p += 8
            elif t == T_FLOAT:
                out[key] = struct.unpack_from("<d", r, p)[0]; p += 8
            elif t == T_STRING:
                out[key] = r[p:p + count].decode("utf-8"); p += count
            elif t == T_INT_LIST:
                out[key] = list(struct.unpack_from(f"<{count}q", r, p)); p += 8 * count
            elif t == T_FLOAT_LIST:
                out[key] = list(struct.unpack_from(f"<{count}d", r, p)); p += 8 * count
            elif t == T_STRING_LIST:
                vals = []
                for _ in range(count):
                    (ln,) = struct.unpack_from("<I", r, p)
                    vals.append(r[p + 4:p + 4 + ln].decode("utf-8"))
                    p += 4 + ln
                out[key] = vals
            else:
                raise ValueError(f"hyper-parameter '{key}': unknown type {t}")
        return out

    def tensor(self, name: str) -> np.ndarray:
        dt, dims, off, nb = self.tensors[name]
        return np.frombuffer(self.raw, dtype=DTYPE_NUMPY[dt], count=nb // DTYPE_NUMPY[dt].itemsize,
                             offset=off).reshape(dims)
