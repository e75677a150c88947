"""The built-in studio's prefiltered light and the BRDF table, computed once and shipped as package data.

Prefiltering the studio and integrating the BRDF table cost about 0.3 s of CPU, the same in every
lit render, so they are computed at build time: ``python -m skinrender.renderer.studio_light``
rewrites ``skinrender/data/studio_light.npz`` (float32 arrays; the zip has fixed dates, so the
same arrays give the same bytes), and a test checks that the shipped arrays are what this code
computes now, so they cannot go stale. A render reads them in a few milliseconds.
"""

from __future__ import annotations

import functools
import io
import sys
import zipfile
from importlib import resources
from pathlib import Path

import numpy as np

from skinrender.renderer.environment import studio_environment
from skinrender.renderer.prefilter import PrefilteredEnvironment, compute_brdf_lut, prefilter

FILE_NAME = "studio_light.npz"
_DATE = (1980, 1, 1, 0, 0, 0)  # the earliest a zip stores: nothing in the file depends on when it was built


def compute() -> dict[str, np.ndarray]:
    """The arrays of the file: ``specular_K`` (the mip chain), ``irradiance`` (its cube) and ``brdf_lut``, all float32."""
    light = prefilter(studio_environment())
    arrays = {f"specular_{k}": level for k, level in enumerate(light.specular)}
    return {**arrays, "irradiance": light.irradiance, "brdf_lut": compute_brdf_lut()}


def encode(arrays: dict[str, np.ndarray]) -> bytes:
    """An .npz of ``arrays`` (as np.load reads it), the same bytes for the same arrays."""
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            entry = io.BytesIO()
            np.lib.format.write_array(entry, np.ascontiguousarray(array, dtype="<f4"), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, entry.getvalue(), compresslevel=9)
    return out.getvalue()


def packaged_path() -> Path:
    """Where the shipped file lives in the source tree (for rewriting it)."""
    return Path(str(resources.files("skinrender") / "data" / FILE_NAME))


@functools.cache
def packaged() -> dict[str, np.ndarray]:
    """The shipped arrays, read once per process; computed here instead when the file is missing
    (a source tree whose data was deleted), which gives the same arrays, only slower."""
    try:
        with np.load(packaged_path(), allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
    except FileNotFoundError:
        arrays = compute()
    for array in arrays.values():
        array.flags.writeable = False  # shared by every renderer of the process
    return arrays


def studio_prefiltered() -> PrefilteredEnvironment:
    """The studio's prefiltered light, from the shipped arrays."""
    arrays = packaged()
    levels = tuple(arrays[f"specular_{k}"] for k in range(sum(name.startswith("specular_") for name in arrays)))
    return PrefilteredEnvironment(levels, arrays["irradiance"])


def main(argv: list[str] | None = None) -> int:
    """Write the studio's light to the path given as the only argument, else to the packaged file."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m skinrender.renderer.studio_light", description=main.__doc__)
    parser.add_argument("out", nargs="?", type=Path, default=packaged_path(), help="where to write the .npz")
    target = parser.parse_args(sys.argv[1:] if argv is None else argv).out
    target.write_bytes(encode(compute()))
    print(f"wrote {target} ({target.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
