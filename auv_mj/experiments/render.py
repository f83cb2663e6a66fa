"""One draw pass of a matplotlib figure into both a PNG and a PDF (`png_and_pdf`).

``Figure.savefig`` draws the whole figure once per format. For the study's figures the draw itself
(tick location and formatting, text layout, every artist's set-up: matplotlib's Python side) is most
of the cost and the backends' output the smaller part, so the second ``savefig`` costs nearly as much
as the first. `png_and_pdf` draws once, at the PNG's resolution, through `_PngPdfRenderer`, which
hands every drawing primitive to an Agg renderer (the PNG: pixel for pixel what ``savefig`` writes)
and to a PDF renderer, its coordinates scaled from pixels to points (line widths, font sizes and
dashes are in points for both already). Rasterised artists go to the PDF as an image of the same
resolution, as matplotlib's own mixed-mode renderer does.

The PDF's layout is the PNG's: texts are laid out with Agg's hinted metrics, which make a line of
DejaVu Sans up to ~1-3 % wider than its unhinted PDF outline. A single-line text at 0 or 90 degrees
is moved by the share of that difference its alignment implies (centred: half, right-aligned: all),
so titles, labels and tick labels sit where ``savefig``'s PDF puts them; a multi-line text keeps the
raster's placement (at most half that difference off: a few points on a page-wide line), and a
legend's frame is sized for the raster's (slightly wider) text.
"""

from __future__ import annotations

import io

import numpy as np

__all__ = ["png_and_pdf", "PNG_COMPRESS_LEVEL"]

#: zlib level of the PNG: an opaque figure is written as RGB at level 3, about as small as matplotlib's
#: RGBA at level 6 (the study's 48 PNGs: 7.7 MB, were 7.9) and encoded in half the time
PNG_COMPRESS_LEVEL = 3
#: the share of a line's width difference (raster - PDF metrics) each alignment moves it by
_ALONG = {"left": 0.0, "center": 0.5, "right": 1.0}
_ALONG_ROTATED = {"bottom": 0.0, "baseline": 0.0, "center": 0.5, "center_baseline": 0.5, "top": 1.0}
#: (text, ismath, font, dpi) -> raster minus PDF width [px], shared by the figures a process draws
#: (tick labels repeat); emptied when it holds `_WIDTHS_MAX`
_WIDTHS: dict[tuple, float] = {}
_WIDTHS_MAX = 20_000
#: this process's renderers by (width, height [px], dpi)
_RENDERERS: dict[tuple, _PngPdfRenderer] = {}


def png_and_pdf(fig, dpi: float) -> tuple[bytes, bytes]:
    """The figure as PNG bytes (at `dpi`) and PDF bytes, from one draw.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        A figure without a layout engine (drawn as ``savefig`` with its defaults draws it: no
        tight bounding box); its dpi is set to `dpi`.
    dpi : float
        The PNG's resolution [pixels per inch], also that of the PDF's rasterised artists.
    """
    from matplotlib import cbook

    if fig.get_layout_engine() is not None:
        raise ValueError("png_and_pdf draws once: a figure with a layout engine needs savefig")
    fig.set_dpi(dpi)
    w_px, h_px = fig.canvas.get_width_height(physical=True)
    # one renderer per size, reused: matplotlib caches text metrics per renderer (tick labels repeat)
    renderer = _RENDERERS.pop((w_px, h_px, dpi), None) or _PngPdfRenderer(w_px, h_px, dpi)
    renderer.begin(*fig.get_size_inches())
    with cbook._setattr_cm(fig.canvas, _is_saving=True):
        fig.draw(renderer)
    out = renderer.png(), renderer.pdf_bytes()
    _RENDERERS[w_px, h_px, dpi] = renderer
    return out


