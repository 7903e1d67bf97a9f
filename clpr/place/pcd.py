"""A small reader of PCL's ``.pcd`` files (ASCII, binary and binary_compressed; fields x, y, z).

Written here because the libraries that read PCD do not fit: open3d is a ~400 MB wheel, and
pypcd is unmaintained (Python 2 era, broken on numpy 2). The format is a text header
(``FIELDS``, ``SIZE``, ``TYPE``, ``COUNT``, ``POINTS``, ``DATA``) followed by the points; the
compressed variant stores LZF-compressed field-major columns.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clpr.errors import ClprError

_TYPES = {
    (kind, size): f"<{kind.lower()}{size}"
    for kind in "FIU"
    for size in (1, 2, 4, 8)
    if kind != "F" or size in (4, 8)
}


def _header(raw: bytes, path: Path) -> tuple[dict, int]:
    header, offset = {}, 0
    while True:
        end = raw.find(b"\n", offset)
        if end < 0:
            raise ClprError(f"{path}: PCD header ends before its DATA line")
        line = raw[offset:end].decode("ascii", "replace").strip()
        offset = end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        header[key.upper()] = values
        if key.upper() == "DATA":
            return header, offset


def _dtype(header: dict, path: Path) -> np.dtype:
    fields = header.get("FIELDS")
    if not fields:
        raise ClprError(f"{path}: PCD header has no FIELDS line")
    sizes = [int(s) for s in header.get("SIZE", [])]
    types = header.get("TYPE", [])
    counts = [int(c) for c in header.get("COUNT", ["1"] * len(fields))]
    if not (len(sizes) == len(types) == len(counts) == len(fields)):
        raise ClprError(f"{path}: PCD header FIELDS/SIZE/TYPE/COUNT lengths differ")
    parts = []
    for name, size, kind, count in zip(fields, sizes, types, counts):
        if (kind, size) not in _TYPES:
            raise ClprError(f"{path}: unsupported PCD field type {kind}{size} ('{name}')")
        parts.append(
            (name, _TYPES[(kind, size)], (count,)) if count > 1 else (name, _TYPES[(kind, size)])
        )
    return np.dtype(parts)


def _lzf_decompress(data: bytes, size: int) -> bytes:
    """LZF (liblzf) decompression, as PCL writes binary_compressed data."""
    out = bytearray(size)
    i = o = 0
    while i < len(data):
        ctrl = data[i]
        i += 1
        if ctrl < 32:  # literal run of ctrl + 1 bytes
            n = ctrl + 1
            out[o : o + n] = data[i : i + n]
            i, o = i + n, o + n
        else:  # back reference
            n = ctrl >> 5
            if n == 7:
                n += data[i]
                i += 1
            ref = o - ((ctrl & 0x1F) << 8) - data[i] - 1
            i += 1
            if ref < 0:
                raise ValueError("corrupt LZF stream")
            for _ in range(n + 2):  # may overlap: byte by byte
                out[o] = out[ref]
                o, ref = o + 1, ref + 1
    if o != size:
        raise ValueError("LZF stream shorter than declared")
    return bytes(out)


def read_pcd(path: str | Path) -> np.ndarray:
    """The (N, 3) float64 x, y, z of a ``.pcd`` file (NaN points kept: callers drop them)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise ClprError(f"{path}: scan file not found") from None
    header, offset = _header(raw, path)
    dtype = _dtype(header, path)
    missing = [f for f in "xyz" if f not in dtype.names]
    if missing:
        raise ClprError(
            f"{path}: PCD has no field '{missing[0]}' (fields: {', '.join(dtype.names)})"
        )
    try:
        n = int(header.get("POINTS", header.get("WIDTH", ["0"]))[0])
    except ValueError:
        raise ClprError(f"{path}: PCD POINTS is not a number") from None
    kind = header["DATA"][0].lower() if header["DATA"] else ""
    body = raw[offset:]
    if kind == "ascii":
        rows = [
            line.split() for line in body.decode("ascii", "replace").splitlines() if line.strip()
        ]
        if len(rows) != n:
            raise ClprError(f"{path}: PCD says {n} points, has {len(rows)} rows")
        try:
            table = np.array(rows, dtype=np.float64)
        except ValueError:
            raise ClprError(f"{path}: PCD ASCII data has a non-numeric or short row") from None
        names = [
            name
            for name in dtype.names
            for _ in range(dtype[name].shape[0] if dtype[name].shape else 1)
        ]
        return table[:, [names.index(f) for f in "xyz"]]
    if kind == "binary":
        if len(body) < n * dtype.itemsize:
            raise ClprError(
                f"{path}: PCD binary data truncated ({len(body)} of {n * dtype.itemsize} bytes)"
            )
        points = np.frombuffer(body[: n * dtype.itemsize], dtype=dtype)
    elif kind == "binary_compressed":
        if len(body) < 8:
            raise ClprError(f"{path}: PCD compressed data truncated")
        packed, size = np.frombuffer(body[:8], "<u4")
        try:
            data = _lzf_decompress(body[8 : 8 + int(packed)], int(size))
        except (ValueError, IndexError):
            raise ClprError(f"{path}: PCD compressed data is corrupt") from None
        points = np.zeros(n, dtype=dtype)
        start = 0
        for name in dtype.names:  # field-major columns
            width = dtype[name].itemsize * n
            points[name] = np.frombuffer(
                data[start : start + width], dtype=dtype[name].base
            ).reshape(points[name].shape)
            start += width
    else:
        raise ClprError(f"{path}: unknown PCD DATA kind '{kind}'")
    return np.column_stack([points[f].astype(np.float64) for f in "xyz"])
