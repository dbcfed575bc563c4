"""Closed-form room acoustics for the simulator tests, and an OBJ shoebox with named groups."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy import signal

from anavi.scenes.analytic_boxes import shoebox
from anavi.semantics.categories import MPCAT40


def sabine(volume, area, a):
    """Sabine's RT60 (s) of a room of ``volume`` (m^3) and surface ``area`` (m^2) with absorption ``a``."""
    return 0.161 * volume / (area * a)


def eyring(volume, area, a):
    """Eyring's RT60 (s) of a room of ``volume`` (m^3) and surface ``area`` (m^2) with absorption ``a``."""
    return 0.161 * volume / (-area * np.log(1 - a))


def schroeder_t20(ir, fs, band_hz=None):
    """T20 (s) from Schroeder backward integration, -5..-25 dB, optionally in one octave band."""
    x = np.asarray(ir, np.float64)
    if band_hz is not None:
        sos = signal.butter(3, [band_hz / np.sqrt(2), band_hz * np.sqrt(2)], "bandpass", fs=fs, output="sos")
        x = signal.sosfiltfilt(sos, x)
    edc = np.cumsum((x**2)[::-1])[::-1]
    edc_db = 10 * np.log10(edc / edc[0] + 1e-300)
    i, j = np.flatnonzero(edc_db <= -5)[0], np.flatnonzero(edc_db <= -25)[0]
    slope = np.polyfit(np.arange(i, j) / fs, edc_db[i:j], 1)[0]
    return -60.0 / slope


def write_room_obj(path: Path, groups: dict[str, str]) -> Path:
    """A 6 x 5 x 3 m shoebox of solid slabs as an OBJ with one ``g`` group per category name given
    (``{"wall": "Walls", ...}``); the wall slabs at x = 0 and x = 6 (boxes 3 and 4 of
    :func:`~anavi.scenes.analytic_boxes.shell_boxes`, 24 triangles) form their own group ``Panel``."""
    mesh = shoebox(6, 5, 3)
    cats = np.asarray(MPCAT40)[mesh.category_id]
    box = np.arange(len(mesh.faces)) // 12
    lines = [f"v {float(v[0])!r} {float(v[1])!r} {float(v[2])!r}" for v in mesh.vertices]
    for cat, name in groups.items():
        sel = cats == cat
        if cat == "wall":
            panel = sel & ((box == 2) | (box == 3))
            lines.append("g Panel")
            lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces[panel]]
            sel = sel & ~panel
        lines.append(f"g {name}")
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces[sel]]
    path.write_text("\n".join(lines) + "\n")
    return path