class _PngPdfRenderer:
    """Draws every primitive into an Agg renderer (pixels, y down for text) and a PDF renderer
    (points, y up); everything else (text metrics, points_to_pixels, ...) is the Agg renderer's,
    so the figure is laid out once, for the raster. `begin` starts a figure."""

    def __init__(self, w_px: int, h_px: int, dpi: float):
        from matplotlib.backends.backend_agg import RendererAgg
        from matplotlib.transforms import Affine2D

        self.dpi = dpi
        self.agg = RendererAgg(w_px, h_px, dpi)
        self._k = 72.0 / dpi                       # points per pixel
        self._to_points = Affine2D().scale(self._k)
        self._raster = None                        # the PDF's raster while rasterising

    def begin(self, w_in: float, h_in: float) -> None:
        """A blank raster and a new PDF of one `w_in` x `h_in` [in] page."""
        from matplotlib.backends.backend_pdf import PdfFile, RendererPdf

        self.agg.clear()
        self._pdf_buf = io.BytesIO()
        self._file = PdfFile(self._pdf_buf)
        self._file.newPage(w_in, h_in)
        self._pdf = RendererPdf(self._file, self.dpi, h_in, w_in)
        self._raster = None
        # matplotlib's rasterisation bookkeeping (`artist.allow_rasterization`) lives on the renderer
        self._raster_depth = 0
        self._rasterizing = False

    def __getattr__(self, name):
        return getattr(self.agg, name)

    # -- the PDF side ----------------------------------------------------------------------------

    def _vector_gc(self, gc):
        """`gc` with its clip rectangle and clip path in points."""
        from matplotlib.transforms import TransformedPath

        rect = gc.get_clip_rectangle()
        path, affine = gc.get_clip_path()
        if rect is None and path is None:
            return gc
        out = self._pdf.new_gc()
        out.copy_properties(gc)
        if rect is not None:
            out.set_clip_rectangle(rect.transformed(self._to_points))
        if path is not None:
            out.set_clip_path(TransformedPath(path, affine + self._to_points))
        return out

    def _text_point(self, x, y, s, prop, angle, ismath, mtext) -> tuple[float, float]:
        """The PDF position [pt] of a line of text Agg draws at (x, y) [px, y down]."""
        y = self.agg.height - y
        along = None
        if mtext is not None and angle in (0, 90):
            if angle == 0 or mtext.get_rotation_mode() == "anchor":
                along = _ALONG.get(mtext.get_horizontalalignment())
            else:
                along = _ALONG_ROTATED.get(mtext.get_verticalalignment())
        if along:
            shift = along * self._width_difference(s, prop, ismath)
            x, y = (x + shift, y) if angle == 0 else (x, y + shift)
        return x * self._k, y * self._k

    def _width_difference(self, s, prop, ismath) -> float:
        """The raster's width of a line of text minus the PDF's [px]."""
        key = (s, ismath, tuple(prop.get_family()), prop.get_slant(), prop.get_variant(), prop.get_weight(),
               prop.get_stretch(), prop.get_size(), prop.get_file(), prop.get_math_fontfamily(), self.dpi)
        dw = _WIDTHS.get(key)
        if dw is None:
            if len(_WIDTHS) >= _WIDTHS_MAX:
                _WIDTHS.clear()
            w_raster = self.agg.get_text_width_height_descent(s, prop, ismath)[0]
            w_vector = self._pdf.get_text_width_height_descent(s, prop, ismath)[0] / self._k
            dw = _WIDTHS[key] = w_raster - w_vector
        return dw

    # -- primitives ------------------------------------------------------------------------------

    def open_group(self, s, gid=None):
        pass

    def close_group(self, s):
        pass

    def new_gc(self):
        return self._pdf.new_gc()          # Agg reads any GraphicsContextBase

    def draw_path(self, gc, path, transform, rgbFace=None):
        self.agg.draw_path(gc, path, transform, rgbFace)
        if self._raster is not None:
            self._raster.draw_path(gc, path, transform, rgbFace)
        else:
            self._pdf.draw_path(self._vector_gc(gc), path, transform + self._to_points, rgbFace)

    def draw_markers(self, gc, marker_path, marker_trans, path, trans, rgbFace=None):
        self.agg.draw_markers(gc, marker_path, marker_trans, path, trans, rgbFace)
        if self._raster is not None:
            self._raster.draw_markers(gc, marker_path, marker_trans, path, trans, rgbFace)
        else:
            self._pdf.draw_markers(self._vector_gc(gc), marker_path, marker_trans + self._to_points, path,
                                   trans + self._to_points, rgbFace)

    def draw_path_collection(self, gc, master_transform, paths, all_transforms, offsets, offset_trans, *args,
                             **kwargs):
        self.agg.draw_path_collection(gc, master_transform, paths, all_transforms, offsets, offset_trans, *args,
                                      **kwargs)
        if self._raster is not None:
            self._raster.draw_path_collection(gc, master_transform, paths, all_transforms, offsets, offset_trans,
                                              *args, **kwargs)
        else:
            # each path: all_transforms[i], then master_transform, then the offset (through offset_trans):
            # scaling the last two scales the whole (the scale commutes with the translation it follows)
            self._pdf.draw_path_collection(self._vector_gc(gc), master_transform + self._to_points, paths,
                                           all_transforms, offsets, offset_trans + self._to_points, *args, **kwargs)

    def draw_image(self, gc, x, y, im, transform=None):
        if transform is not None:            # Agg's option_scale_image() is False: never asked
            raise NotImplementedError("transformed images")
        self.agg.draw_image(gc, x, y, im)
        if self._raster is not None:
            self._raster.draw_image(gc, x, y, im)
        else:
            self._pdf.draw_image(self._vector_gc(gc), x * self._k, y * self._k, im)

    def draw_text(self, gc, x, y, s, prop, angle, ismath=False, mtext=None):
        self.agg.draw_text(gc, x, y, s, prop, angle, ismath, mtext)
        if self._raster is not None:
            self._raster.draw_text(gc, x, y, s, prop, angle, ismath, mtext)
        else:
            px, py = self._text_point(x, y, s, prop, angle, ismath, mtext)
            self._pdf.draw_text(self._vector_gc(gc), px, py, s, prop, angle, ismath, mtext)

    def draw_tex(self, gc, x, y, s, prop, angle, *, mtext=None):
        self.agg.draw_tex(gc, x, y, s, prop, angle, mtext=mtext)
        if self._raster is not None:
            self._raster.draw_tex(gc, x, y, s, prop, angle, mtext=mtext)
        else:
            self._pdf.draw_tex(self._vector_gc(gc), x * self._k, (self.agg.height - y) * self._k, s, prop, angle,
                               mtext=mtext)

    def start_rasterizing(self):
        from matplotlib.backends.backend_agg import RendererAgg

        self._raster = RendererAgg(self.agg.width, self.agg.height, self.dpi)

    def stop_rasterizing(self):
        raster, self._raster = self._raster, None
        if raster is None:
            return
        img = np.asarray(raster.buffer_rgba())
        drawn = img[..., 3] != 0
        rows, cols = np.flatnonzero(drawn.any(axis=1)), np.flatnonzero(drawn.any(axis=0))
        if rows.size:       # the drawn part, as an image at its place (rows top down)
            crop = img[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]
            self._pdf.draw_image(self._pdf.new_gc(), cols[0] * self._k, (self.agg.height - rows[-1] - 1) * self._k,
                                 crop[::-1])

    # -- output ----------------------------------------------------------------------------------

    def pdf_bytes(self) -> bytes:
        self._pdf.finalize()
        self._file.finalize()
        self._file.close()
        return self._pdf_buf.getvalue()

    def png(self) -> bytes:
        import matplotlib as mpl
        from PIL import Image, PngImagePlugin

        rgba = np.asarray(self.agg.buffer_rgba())
        img = Image.frombuffer("RGBA", (rgba.shape[1], rgba.shape[0]), rgba, "raw", "RGBA", 0, 1)
        if rgba[..., 3].min() == 255:
            img = img.convert("RGB")
        info = PngImagePlugin.PngInfo()
        info.add_text("Software", f"Matplotlib version{mpl.__version__}, https://matplotlib.org/")
        buf = io.BytesIO()
        img.save(buf, format="png", pnginfo=info, dpi=(self.dpi, self.dpi), compress_level=PNG_COMPRESS_LEVEL)
        return buf.getvalue()
