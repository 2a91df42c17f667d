"""Text in the SVG pictures and the HTML report: one named font stack, and label widths from
its first font's metrics so that the layout knows how much room a name takes."""

from __future__ import annotations

# Fonts with Verdana's wide metrics (DejaVu Sans and Bitstream Vera are drawn from the same
# design), so a width measured on the first holds for the next; the narrower Arial and the
# generic family only leave more room. A rasteriser that knows no generic family (some draw
# no text for `sans-serif` alone) finds a named one.
FONT_FAMILY = (
    "'DejaVu Sans', Verdana, 'Bitstream Vera Sans', Geneva, 'Liberation Sans', Arial, sans-serif"
)

# DejaVu Sans advance widths of the printable ASCII characters (U+0020..U+007E), in 1/1000 em,
# read from DejaVuSans.ttf's hmtx table; tests/test_render_labels.py reads them again from the
# font file where it is installed
_ADVANCE = (
    "318 401 460 838 636 950 780 275 390 390 500 838 318 361 318 337 636 636 636 636 636 636 "
    "636 636 636 636 337 337 838 838 838 531 1000 684 686 698 770 632 575 775 752 295 295 656 "
    "557 863 748 787 603 787 695 635 611 732 684 989 685 611 685 390 337 390 838 500 500 613 "
    "635 550 635 615 352 635 634 278 278 579 278 974 634 612 635 635 411 521 392 634 592 818 "
    "592 592 525 636 337 636 838"
)
ADVANCE = {chr(32 + k): int(w) / 1000 for k, w in enumerate(_ADVANCE.split())}
WIDE = 1.0  # any other character (accents, CJK, the ellipsis): a full em, never less room
ASCENT, DESCENT = 0.76, 0.24  # of the font size, above and below the baseline (ink, with room)


def text_width(text: str, font: float) -> float:
    """The advance width of ``text`` at ``font`` size (pixels), in the stack's first font."""
    return font * sum(ADVANCE.get(c, WIDE) for c in text)
