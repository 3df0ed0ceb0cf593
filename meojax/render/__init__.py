"""Rendering motions to animated GIF / MP4 stick-figure videos (matplotlib is imported lazily)."""

from .skeleton_plot import SUPPORTED_FORMATS as SUPPORTED_FORMATS
from .skeleton_plot import render as render
