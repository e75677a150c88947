"""Texture units, laid out once for every program the renderer draws with.

Each sampler keeps its own unit for the life of a Renderer, so a texture bound once per frame (or
once per draw for the material slots) never displaces another. OpenGL 3.3 guarantees 16 units to
a fragment shader; the layout stays below that.
"""

from __future__ import annotations

from skinrender.renderer.scene import MaterialData

# Data textures of the vertex stage, then the joint palette colours (joints and weights views).
MATRICES, MORPH_WEIGHTS, MORPH_DELTAS, JOINT_COLORS = range(4)
SHADOW_MAP = 4  # the ground's shadow map
SLOTS = {name: SHADOW_MAP + 1 + i for i, name in enumerate(MaterialData.TEXTURE_SLOTS)}  # one per material input
ENVIRONMENT = max(SLOTS.values()) + 1  # the prefiltered environment (image-based light)
BRDF_LUT = ENVIRONMENT + 1  # the split sum's BRDF table
IRRADIANCE = BRDF_LUT + 1  # the environment's irradiance cube (read by vertex stages too)
GUARANTEED_UNITS = 16  # GL_MAX_TEXTURE_IMAGE_UNITS is at least this in OpenGL 3.3
