"""Animations: a run's rendered frames (PNG files) as an MP4, or a GIF where MP4 cannot be made.

MP4 (H.264, yuv420p, which every browser and player shows) goes through imageio-ffmpeg,
whose wheels ship their own ffmpeg binary, so nothing needs installing beside Python. The
GIF fallback uses Pillow (a dependency of matplotlib) with one adaptive palette per frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

FORMATS = ("auto", "mp4", "gif")
MACRO_BLOCK = 16  # H.264 frame sizes are padded to whole 16 x 16 macro blocks


def read_frames(frames: list[Path]) -> list[np.ndarray]:
    """The PNG files as (H, W, 3) uint8 RGB arrays, all of the first frame's size."""
    from PIL import Image

    if not frames:
        raise ValueError("frames=[] is not valid: expected at least one frame")
    images = []
    for path in frames:
        with Image.open(path) as image:
            rgb = image.convert("RGB")
            if images and rgb.size != (images[0].shape[1], images[0].shape[0]):
                rgb = rgb.resize((images[0].shape[1], images[0].shape[0]))
            images.append(np.asarray(rgb))
    return images


def pad_to_blocks(image: np.ndarray, block: int = MACRO_BLOCK) -> np.ndarray:
    """Pad an (H, W, 3) image with white to whole multiples of `block` pixels."""
    height, width = image.shape[:2]
    pad_h, pad_w = (-height) % block, (-width) % block
    if not (pad_h or pad_w):
        return image
    return np.pad(image, ((0, pad_h), (0, pad_w), (0, 0)), constant_values=255)


def write_mp4(frames: list[Path], path: Path, fps: float = 10.0) -> Path:
    """The frames as an H.264 MP4 at `fps` frames per second (imageio-ffmpeg)."""
    import imageio_ffmpeg

    images = [pad_to_blocks(image) for image in read_frames(frames)]
    height, width = images[0].shape[:2]
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    writer = imageio_ffmpeg.write_frames(str(tmp), (width, height), fps=fps, codec="libx264",
                                         pix_fmt_out="yuv420p", macro_block_size=1,
                                         quality=7, ffmpeg_log_level="error")
    writer.send(None)  # start ffmpeg
    try:
        for image in images:
            writer.send(np.ascontiguousarray(image))
    finally:
        writer.close()
    tmp.replace(path)
    return path


def write_gif(frames: list[Path], path: Path, fps: float = 10.0, colours: int = 32) -> Path:
    """The frames as a looping GIF at `fps` frames per second (Pillow), `colours` per frame."""
    from PIL import Image

    images = [Image.fromarray(image).quantize(colors=colours, method=Image.Quantize.MEDIANCUT)
              for image in read_frames(frames)]
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                   duration=max(20, int(round(1000.0 / fps))), loop=0, optimize=True)
    tmp.replace(path)
    return path


def write_animation(frames: list[Path], stem: Path, fps: float = 10.0,
                    fmt: str = "auto") -> Path:
    """The frames as `stem`.mp4 (fmt 'mp4', or 'auto' where imageio-ffmpeg works) or
    `stem`.gif (fmt 'gif', or 'auto' without a working ffmpeg); returns the file written."""
    if fmt not in FORMATS:
        raise ValueError(f"format={fmt!r} is not valid: expected one of {list(FORMATS)}")
    if not (fps > 0):
        raise ValueError(f"fps={fps!r} is not valid: expected > 0")
    stem = Path(stem)
    if fmt in ("auto", "mp4"):
        try:
            return write_mp4(frames, stem.with_suffix(".mp4"), fps)
        except (ImportError, RuntimeError, OSError) as error:
            if fmt == "mp4":
                raise ValueError(f"format='mp4' could not be written ({error}): install "
                                 "imageio-ffmpeg, or use format='gif'") from None
    return write_gif(frames, stem.with_suffix(".gif"), fps)
