"""The prescription as a PDF (fpdf2): the printable page's content, plots as vector paths.

fpdf2 is pure Python and draws with the PDF core fonts (no font files, no system libraries);
the plots are the same layouts as the page's SVG (:mod:`service.render.plot`), drawn as lines
and polylines, never as images. Core fonts hold Windows-1252 only: any other character (a
patient reference may hold any) is printed as ``[U+XXXX]`` rather than lost.

The patient's sheet comes first, the clinician's report starts on a new page; the page header
draws the running line, the red band of a superseded plan ("superseded by revision N - do not
use") and, when the plan records overrides, the red box naming them, so that every page
carries them.
"""

from service.render.pdf.document import render_pdf
from service.render.pdf.page import MEDIA_TYPE, latin

__all__ = ["MEDIA_TYPE", "latin", "render_pdf"]
