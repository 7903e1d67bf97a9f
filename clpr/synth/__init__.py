"""The embedded synthetic multi-environment LiDAR benchmark (``clpr synth``).

Worlds of boxes, vertical cylinders and spheroids are generated along a closed route; a simulated
spinning or push-broom sensor ray-casts them; scans are preprocessed exactly like real data and
written in the PointNetVLAD ``benchmark_datasets`` format.
"""
