"""Readers for `hsi dataset samp` exports (MotionNet and GoalNet training data)."""

from .loader import SampExport, read_safetensors

__all__ = ["SampExport", "read_safetensors"]
