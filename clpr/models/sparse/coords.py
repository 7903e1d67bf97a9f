"""Coordinate hashing, quantisation and cached kernel maps."""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import torch

_SIDE = 1 << 16  # each coordinate (plus offset) must fit in 16 bits
_OFFSET = 1 << 15


def hash_coords(coords: torch.Tensor) -> torch.Tensor:
    """(N, 4) int64 [b, x, y, z] -> (N,) int64 keys, z fastest (so z-runs are contiguous)."""
    b, x, y, z = coords.unbind(1)
    return ((b * _SIDE + (x + _OFFSET)) * _SIDE + (y + _OFFSET)) * _SIDE + (z + _OFFSET)


def unhash_coords(keys: torch.Tensor) -> torch.Tensor:
    """Inverse of ``hash_coords``."""
    z = keys % _SIDE - _OFFSET
    rest = keys // _SIDE
    y = rest % _SIDE - _OFFSET
    rest = rest // _SIDE
    x = rest % _SIDE - _OFFSET
    return torch.stack([rest // _SIDE, x, y, z], dim=1)


def unique_coords(coords: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Sorted unique rows and the inverse map, via 1-D keys: ``torch.unique(dim=0)`` sorts rows
    by comparison and was the hottest op of MinkLoc3D (15 % of a step, measured)."""
    keys, inverse = torch.unique(hash_coords(coords), return_inverse=True)
    return unhash_coords(keys), inverse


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
    cache: dict = field(default_factory=dict)  # other per-batch maps (point <-> voxel weights)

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

    def neighbour_table(self, stride: int, kernel_size: int) -> torch.Tensor:
        """(k^3, N) int32: the row of the voxel at each kernel offset of each voxel, N (one row
        past the end) where absent. Built once per batch; kernel maps and the dense path of a
        few-channel convolution (``conv.py``) read it."""
        key = ("neighbours", stride, kernel_size)
        if key not in self.cache:
            self.cache[key] = _neighbour_table(self.levels[stride], stride, kernel_size)
        return self.cache[key]

    def _build_kernel_map(self, stride: int, k: int) -> KernelMap:
        n = len(self.levels[stride].coords)
        if k == 1:
            return KernelMap(((None, None),), n)
        table = self.neighbour_table(stride, k)
        # one nonzero over the contiguous offset-major table: its hits come grouped by offset,
        # rows ascending (a nonzero over the row-major table's transpose was 3x slower)
        hits = (table < n).view(-1).nonzero().squeeze(1)
        ends = torch.searchsorted(hits, torch.arange(1, k**3 + 1, device=hits.device) * n)
        counts = torch.diff(ends, prepend=ends.new_zeros(1)).tolist()
        sources = table.view(-1).index_select(0, hits).long().split(counts)
        rows = (hits % n).split(counts) if n else hits.split(counts)
        centre = (k**3) // 2
        pairs = tuple((None, None) if o == centre else (sources[o], rows[o]) for o in range(k**3))
        return KernelMap(pairs, n)

    def down_map(self, stride: int):
        """Map stride s -> 2s: (parent index of each child, offset index in {0,1}^3)."""
        if stride not in self.down_maps:
            coords = self.levels[stride].coords
            step = 2 * stride
            parent = coords.clone()
            parent[:, 1:] = torch.div(coords[:, 1:], step, rounding_mode="floor") * step
            unique, inverse = unique_coords(parent)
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
        pairs = tuple(
            (idx, parent[idx]) for idx in (torch.nonzero(offset == o).squeeze(1) for o in range(8))
        )
        return KernelMap(pairs, len(self.levels[2 * stride].coords))

    def transposed_map(self, stride: int) -> KernelMap:
        """k=2, s=2 transposed convolution from stride 2s back to the existing stride s."""
        parent, offset = self.down_map(stride)
        pairs = tuple(
            (parent[idx], idx) for idx in (torch.nonzero(offset == o).squeeze(1) for o in range(8))
        )
        return KernelMap(pairs, len(self.levels[stride].coords))


_GRID_LIMIT = 1 << 24  # cells of a per-cloud lookup grid (64 MB of int32)


def _offsets(k: int) -> torch.Tensor:
    r = torch.arange(-(k // 2), k // 2 + 1)
    return torch.cartesian_prod(r, r, r)  # (k^3, 3), z fastest: matches the weight layout


def _neighbour_table(level: "_Level", stride: int, k: int) -> torch.Tensor:
    """Index of the voxel at each kernel offset of each voxel (N where absent), (k^3, N) int32
    (offset-major: the kernel map reads it one offset at a time).

    Per cloud, voxels are written into a dense grid over their bounding box and all neighbours
    are one gather: O(N k^3) work and no search (measured faster than sorted-key searches). One
    grid buffer serves every cloud (each cloud's cells are reset after its gather, so the buffer
    is filled once, not once per cloud). A cloud quantised at 0.01 in [-1, 1] spans at most
    201^3 cells; a cloud whose box is larger than ``_GRID_LIMIT`` cells falls back to one sorted
    search per offset.
    """
    device = level.coords.device  # every tensor here on the coordinates' device
    offsets = _offsets(k).to(device)
    n = len(level.coords)
    table = torch.empty((len(offsets), n), dtype=torch.int32, device=device)
    if n == 0:
        return table
    batch, cells = level.coords[:, 0], level.coords[:, 1:] // stride
    boxes = _CloudBoxes(batch, cells, reach=k // 2)
    # (k^3, clouds): each offset's step in each cloud's grid (int32: boxes <= _GRID_LIMIT cells)
    # (a broadcast product, not a matmul: CUDA has no int64 matmul)
    shifts = (offsets[:, None, :] * boxes.steps[None, :, :]).sum(dim=2).to(torch.int32)
    fits = boxes.sizes <= _GRID_LIMIT
    size = int(boxes.sizes[fits].max()) if fits.any() else 0
    fits = fits.tolist()
    grid = torch.full((size,), n, dtype=torch.int32, device=device)
    # a level made by unique_coords is in key order: each cloud's rows are then one slice
    in_order = bool(torch.equal(level.order, torch.arange(n, device=device)))
    start = 0
    for cloud, count in enumerate(boxes.counts.tolist()):
        rows = level.order[start : start + count]  # key order groups each cloud's voxels
        columns = slice(start, start + count) if in_order else rows
        start += count
        if not count:
            continue
        if not fits[cloud]:
            found = _searched_neighbours(level.coords[rows], offsets * stride, level)
            table[:, columns] = torch.where(found < 0, n, found).T.to(torch.int32)
            continue
        linear = ((cells[rows] - boxes.low[cloud]) * boxes.steps[cloud]).sum(dim=1)
        grid.index_copy_(0, linear, rows.to(torch.int32))
        # a flat int32 index_select: 10x faster than indexing with the 2-D int64 index
        index = (linear.to(torch.int32)[None, :] + shifts[:, cloud : cloud + 1]).view(-1)
        table[:, columns] = grid.index_select(0, index).view(len(offsets), count)
        grid.index_fill_(0, linear, n)
    return table


class _CloudBoxes:
    """Each cloud's bounding box of cells, widened by the kernel's reach, as a dense grid:
    lowest cell, per-axis steps of its linear index (z fastest) and number of cells."""

    def __init__(self, batch: torch.Tensor, cells: torch.Tensor, reach: int) -> None:
        self.counts = torch.bincount(batch)
        clouds, index = len(self.counts), batch[:, None].expand(-1, 3)
        empty = (self.counts == 0)[:, None]  # a cloud id with no voxels: an empty box
        low = cells.new_zeros((clouds, 3)).scatter_reduce(
            0, index, cells, "amin", include_self=False
        )
        high = cells.new_zeros((clouds, 3)).scatter_reduce(
            0, index, cells, "amax", include_self=False
        )
        dims = torch.where(empty, 0, high - low + 1 + 2 * reach)
        self.low = low - reach
        ones = torch.ones_like(dims[:, 2])
        self.steps = torch.stack([dims[:, 1] * dims[:, 2], dims[:, 2], ones], dim=1)
        self.sizes = dims.prod(dim=1)


def _searched_neighbours(coords, shifts, level) -> torch.Tensor:
    """Fallback for huge bounding boxes: one sorted search per offset."""
    out = []
    for shift in shifts:
        shifted = coords.clone()
        shifted[:, 1:] += shift
        keys = hash_coords(shifted)
        pos = torch.searchsorted(level.keys, keys).clamp_(max=len(level.keys) - 1)
        hit = level.keys[pos] == keys
        out.append(torch.where(hit, level.order[pos], torch.full_like(pos, -1)))
    return torch.stack(out, dim=1)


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


_last_quantized: tuple | None = None  # (weakref to clouds, version, voxel size, Quantized)


def quantize(clouds: torch.Tensor, voxel_size: float) -> Quantized:
    """(B, N, 3) clouds -> unique voxels per cloud (MinkowskiEngine's ``sparse_quantize``).

    The last result is reused when the same, unmodified tensor comes again at the same voxel
    size: a distilling method's student and frozen teacher describe one batch, and the teacher
    then builds no coordinates or kernel maps of its own (about half its forward time).
    """
    global _last_quantized
    if _last_quantized is not None:
        ref, version, size, result = _last_quantized
        if ref() is clouds and version == clouds._version and size == voxel_size:
            return result
    result = _quantize(clouds, voxel_size)
    _last_quantized = (weakref.ref(clouds), clouds._version, voxel_size, result)
    return result


def _quantize(clouds: torch.Tensor, voxel_size: float) -> Quantized:
    b, n, _ = clouds.shape
    scaled = clouds.reshape(b * n, 3) / voxel_size
    batch = torch.arange(b, device=clouds.device).repeat_interleave(n)[:, None]
    grid = torch.cat([batch, torch.floor(scaled).to(torch.int64)], dim=1)
    coords, inverse = unique_coords(grid)
    ctx = CoordinateContext()
    ctx.add_level(1, coords)
    ones = clouds.new_ones(len(coords), 1)
    points = torch.cat([batch.to(scaled.dtype), scaled], dim=1)
    return Quantized(SparseTensor(ones, 1, ctx), inverse, points)
