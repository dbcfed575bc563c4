"""A contact sheet: panoramas with their azimuth ticks, and a few ego crops, as one PNG (Pillow)."""

from __future__ import annotations

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from anavi.png import image_png
from anavi.vision.camera import N_VIEWS, azimuth_to_column

TICKS_DEG: tuple[int, ...] = (45, 0, 270, 180, 90)
_PAD = 8
_TITLE_H = 18
_TICK_H = 16
_BG = (255, 255, 255)
_FG = (20, 20, 20)
_TICK = (200, 30, 30)


def _font(size: int = 13) -> ImageFont.ImageFont:
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow without FreeType sizes
        return ImageFont.load_default()


def _fit(text: str, width_px: int, font: ImageFont.ImageFont) -> str:
    """``text`` shortened with an ellipsis to fit ``width_px``."""
    if font.getlength(text) <= width_px:
        return text
    while text and font.getlength(text + "...") > width_px:
        text = text[:-1]
    return text + "..."


def _as_rgb(img: np.ndarray, where: str) -> np.ndarray:
    a = np.asarray(img)
    if a.ndim == 2:
        a = np.repeat(a[..., None], 3, axis=2)
    if a.ndim != 3 or a.shape[2] != 3 or a.dtype != np.uint8:
        raise ValueError(f"contact_sheet: {where} must be an (H, W, 3) uint8 image, got {a.shape} {a.dtype}")
    return a


def contact_sheet(panoramas: list[tuple[str, np.ndarray]],
                  ego: list[tuple[str, np.ndarray]] | None = None) -> bytes:
    """Render a picture grid of panoramas (one per row, with azimuth ticks) and ego crops (one row).

    Parameters
    ----------
    panoramas : list of (title, rgb)
        ``rgb`` is an (H, 4W, 3) uint8 panorama; below it, ticks mark the columns looking at azimuth
        45 (left edge), 0, 270, 180 and 90 degrees, and thin lines the view boundaries.
    ego : list of (title, rgb) or None
        (H, W, 3) uint8 ego crops, drawn side by side in a last row (wrapped to the sheet width).

    Returns
    -------
    bytes : the sheet as PNG.

    Raises
    ------
    ValueError
        When there is nothing to draw, or an image is not (H, W, 3) uint8 (or (H, 4W, 3) for panoramas).
    """
    ego = list(ego or [])
    pans = [(str(t), _as_rgb(img, f"panorama {t!r}")) for t, img in panoramas]
    crops = [(str(t), _as_rgb(img, f"ego crop {t!r}")) for t, img in ego]
    if not pans and not crops:
        raise ValueError("contact_sheet: no panoramas and no ego crops to draw")
    for t, img in pans:
        if img.shape[1] % N_VIEWS:
            raise ValueError(f"contact_sheet: panorama {t!r} width {img.shape[1]} is not a multiple of {N_VIEWS}")
    font = _font()
    width = max([img.shape[1] for _, img in pans] + [img.shape[1] for _, img in crops]) + 2 * _PAD
    # lay out the ego crops in rows that fit the width
    crop_rows: list[list[tuple[str, np.ndarray]]] = [[]]
    used = _PAD
    for t, img in crops:
        if crop_rows[-1] and used + img.shape[1] + _PAD > width:
            crop_rows.append([])
            used = _PAD
        crop_rows[-1].append((t, img))
        used += img.shape[1] + _PAD
    crop_rows = [r for r in crop_rows if r]
    height = _PAD + sum(_TITLE_H + img.shape[0] + _TICK_H + _PAD for _, img in pans)
    height += sum(_TITLE_H + max(img.shape[0] for _, img in row) + _PAD for row in crop_rows)
    sheet = Image.new("RGB", (width, height), _BG)
    draw = ImageDraw.Draw(sheet)
    y = _PAD
    for title, img in pans:
        h, w4 = img.shape[:2]
        w = w4 // N_VIEWS
        draw.text((_PAD, y + 2), title, fill=_FG, font=font)
        y += _TITLE_H
        sheet.paste(Image.fromarray(img), (_PAD, y))
        for k in range(1, N_VIEWS):
            x = _PAD + k * w
            draw.line([(x, y + h), (x, y + h + 4)], fill=_FG)
        for az in TICKS_DEG:
            col = float(azimuth_to_column(az, w))
            col = 0.0 if col > w4 - 1 else col  # the left edge (45 deg) sits at column 0
            x = _PAD + col + 0.5
            draw.line([(x, y + h), (x, y + h + 6)], fill=_TICK, width=2)
            label = f"{az}"
            lx = min(max(x - 8, _PAD), _PAD + w4 - 24)
            draw.text((lx, y + h + 4), label, fill=_TICK, font=_font(11))
        y += h + _TICK_H + _PAD
    for row in crop_rows:
        x = _PAD
        row_h = max(img.shape[0] for _, img in row)
        for title, img in row:
            draw.text((x, y + 2), _fit(title, img.shape[1], font), fill=_FG, font=font)
            sheet.paste(Image.fromarray(img), (x, y + _TITLE_H))
            x += img.shape[1] + _PAD
        y += _TITLE_H + row_h + _PAD
    return image_png(sheet)
