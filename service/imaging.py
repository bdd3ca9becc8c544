"""Image bytes to an 8-bit gray array, with the limits checked before any pixel is decoded.

1. The header is read with Pillow (``Image.open`` reads only the header): the format must
   be one OpenCV decodes here (PNG, JPEG, WebP, BMP, TIFF) and width × height must be within
   ``max_pixels``, so a decompression bomb is answered 413 before an allocation.
2. ``cv2.imdecode`` decodes (``IMREAD_UNCHANGED``: depth and alpha kept); no image back
   means truncated or corrupt data (422).
3. To gray: 16-bit scaled to 8-bit, colour (BGR, and CMYK, which OpenCV hands back as BGR
   or BGRA) to luma, alpha composited over the ground (transparent is ground, not ink): white
   for dark ink, black for light ink (a white logo on a transparent ground), and for ``auto``
   the opposite of what the opaque pixels are on average (:func:`ground_for`).
   Floating-point samples are refused (415): their range is not defined.
"""

from __future__ import annotations

import io
import warnings
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt
from PIL import Image, UnidentifiedImageError

from service.problems import LimitExceeded, ServiceError, UnsupportedMediaType

# Pillow only reads headers here (OpenCV decodes); its own bomb guard would refuse before we
# can name the size, and ``max_pixels`` below is the limit that applies.
Image.MAX_IMAGE_PIXELS = None

#: Pillow format names of the images we take.
FORMATS = {"PNG": "image/png", "JPEG": "image/jpeg", "WEBP": "image/webp", "BMP": "image/bmp",
           "TIFF": "image/tiff"}  # fmt: skip


class BadImage(ServiceError):
    """The image is truncated, corrupt or empty."""

    status = 422
    kind = "invalid-image"
    title = "Invalid image"


@dataclass(frozen=True, slots=True)
class Header:
    """What the header says: format, size, Pillow mode (e.g. ``L``, ``RGBA``, ``CMYK``, ``I;16``)."""

    format: str
    width: int
    height: int
    mode: str


def read_header(data: bytes, max_pixels: int) -> Header:
    """Format and size from the header only; 415 for non-images, 413 beyond ``max_pixels``."""
    if not data:
        raise BadImage("the image is empty (0 bytes)", field="image")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with Image.open(io.BytesIO(data)) as im:
                fmt, (w, h), mode = str(im.format), im.size, str(im.mode)
    except (UnidentifiedImageError, OSError, ValueError, SyntaxError) as exc:
        raise UnsupportedMediaType(
            f"the body is not an image this service decodes ({', '.join(FORMATS)})", field="image"
        ) from exc
    if fmt not in FORMATS:
        raise UnsupportedMediaType(f"{fmt} images are not taken; send {', '.join(FORMATS)}", field="image")
    if w <= 0 or h <= 0:
        raise BadImage(f"the image header gives a size of {w} x {h}", field="image")
    if w * h > max_pixels:
        raise LimitExceeded(f"the image is {w} x {h} = {w * h} pixels; the limit is {max_pixels}",
                            limit=max_pixels, actual=w * h, field="image")  # fmt: skip
    if mode in ("F", "I") or mode.startswith("F;"):
        raise UnsupportedMediaType(f"{mode!r} (floating-point or 32-bit integer) samples are not taken; "
                                   "send 8- or 16-bit images", field="image")  # fmt: skip
    return Header(fmt, w, h, mode)


def ground_for(ink: str) -> int | None:
    """The gray level a transparent pixel gets for ``ink`` (``dark``, ``light``; None: ``auto``)."""
    return {"dark": 255, "light": 0}.get(ink)


def to_gray(img: npt.NDArray[np.generic], ground: int | None = 255) -> npt.NDArray[np.uint8]:
    """8-bit gray from what ``cv2.imdecode`` returned (see the module docstring).

    ``ground``: the gray of transparent pixels; None: black if the opaque ones (alpha ≥ 50%)
    are light on average (luma ≥ 128), else white.
    """
    if img.dtype == np.uint16:
        img = (img.astype(np.uint32) * 255 + 32767) // 65535
        img = img.astype(np.uint8)
    elif img.dtype != np.uint8:
        raise UnsupportedMediaType(f"{img.dtype} samples are not taken; send 8- or 16-bit images",
                                   field="image")  # fmt: skip
    a = np.asarray(img, dtype=np.uint8)
    if a.ndim == 2:
        return a
    channels = a.shape[2]
    if channels == 1:
        return np.ascontiguousarray(a[:, :, 0])
    if channels == 3:
        return np.asarray(cv2.cvtColor(a, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
    if channels == 4:
        gray = cv2.cvtColor(a[:, :, :3], cv2.COLOR_BGR2GRAY).astype(np.float64)
        alpha = a[:, :, 3].astype(np.float64) / 255.0
        if ground is None:
            opaque = alpha >= 0.5
            ground = 0 if opaque.any() and float(gray[opaque].mean()) >= 128.0 else 255
        out = alpha * gray + (1.0 - alpha) * float(ground)
        return np.asarray(np.clip(np.round(out), 0, 255), dtype=np.uint8)
    raise UnsupportedMediaType(f"images with {channels} channels are not taken", field="image")


def decode(data: bytes, max_pixels: int, ground: int | None = 255) -> tuple[npt.NDArray[np.uint8], Header]:
    """Check the header, decode, convert to gray; every failure is a problem naming ``image``.

    ``ground``: the gray of transparent pixels (:func:`to_gray`).
    """
    header = read_header(data, max_pixels)
    buf = np.frombuffer(data, dtype=np.uint8)
    img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED | cv2.IMREAD_ANYDEPTH)
    if img is None or img.size == 0:
        raise BadImage(
            f"the {header.format} data is truncated or corrupt (it does not decode)", field="image"
        )
    if img.shape[0] != header.height or img.shape[1] != header.width:
        raise BadImage("the decoded size does not match the header", field="image")
    return to_gray(img, ground), header
