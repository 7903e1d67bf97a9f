"""Models: backbones (one file each, registered by name), heads, and the sparse-conv layers."""
