"""Read map images (PNG, PGM, ...) into 8-bit arrays, with map-friendly errors.

The array is ``uint8`` of shape ``(rows, columns, channels)``, row 0 the top of the image as
stored in the file. Palette images are expanded to RGB(A); 1-bit images become 0/255 grey.
Images with more than 8 bits per channel are refused rather than silently rescaled.

An image is refused *before* its pixels are decoded when its header declares more than
``max_pixels`` pixels (default :data:`DEFAULT_MAX_PIXELS`): a tiny compressed file may
declare a 60000 x 60000 image, and decoding it would take gigabytes. Decoding needs about
``channels`` bytes per pixel twice over (Pillow's buffer and the array), so the default
costs at most ~800 MB for an RGBA image.

``max_pixels`` is the only size rule. Pillow has its own, process-wide one
(``PIL.Image.MAX_IMAGE_PIXELS``, about 89.5 million pixels: a warning above it, an error
above twice it), which :func:`PIL.Image.open` applies; so the file is identified here from
Pillow's registry of formats (what ``Image.open`` does, without that check), which leaves
the process-wide setting alone and is safe from any thread. A few multi-image formats
(GIF frames, ICO, TIFF tiles) check Pillow's limit again while decoding; that refusal is
reported as Pillow's.
"""

from __future__ import annotations

import struct
from pathlib import Path
from typing import IO

import numpy as np
import numpy.typing as npt
from PIL import Image, ImageFile, UnidentifiedImageError

from core.maps.errors import MapFileNotFoundError, MapFormatError

__all__ = ["DEFAULT_MAX_PIXELS", "read_image_u8"]

DEFAULT_MAX_PIXELS = 100_000_000
"""The default cap on width x height of an image to import (100 megapixels: a 10 km x 10 km
floor at 1 m per pixel, or 500 m x 500 m at 5 cm)."""

_DIRECT_MODES = {"L", "LA", "RGB", "RGBA"}


def _check_max_pixels(max_pixels: int) -> None:
    if isinstance(max_pixels, bool) or not isinstance(max_pixels, int) or max_pixels < 1:
        raise ValueError(f"max_pixels must be a positive whole number, got {max_pixels!r}")


def _identify(fp: IO[bytes], filename: str) -> ImageFile.ImageFile:
    """The image in ``fp``, its header read and its pixels not, by the first of Pillow's
    registered formats that accepts it: :func:`PIL.Image.open`'s search (the common
    plugins first, then all) without its decompression-bomb check. Raises
    :class:`PIL.UnidentifiedImageError` when no format reads the file."""
    prefix = fp.read(16)
    tried: set[str] = set()
    for load_plugins in (Image.preinit, Image.init):
        load_plugins()
        for fmt in list(Image.ID):
            if fmt in tried:
                continue
            tried.add(fmt)
            factory, accept = Image.OPEN[fmt]
            verdict = True if accept is None else accept(prefix)
            if not verdict or isinstance(verdict, str):  # a string: why it is not this format
                continue
            fp.seek(0)
            try:
                return factory(fp, filename)
            except (SyntaxError, IndexError, TypeError, struct.error):
                continue  # not this format after all (Image.open goes on the same way)
    raise UnidentifiedImageError(f"cannot identify image file {filename!r}")


def read_image_u8(path: Path, *, max_pixels: int = DEFAULT_MAX_PIXELS) -> npt.NDArray[np.uint8]:
    """The image's channels as ``uint8[rows, columns, channels]``.

    Raises :class:`MapFormatError` for a file that is not a readable 8-bit image, or that
    declares more than ``max_pixels`` pixels (checked from the header, before decoding).
    """
    _check_max_pixels(max_pixels)
    try:
        exists = path.is_file()
    except OSError as exc:  # e.g. a name longer than the file system allows
        raise MapFormatError(f"image: cannot open {str(path)[:80]!r} ({exc.strerror})") from None
    if not exists:
        raise MapFileNotFoundError(str(path))
    try:
        with path.open("rb") as fp, _identify(fp, str(path)) as opened:
            width, height = opened.size  # from the header: nothing decoded yet
            if width < 1 or height < 1:
                raise MapFormatError(
                    f"image: {width} x {height} pixels has no pixels to read", source=str(path)
                )
            if width * height > max_pixels:
                raise MapFormatError(
                    f"image: {width} x {height} = {width * height} pixels is more than the "
                    f"limit of {max_pixels} pixels; crop or downscale the image (or raise "
                    "max_pixels if the machine has the memory)",
                    source=str(path),
                )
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
                    f"image: mode {mode!r} is not supported (8-bit grey or RGB expected); "
                    "save the image as an 8-bit greyscale PNG or PGM",
                    source=str(path),
                )
            data = np.asarray(img, dtype=np.uint8)
    except MapFormatError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        # Pillow's own limit, where a format's decoder checks it again (its warning, when
        # warnings are errors, as in the tests).
        raise MapFormatError(
            f"image: refused by Pillow's decompression-bomb check ({exc}); crop or downscale "
            "the image",
            source=str(path),
        ) from None
    except Exception as exc:
        # Pillow reports a corrupt or truncated file with many exception types (OSError,
        # ValueError, SyntaxError, EOFError, struct.error, zlib.error, IndexError, ...),
        # depending on the plugin and where the data goes wrong. Only Pillow runs in the
        # block above, so each of them means "this file is not a readable image".
        raise MapFormatError(
            f"image: cannot read the image ({type(exc).__name__}: {str(exc)[:160]}); "
            "is it a PNG or PGM file?",
            source=str(path),
        ) from None
    if data.ndim == 2:
        data = data[:, :, np.newaxis]
    return data
