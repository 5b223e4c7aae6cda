"""Images of capsules: the pixel convention, area coverage, scene composition, blur and the renderer.

PIXEL CONVENTION (every module of `imaging` and `contour`): **x right (column
index), y down (row index), pixel centres at integer coordinates**; pixel
``image[i, j]`` is the square ``|x - j| <= 1/2, |y - i| <= 1/2``.

Modules: `coverage` (exact area of a polygon in each pixel), `polygons`
(orientation, offset curves, signed distances), `scene` (the composition of a
capsule over the liquids and the point-spread blur, shared by the renderer and
the extractor's image model) and `rendering` (synthetic side-view images of a
solved shape). Nothing here imports the solver: `rendering.render_shape`
reads only the contour of the solution it is given.
"""

__all__ = ["Appearance", "ImageGeometry", "RenderedImage", "polygon_coverage", "render_profile", "render_shape",
           "write_image"]

_HOMES = {"Appearance": "rendering", "ImageGeometry": "rendering", "RenderedImage": "rendering",
          "render_profile": "rendering", "render_shape": "rendering", "write_image": "rendering",
          "polygon_coverage": "coverage"}


def __getattr__(name):
    if name in _HOMES:
        from importlib import import_module

        return getattr(import_module(f"{__name__}.{_HOMES[name]}"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
