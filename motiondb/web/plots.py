"""Small deterministic SVG line charts for the website (no plotting library needed).

A chart is a pure function of its data: coordinates are rounded to 0.1 px, so the same series
always give the same bytes. NaN values break a line (unfitted frames, missing markers).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from xml.sax.saxutils import escape

import numpy as np

PALETTE = (
    "#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf",
)
MAX_POINTS = 400


@dataclass(frozen=True)
class Series:
    """One line: its legend label and y values (same length as the chart's x)."""

    label: str
    y: np.ndarray


def _ticks(low: float, high: float, count: int = 5) -> list[float]:
    """Round tick values covering [low, high]."""
    if not math.isfinite(low) or not math.isfinite(high) or high <= low:
        return [low] if math.isfinite(low) else []
    raw = (high - low) / count
    magnitude = 10 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= raw)
    first = math.ceil(low / step) * step
    return [first + i * step for i in range(int((high - first) / step + 1e-9) + 1)]


def _label(value: float) -> str:
    text = f"{value:.3g}"
    return "0" if text in ("-0", "0") else text


def _decimate(x: np.ndarray, ys: Sequence[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
    if len(x) <= MAX_POINTS:
        return x, list(ys)
    pick = np.unique(np.linspace(0, len(x) - 1, MAX_POINTS).round().astype(int))
    return x[pick], [y[pick] for y in ys]


def _path(px: np.ndarray, py: np.ndarray) -> str:
    """SVG path data; a NaN starts a new sub-path."""
    parts: list[str] = []
    pen_down = False
    for a, b in zip(px, py, strict=True):
        if not (math.isfinite(a) and math.isfinite(b)):
            pen_down = False
            continue
        parts.append(f"{'L' if pen_down else 'M'}{a:.1f} {b:.1f}")
        pen_down = True
    return "".join(parts)


def line_chart(
    x: np.ndarray,
    series: Sequence[Series],
    *,
    title: str,
    x_label: str,
    y_label: str,
    width: int = 640,
    height: int = 240,
) -> str:
    """An SVG line chart of ``series`` over ``x`` with axes, ticks, labels and a legend."""
    x = np.asarray(x, dtype=float)
    x, ys = _decimate(x, [np.asarray(s.y, dtype=float) for s in series])
    left, right, top, bottom = 56, 12, 26, 40
    legend_rows = math.ceil(len(series) / 4)
    bottom += 16 * legend_rows
    plot_w, plot_h = width - left - right, height - top - bottom
    finite = np.concatenate([y[np.isfinite(y)] for y in ys]) if ys else np.array([])
    if finite.size == 0 or x.size == 0:
        y_low, y_high = 0.0, 1.0
    else:
        y_low, y_high = float(finite.min()), float(finite.max())
        if y_high - y_low < 1e-12:
            y_low, y_high = y_low - 0.5, y_high + 0.5
        pad = 0.05 * (y_high - y_low)
        y_low, y_high = y_low - pad, y_high + pad
    x_low, x_high = (float(x.min()), float(x.max())) if x.size else (0.0, 1.0)
    if x_high <= x_low:
        x_high = x_low + 1.0

    def sx(v: np.ndarray | float) -> np.ndarray | float:
        return left + (np.asarray(v) - x_low) / (x_high - x_low) * plot_w

    def sy(v: np.ndarray | float) -> np.ndarray | float:
        return top + (1.0 - (np.asarray(v) - y_low) / (y_high - y_low)) * plot_h

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 {width} {height}" '
        f'class="chart" role="img" aria-label="{escape(title, {chr(34): "&quot;"})}">',
        f"<title>{escape(title)}</title>",
        f'<text x="{left}" y="16" class="chart-title">{escape(title)}</text>',
        f'<rect x="{left}" y="{top}" width="{plot_w}" height="{plot_h}" class="chart-frame"/>',
    ]
    for tick in _ticks(y_low, y_high):
        y = float(sy(tick))
        out.append(f'<line x1="{left}" x2="{left + plot_w}" y1="{y:.1f}" y2="{y:.1f}" '
                   'class="chart-grid"/>')
        out.append(f'<text x="{left - 4}" y="{y + 4:.1f}" text-anchor="end">{_label(tick)}</text>')
    for tick in _ticks(x_low, x_high):
        xp = float(sx(tick))
        out.append(f'<text x="{xp:.1f}" y="{top + plot_h + 14}" text-anchor="middle">'
                   f"{_label(tick)}</text>")
    out.append(f'<text x="{left + plot_w / 2:.1f}" y="{top + plot_h + 30}" '
               f'text-anchor="middle">{escape(x_label)}</text>')
    out.append(f'<text transform="translate(12 {top + plot_h / 2:.1f}) rotate(-90)" '
               f'text-anchor="middle">{escape(y_label)}</text>')
    for index, (s, y) in enumerate(zip(series, ys, strict=True)):
        colour = PALETTE[index % len(PALETTE)]
        data = _path(np.asarray(sx(x)), np.asarray(sy(y)))
        if data:
            out.append(f'<path d="{data}" fill="none" stroke="{colour}" stroke-width="1.5"/>')
        lx = left + (index % 4) * (plot_w / 4)
        ly = top + plot_h + 46 + 16 * (index // 4)
        out.append(f'<rect x="{lx:.1f}" y="{ly - 9}" width="10" height="10" fill="{colour}"/>')
        out.append(f'<text x="{lx + 14:.1f}" y="{ly}">{escape(s.label)}</text>')
    out.append("</svg>")
    return "\n".join(out)
