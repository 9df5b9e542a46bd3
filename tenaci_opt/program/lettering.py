"""Text as strokes of lines and arcs (the report's "ENJOY!": J is a line and a half circle,
O a full circle, every other letter lines)."""

from __future__ import annotations

from ..core.errors import InvalidInputError
from .strokes import Arc, Line, Stroke

# Each glyph in a box of height 1: (advance width, strokes in glyph units).
_GLYPHS: dict[str, tuple[float, list]] = {
    "E": (0.6, [Line(((0.6, 1.0), (0.0, 1.0), (0.0, 0.0), (0.6, 0.0))),
                Line(((0.0, 0.5), (0.45, 0.5)))]),
    "N": (0.6, [Line(((0.0, 0.0), (0.0, 1.0), (0.6, 0.0), (0.6, 1.0)))]),
    "J": (0.6, [Line(((0.6, 1.0), (0.6, 0.3))), Arc((0.6, 0.3), (0.3, 0.3), -180.0)]),
    "O": (1.0, [Arc((0.5, 0.0), (0.5, 0.5), 360.0)]),
    "Y": (0.6, [Line(((0.0, 1.0), (0.3, 0.5), (0.6, 1.0))), Line(((0.3, 0.5), (0.3, 0.0)))]),
    "!": (0.0, [Line(((0.0, 1.0), (0.0, 0.3))), Line(((0.0, 0.08), (0.0, 0.0)))]),
    " ": (0.6, []),
}
LETTER_GAP = 0.3


TEXT_HEIGHT = 0.025
TEXT_MARGIN = 0.04  # from the sheet's corner nearest x = -inf, y = -inf: in reach at pitch 0


def sheet_text_strokes(text: str, sheet) -> list[Stroke]:
    """`text` written on the sheet, from near its corner nearest x = -inf, y = -inf."""
    origin = (sheet.x[0] + TEXT_MARGIN, sheet.y[0] + TEXT_MARGIN)
    return text_strokes(text, origin, TEXT_HEIGHT)


def text_strokes(text: str, origin: tuple[float, float], height: float) -> list[Stroke]:
    """Strokes writing `text` with its lower-left corner at `origin` (world x, y), letters
    `height` m tall, reading along +x with their tops towards +y."""
    unknown = sorted(set(text) - set(_GLYPHS))
    if unknown:
        raise InvalidInputError(
            f"cannot write {''.join(unknown)!r}; letters available: {''.join(sorted(_GLYPHS))!r}")
    ox, oy = origin
    strokes: list[Stroke] = []
    cursor = 0.0

    def at(u: float, v: float) -> tuple[float, float]:
        return (ox + (cursor + u) * height, oy + v * height)

    for char in text:
        width, glyph = _GLYPHS[char]
        for stroke in glyph:
            if isinstance(stroke, Line):
                strokes.append(Line(tuple(at(u, v) for u, v in stroke.points)))
            else:
                strokes.append(Arc(at(*stroke.start), at(*stroke.center), stroke.angle))
        cursor += width + LETTER_GAP
    return strokes
