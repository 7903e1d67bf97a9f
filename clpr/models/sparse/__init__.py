"""Sparse 3-D convolution in pure PyTorch (the portable default backend).

Coordinates are ``(N, 4)`` int64 ``[batch, x, y, z]`` in units of the quantisation step; a tensor
at stride s has coordinates that are multiples of s. Convolutions gather, multiply and scatter per
kernel offset (custom autograd, so nothing is stored per offset), or, with few input channels,
multiply all offsets' gathered features at once; neighbour tables and kernel maps are built once
per coordinate set and shared by every layer through a ``CoordinateContext``.
"""

from clpr.models.sparse.conv import SparseConv3d, SparseConvTranspose3d  # noqa: F401
from clpr.models.sparse.coords import CoordinateContext, SparseTensor, quantize  # noqa: F401
from clpr.models.sparse.layers import (  # noqa: F401
    SparseBatchNorm,
    SparseReLU,
    cat_features,
    conv_bn_relu,
    global_avg_pool,
    global_max_pool,
)
