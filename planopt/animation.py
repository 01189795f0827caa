"""Writing a matplotlib animation: GIF by Pillow, MP4 by ffmpeg where it is installed,
through a staged file so an interrupted render leaves nothing half-written."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

from planopt.errors import InputError

SUFFIXES = (".gif", ".mp4")


def writer_for(path: str | Path, fps: int):
    """The matplotlib writer for ``path``'s suffix; InputError if it cannot be written."""
    from matplotlib import animation

    suffix = Path(path).suffix.lower()
    if suffix == ".mp4":
        if not animation.FFMpegWriter.isAvailable():
            raise InputError("an .mp4 needs ffmpeg on PATH; install it or write a .gif",
                             field="--animate")
        return animation.FFMpegWriter(fps=fps)
    if suffix == ".gif":
        return animation.PillowWriter(fps=fps)
    raise InputError(f"{path}: the file name must end in .gif or .mp4", field="--animate")


def save_animation(fig, frames: int, draw: Callable[[int], None], path: str | Path,
                   fps: int, dpi: int = 72) -> None:
    """Render ``frames`` frames (``draw(k)`` updates the figure for frame k) into ``path``."""
    import matplotlib.pyplot as plt
    from matplotlib import animation

    path = Path(path)
    writer = writer_for(path, fps)
    staged = path.with_name(f".{path.stem}.{os.getpid()}.render{path.suffix}")
    try:
        animation.FuncAnimation(fig, draw, frames=frames, repeat=False).save(
            staged, writer=writer, dpi=dpi)
        os.replace(staged, path)
    finally:
        plt.close(fig)
        staged.unlink(missing_ok=True)
