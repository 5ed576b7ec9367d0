"""Text labels in a meshcat scene: a line of text drawn into a PNG texture on a thin box
(meshcat's Python API has neither text nor planes; Pillow draws the text in its default
font, no file read)."""

from __future__ import annotations

import io

import meshcat.geometry as mg
import numpy as np
from PIL import Image, ImageDraw, ImageFont

#: The font size of a label's texture (px).
_FONT_PX = 48


def text_label(text: str, height_m: float) -> tuple[mg.Box, mg.MeshBasicMaterial]:
    """A thin box ``height_m`` (m) tall showing ``text`` (dark on white) on its faces, in
    its x-y plane facing +z, and its material."""
    font = ImageFont.load_default(size=_FONT_PX)
    left, top, right, bottom = font.getbbox(text)
    pad = _FONT_PX // 4
    width_px, height_px = int(right - left) + 2 * pad, int(bottom - top) + 2 * pad
    image = Image.new("RGBA", (width_px, height_px), (255, 255, 255, 255))
    ImageDraw.Draw(image).text((pad - left, pad - top), text, font=font, fill=(20, 20, 20, 255))
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    texture = mg.ImageTexture(image=mg.PngImage(buffer.getvalue()))
    material = mg.MeshBasicMaterial(map=texture, transparent=True)
    width_m = height_m * width_px / height_px
    return mg.Box([width_m, height_m, 1e-3 * height_m]), material


def facing_minus_y() -> np.ndarray:
    """The rotation (4, 4) that turns a label's plane to face a camera looking along +y
    (text upright along +z)."""
    T = np.eye(4)
    T[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    return T
