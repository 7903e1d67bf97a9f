"""Coordinate hashing, quantisation and cached kernel maps."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

_SIDE = 1 << 16  # each coordinate (plus offset) must fit in 16 bits
_OFFSET = 1 << 15


def hash_coords(coords: torch.Tensor) -> torch.Tensor:
    """(N, 4) int64 [b, x, y, z] -> (N,) int64 keys, z fastest (so z-runs are contiguous)."""
    b, x, y, z = coords.unbind(1)
    return ((b * _SIDE + (x + _OFFSET)) * _SIDE + (y + _OFFSET)) * _SIDE + (z + _OFFSET)


@dataclass(frozen=True)
class KernelMap:
    """For each kernel offset k: (in_idx, out_idx) pairs; ``None`` means the identity map."""

    pairs: tuple  # tuple[(Tensor | None, Tensor | None)], len = kernel volume
    num_out: int


@dataclass
class _Level:
    coords: torch.Tensor
    keys: torch.Tensor  # sorted
    order: torch.Tensor  # keys = hash(coords)[order]


@dataclass
class CoordinateContext:
    """Coordinates at every stride of one batch, and the maps between them (built lazily once)."""

    levels: dict = field(default_factory=dict)  # stride -> _Level
    kernel_maps: dict = field(default_factory=dict)  # (stride, k) -> KernelMap
    down_maps: dict = field(default_factory=dict)  # stride -> (parent idx, offset idx)

    def add_level(self, stride: int, coords: torch.Tensor) -> None:
        keys = hash_coords(coords)
        sorted_keys, order = torch.sort(keys)
        self.levels[stride] = _Level(coords, sorted_keys, order)

    def coords(self, stride: int) -> torch.Tensor:
        return self.levels[stride].coords

    def lookup(self, stride: int, coords: torch.Tensor) -> torch.Tensor:
        """Index of each coordinate in the level, -1 where absent."""
        level = self.levels[stride]
        keys = hash_coords(coords)
        pos = torch.searchsorted(level.keys, keys).clamp_(max=len(level.keys) - 1)
        found = level.keys[pos] == keys
        return torch.where(found, level.order[pos], torch.full_like(pos, -1))

    def kernel_map(self, stride: int, kernel_size: int) -> KernelMap:
        """Submanifold map: output coords = input coords, offsets in {-r..r}^3 * stride."""
        key = (stride, kernel_size)
        if key not in self.kernel_maps:
            self.kernel_maps[key] = self._build_kernel_map(stride, kernel_size)
        return self.kernel_maps[key]

    def _build_kernel_map(self, stride: int, k: int) -> KernelMap:
        level = self.levels[stride]
        n, r = len(level.coords), k // 2
        if k == 1:
            return KernelMap(((None, None),), n)
        arange_n = torch.arange(n)
        pairs: list = [None] * k ** 3
        window = torch.arange(k)
        for ix, dx in enumerate(range(-r, r + 1)):
            for iy, dy in enumerate(range(-r, r + 1)):
                # One search per (dx, dy): the k candidate z-neighbours are contiguous in key order.
                shift = torch.tensor([0, dx * stride, dy * stride, -r * stride])
                base = hash_coords(level.coords + shift)
                pos = torch.searchsorted(level.keys, base)
                cand_pos = (pos[:, None] + window).clamp_(max=n - 1)
                cand = level.keys[cand_pos]
                for iz in range(k):
                    match = cand == (base + iz * stride)[:, None]
                    found = match.any(dim=1)
                    which = match.to(torch.int8).argmax(dim=1)
                    out_idx = arange_n[found]
                    in_idx = level.order[cand_pos[found, which[found]]]
                    offset = (ix * k + iy) * k + iz
                    pairs[offset] = (None, None) if (dx, dy, iz - r) == (0, 0, 0) else (in_idx, out_idx)
        return KernelMap(tuple(pairs), n)

    def down_map(self, stride: int):
        """Map stride s -> 2s: (parent index of each child, offset index in {0,1}^3)."""
        if stride not in self.down_maps:
            coords = self.levels[stride].coords
            step = 2 * stride
            parent = coords.clone()
            parent[:, 1:] = torch.div(coords[:, 1:], step, rounding_mode="floor") * step
            unique, inverse = torch.unique(parent, dim=0, return_inverse=True)
            if 2 * stride not in self.levels:
                self.add_level(2 * stride, unique)
                parent_idx = inverse
            else:
                parent_idx = self.lookup(2 * stride, parent)
            delta = torch.div(coords[:, 1:] - parent[:, 1:], stride, rounding_mode="floor")
            offset = (delta[:, 0] * 2 + delta[:, 1]) * 2 + delta[:, 2]
            self.down_maps[stride] = (parent_idx, offset)
        return self.down_maps[stride]

    def strided_map(self, stride: int) -> KernelMap:
        """k=2, s=2 convolution from stride s to 2s, grouped by offset."""
        parent, offset = self.down_map(stride)
        pairs = tuple((idx, parent[idx]) for idx in
                      (torch.nonzero(offset == o).squeeze(1) for o in range(8)))
        return KernelMap(pairs, len(self.levels[2 * stride].coords))

    def transposed_map(self, stride: int) -> KernelMap:
        """k=2, s=2 transposed convolution from stride 2s back to the existing stride s."""
        parent, offset = self.down_map(stride)
        pairs = tuple((parent[idx], idx) for idx in
                      (torch.nonzero(offset == o).squeeze(1) for o in range(8)))
        return KernelMap(pairs, len(self.levels[stride].coords))


@dataclass
class SparseTensor:
    feats: torch.Tensor  # (N, C)
    stride: int
    ctx: CoordinateContext

    @property
    def coords(self) -> torch.Tensor:
        return self.ctx.coords(self.stride)

    @property
    def batch(self) -> torch.Tensor:
        return self.coords[:, 0]

    def with_feats(self, feats: torch.Tensor) -> "SparseTensor":
        return SparseTensor(feats, self.stride, self.ctx)


@dataclass
class Quantized:
    tensor: SparseTensor  # voxels at stride 1, features = ones (occupancy) unless given
    point_to_voxel: torch.Tensor  # (B * N,) voxel index of every input point
    points: torch.Tensor  # (B * N, 4) [b, x, y, z] continuous coordinates in voxel units


def quantize(clouds: torch.Tensor, voxel_size: float) -> Quantized:
    """(B, N, 3) clouds -> unique voxels per cloud (MinkowskiEngine's ``sparse_quantize``)."""
    b, n, _ = clouds.shape
    scaled = clouds.reshape(b * n, 3) / voxel_size
    batch = torch.arange(b, device=clouds.device).repeat_interleave(n)[:, None]
    grid = torch.cat([batch, torch.floor(scaled).to(torch.int64)], dim=1)
    coords, inverse = torch.unique(grid, dim=0, return_inverse=True)
    ctx = CoordinateContext()
    ctx.add_level(1, coords)
    ones = clouds.new_ones(len(coords), 1)
    points = torch.cat([batch.to(scaled.dtype), scaled], dim=1)
    return Quantized(SparseTensor(ones, 1, ctx), inverse, points)
