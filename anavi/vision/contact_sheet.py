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


def _wrap(text: str, width_px: int, font: ImageFont.ImageFont) -> list[str]:
    """``text`` broken at spaces into lines that fit ``width_px`` (a word longer than that is shortened)."""
    lines: list[str] = []
    for word in text.split():
        if lines and font.getlength(lines[-1] + " " + word) <= width_px:
            lines[-1] += " " + word
        else:
            lines.append(_fit(word, width_px, font))
    return lines or [""]


def _ticks(draw: ImageDraw.ImageDraw, ticks: list[tuple[float, str]], y: float, left: float, right: float,
           font: ImageFont.ImageFont) -> None:
    """Tick marks at ``(x, label)`` below ``y``; a label that would overlap one drawn before is left out."""
    spans: list[tuple[float, float]] = []
    for x, label in ticks:
        draw.line([(x, y), (x, y + 6)], fill=_TICK, width=2)
        tw = font.getlength(label)
        lx = min(max(x - tw / 2, left), right - tw)
        if any(lx < b + 4 and a < lx + tw + 4 for a, b in spans):
            continue
        spans.append((lx, lx + tw))
        draw.text((lx, y + 4), label, fill=_TICK, font=font)


def _upscale(img: np.ndarray, k: int) -> np.ndarray:
    return img if k <= 1 else np.repeat(np.repeat(img, k, axis=0), k, axis=1)


def contact_sheet(panoramas: list[tuple[str, np.ndarray]],
                  ego: list[tuple] | None = None, scale: int | None = None, min_width_px: int = 1000) -> bytes:
    """Render a picture grid of panoramas (one per row, with azimuth ticks) and ego crops (rows below).

    Parameters
    ----------
    panoramas : list of (title, rgb)
        ``rgb`` is an (H, 4W, 3) uint8 panorama; below it, ticks mark the columns looking at azimuth
        45 (left edge), 0, 270, 180 and 90 degrees (degrees counter-clockwise from the scene's +x axis), and thin
        lines the view boundaries.
    ego : list of (title, rgb) or (title, rgb, bearing_deg), or None
        (H, W, 3) uint8 ego crops, drawn side by side (wrapped to the sheet width); with ``bearing_deg`` (the crop's
        centre azimuth, degrees) ticks below give the bearing at its left edge, centre and right edge.
    scale : every image is drawn ``scale`` times larger (nearest neighbour), so captions and ticks have room;
        default: the smallest integer that makes the widest image at least ``min_width_px`` wide (at least 2)
    min_width_px : see ``scale``, px

    Returns
    -------
    bytes : the sheet as PNG.  Captions wrap onto more lines instead of being cut.

    Raises
    ------
    ValueError
        When there is nothing to draw, or an image is not (H, W, 3) uint8 (or (H, 4W, 3) for panoramas).
    """
    ego = [tuple(e) + (None,) * (3 - len(e)) for e in (ego or [])]
    pans = [(str(t), _as_rgb(img, f"panorama {t!r}")) for t, img in panoramas]
    crops = [(str(t), _as_rgb(img, f"ego crop {t!r}"), b) for t, img, b in ego]
    if not pans and not crops:
        raise ValueError("contact_sheet: no panoramas and no ego crops to draw")
    for t, img in pans:
        if img.shape[1] % N_VIEWS:
            raise ValueError(f"contact_sheet: panorama {t!r} width {img.shape[1]} is not a multiple of {N_VIEWS}")
    widest = max([img.shape[1] for _, img in pans] + [img.shape[1] for _, img, _ in crops])
    k = max(1, int(scale)) if scale is not None else max(2, -(-int(min_width_px) // widest))
    pans = [(t, _upscale(img, k), img.shape[1] // N_VIEWS) for t, img in pans]
    crops = [(t, _upscale(img, k), b) for t, img, b in crops]
    font, small = _font(), _font(11)
    line_h = 16
    width = max([img.shape[1] for _, img, _ in pans] + [img.shape[1] for _, img, _ in crops]) + 2 * _PAD
    # lay out the ego crops in rows that fit the width
    crop_rows: list[list[tuple]] = [[]]
    used = _PAD
    for c in crops:
        if crop_rows[-1] and used + c[1].shape[1] + _PAD > width:
            crop_rows.append([])
            used = _PAD
        crop_rows[-1].append(c)
        used += c[1].shape[1] + _PAD
    crop_rows = [r for r in crop_rows if r]
    pan_titles = [_wrap(t, img.shape[1], font) for t, img, _ in pans]
    row_titles = [[_wrap(t, img.shape[1], font) for t, img, _ in row] for row in crop_rows]
    height = _PAD + sum(len(tl) * line_h + 2 + img.shape[0] + _TICK_H + _PAD for tl, (_, img, _) in zip(pan_titles, pans))
    height += sum(max(len(tl) for tl in tls) * line_h + 2 + max(img.shape[0] for _, img, _ in row) + _TICK_H + _PAD
                  for tls, row in zip(row_titles, crop_rows))
    sheet = Image.new("RGB", (width, height), _BG)
    draw = ImageDraw.Draw(sheet)
    y = _PAD
    for lines, (title, img, w) in zip(pan_titles, pans):
        h, w4 = img.shape[:2]
        for i, line in enumerate(lines):
            draw.text((_PAD, y + 2 + i * line_h), line, fill=_FG, font=font)
        y += len(lines) * line_h + 2
        sheet.paste(Image.fromarray(img), (_PAD, y))
        for v in range(1, N_VIEWS):
            x = _PAD + v * w * k
            draw.line([(x, y + h), (x, y + h + 4)], fill=_FG)
        ticks = []
        for az in TICKS_DEG:
            col = float(azimuth_to_column(az, w))
            col = 0.0 if col > N_VIEWS * w - 1 else col * k  # the left edge (45 deg) sits at column 0
            ticks.append((_PAD + col + 0.5, f"{az} deg"))
        _ticks(draw, ticks, y + h, _PAD, _PAD + w4, small)
        y += h + _TICK_H + _PAD
    for tls, row in zip(row_titles, crop_rows):
        x = _PAD
        title_h = max(len(tl) for tl in tls) * line_h + 2
        row_h = max(img.shape[0] for _, img, _ in row)
        for lines, (_, img, bearing) in zip(tls, row):
            for i, line in enumerate(lines):
                draw.text((x, y + 2 + i * line_h), line, fill=_FG, font=font)
            sheet.paste(Image.fromarray(img), (x, y + title_h))
            if bearing is not None:
                h, w = img.shape[:2]
                ticks = [(x + min(frac * w, w - 1), f"{(float(bearing) + off) % 360:.0f} deg")
                         for frac, off in ((0.5, 0.0), (0.0, 45.0), (1.0, -45.0))]  # the centre first: kept
                _ticks(draw, ticks, y + title_h + h, x, x + w, small)
            x += img.shape[1] + _PAD
        y += title_h + row_h + _TICK_H + _PAD
    return image_png(sheet)
