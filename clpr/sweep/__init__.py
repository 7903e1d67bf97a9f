"""Sweeps: methods x backbones x seeds over one protocol, resumable, rendered as the paper's
tables."""
