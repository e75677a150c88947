"""The lighting setting of the lit view: which lights shine, and which environment, turned and scaled how.

The environment is image-based light in world space (+y up, as glTF): the built-in studio
(``environment=None``) or an equirectangular ``.hdr`` / ``.exr`` file. The key light, which casts
the ``ground`` shadow, is fixed relative to the camera. The file's punctual lights arrive per
frame (FrameInputs.lights).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from skinrender.options import option


@dataclass(frozen=True)
class Lighting:
    """Image-based lighting of the lit view (RenderJob.lighting; rows ``environment*`` of the option table).

    environment : path of an equirectangular Radiance ``.hdr`` (RGBE) or OpenEXR ``.exr``
        (linear RGB, 2:1), or None for the built-in neutral studio
    rotation : degrees about world +y; a feature seen along direction d moves to R_y(rotation) d
        (positive turns +z towards +x, counter-clockwise seen from above)
    intensity : scale of the environment's light (not of the key light), 0 or more
    lights : the lights that shine, of ``"environment"``, ``"key"`` and ``"file"``
        (options.LIGHT_SOURCES)

    Values are checked by the option rows, so a bad one is the same OptionError from every front end.
    """

    environment: str | os.PathLike[str] | None = None
    rotation: float = option("environment_rotation").default_value
    intensity: float = option("environment_intensity").default_value
    lights: tuple[str, ...] = option("lights").default_value

    def __post_init__(self) -> None:
        if self.environment is not None:
            option("environment").convert(os.fspath(self.environment))
        option("environment_rotation").convert(self.rotation)
        option("environment_intensity").convert(self.intensity)
        object.__setattr__(self, "lights", option("lights").convert(self.lights))

    @property
    def environment_scale(self) -> float:
        """What the environment's light is multiplied by: ``intensity``, or 0 when it is not on."""
        return float(self.intensity) if "environment" in self.lights else 0.0

    @property
    def key(self) -> bool:
        """The key light shines (and casts the ground's shadow)."""
        return "key" in self.lights

    @property
    def punctual(self) -> bool:
        """The file's punctual lights shine."""
        return "file" in self.lights
