"""skinrender: headless offscreen rendering of glTF 2.0 skinned characters."""

__version__ = "0.1.0"
