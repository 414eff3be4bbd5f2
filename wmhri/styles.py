"""Image styles by name: each a renderer with `render(state, rng)` and `render_many`."""

from __future__ import annotations

from wmhri.photo import PhotoConfig, PhotoRenderer
from wmhri.render import RenderConfig, Renderer

STYLES = ("render", "photo")  # as params.py's images.style: the default first


def renderer(style: str, size: int) -> Renderer | PhotoRenderer:
    """The renderer of `style` at `size` x `size` pixels."""
    if style == "photo":
        return PhotoRenderer(PhotoConfig(size=size))
    if style == "render":
        return Renderer(RenderConfig(size=size))
    raise ValueError(f"unknown image style {style!r}; one of {', '.join(STYLES)}")
