"""Read map images (PNG, PGM, ...) into 8-bit arrays, with map-friendly errors.

The array is ``uint8`` of shape ``(rows, columns, channels)``, row 0 the top of the image as
stored in the file. Palette images are expanded to RGB(A); 1-bit images become 0/255 grey.
Images with more than 8 bits per channel are refused rather than silently rescaled.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt
from PIL import Image, UnidentifiedImageError

from core.maps.errors import MapFileNotFoundError, MapFormatError

__all__ = ["read_image_u8"]

_DIRECT_MODES = {"L", "LA", "RGB", "RGBA"}


def read_image_u8(path: Path) -> npt.NDArray[np.uint8]:
    """The image's channels as ``uint8[rows, columns, channels]``."""
    if not path.is_file():
        raise MapFileNotFoundError(str(path))
    try:
        with Image.open(path) as opened:
            opened.load()
            img: Image.Image = opened
            mode = img.mode
            if mode == "1":
                img = img.convert("L")
            elif mode == "P":
                img = img.convert("RGBA" if "transparency" in img.info else "RGB")
            elif mode == "PA":
                img = img.convert("RGBA")
            elif mode not in _DIRECT_MODES:
                raise MapFormatError(
                    f"image mode {mode!r} is not supported (8-bit grey or RGB expected); "
                    "save the image as an 8-bit greyscale PNG or PGM",
                    source=str(path),
                )
            data = np.asarray(img, dtype=np.uint8)
    except (UnidentifiedImageError, OSError) as exc:
        raise MapFormatError(
            f"cannot read the image ({exc}); is it a PNG or PGM file?", source=str(path)
        ) from exc
    if data.ndim == 2:
        data = data[:, :, np.newaxis]
    return data
