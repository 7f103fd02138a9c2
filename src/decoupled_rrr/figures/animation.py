"""Animation of a planned motion: the robot (left) beside its torque trace (right), moving in time.

:func:`animate` writes a GIF (Pillow, one palette for every frame) and, where ffmpeg exists, an
MP4 (H.264) with :class:`~matplotlib.animation.FFMpegWriter`, from one pass over the frames; the
static background is drawn once and each frame's moving artists are laid over it. The robot is
drawn by :func:`decoupled_rrr.figures.drawing.draw_robot`; the right panel
shows tau_1, tau_2 and tau_3 over the whole motion (faint), the part already travelled (solid), a
cursor at the current instant and the singular instants. Frames are taken uniformly in time plus
one at each singular instant, so the singular configurations are always shown.

Frames are few and small on purpose (default 72 frames of 640 x 288 px), so that the paper's
Case 2 renders in a few seconds and embeds in a report.
"""

from __future__ import annotations

import contextlib
import os
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["AnimationResult", "frame_times", "animate", "ffmpeg_available"]


@dataclass(frozen=True)
class AnimationResult:
    """What :func:`animate` wrote.

    Attributes
    ----------
    gif : Path
    mp4 : Path or None
        None when ffmpeg is missing or MP4 was not asked for.
    times : ndarray, shape (F,)
        Plan time of each frame (s).
    fps : float
        Playback frames per second.
    size : tuple of int
        (width, height) of a frame in pixels.
    seconds : float
        Wall time spent rendering.
    """

    gif: Path
    mp4: Path | None
    times: np.ndarray
    fps: float
    size: tuple
    seconds: float


def ffmpeg_available() -> bool:
    """True if matplotlib finds an ffmpeg executable."""
    from matplotlib.animation import FFMpegWriter

    return bool(FFMpegWriter.isAvailable())


def frame_times(plan, frames: int = 72) -> np.ndarray:
    """``frames`` uniform instants over the plan plus its singular instants, sorted, shape (F,)."""
    T = plan.spec.duration
    t = np.linspace(0.0, T, int(frames))
    t = np.union1d(t, np.asarray(plan.singular_times, dtype=float))
    # drop uniform instants closer than a quarter frame to a singular one (keep the exact instant)
    keep = np.ones(len(t), dtype=bool)
    for ts in plan.singular_times:
        keep &= ~((np.abs(t - ts) < 0.25 * T / max(frames - 1, 1)) & (t != ts))
    return t[keep]


def _view_limits(design, poses, margin: float = 0.05):
    """x and y limits (m) that hold every point of the robot over ``poses`` (F, 3)."""
    from ..geometry import inverse_geometry

    j = inverse_geometry(design, poses, mask=True)
    pts = np.concatenate(
        [np.broadcast_to(design.base, j.A.shape).reshape(-1, 2), j.A.reshape(-1, 2), j.B.reshape(-1, 2)]
    )
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    lo, hi = pts.min(0) - margin, pts.max(0) + margin
    c, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    return (c[0] - half, c[0] + half), (c[1] - half, c[1] + half)


def _freeze_background(fig, *, dynamic, titles, image: bool = True):
    """Render everything that does not move once; returns it (RGBA array) and, with ``image``, shows
    it as a figure image behind the rest.

    The static parts (axes, ticks, labels, grid, legend, faint traces) are the costly ones to draw;
    after this each frame draws only the moving artists (over the background image, or over a
    transparent canvas to be composited with the returned array), at identical pixels.
    """
    import numpy as np

    saved = [(a, a.get_visible()) for a in dynamic]
    texts = [(t, t.get_text()) for t in titles]
    for a, _ in saved:
        a.set_visible(False)
    for t, _ in texts:
        t.set_text("")
    fig.canvas.draw()
    background = np.asarray(fig.canvas.buffer_rgba()).copy()
    keep = {id(a) for a in dynamic} | {id(t) for t in titles}
    for ax in fig.axes:
        for a in ax.get_children():
            if id(a) not in keep and a is not ax.patch:
                a.set_visible(False)
        ax.set_axis_off()
    fig.patch.set_visible(False)
    if image:
        fig.figimage(background, xo=0, yo=0, origin="upper", zorder=-10)
    for a, v in saved:
        a.set_visible(v)
    for t, text in texts:
        t.set_text(text)
    return background


def _write_gif(frames, path: Path, fps: float) -> None:
    """Frames (RGB arrays) as a looping GIF: one palette for all (from a mosaic of a few frames),
    no dithering, so the static background is the same pixels in every frame."""
    from PIL import Image

    pick = frames[:: max(1, len(frames) // 4)]
    mosaic = Image.fromarray(np.concatenate(pick, axis=0))
    palette = mosaic.quantize(colors=255, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE)
    images = [Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    images[0].save(
        path,
        save_all=True,
        append_images=images[1:],
        duration=int(round(1000.0 / fps)),
        loop=0,
        optimize=False,
    )


def animate(
    plan,
    output_dir: str | os.PathLike,
    *,
    stem: str = "animation",
    frames: int = 72,
    slowdown: float = 4.0,
    dpi: int = 80,
    size=(8.0, 3.6),
    mp4: bool = True,
    progress: bool = False,
) -> AnimationResult:
    """Render the plan's motion as ``output_dir/stem.gif`` (and ``stem.mp4`` with ffmpeg).

    Parameters
    ----------
    plan : Plan
        A bounded plan (Case 2 or optimised); an unbounded one is drawn with its torque axis
        clipped as in :func:`decoupled_rrr.figures.plots.torque_figure`.
    frames : int
        Uniform frames (a singular instant adds one each).
    slowdown : float
        Playback is this many times slower than the motion (the paper's 1.5 s become 6 s).
    dpi, size :
        Frame resolution: ``size`` inches at ``dpi`` (default 640 x 288 px).
    mp4 : bool
        Also write an MP4 when ffmpeg is available.
    progress : bool
        tqdm bar over the frames.
    """
    import matplotlib
    from matplotlib.animation import FFMpegWriter
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from .drawing import draw_robot
    from .plots import plan_label
    from .style import COLORS, STYLE, torque_axis_limit

    tic = _time.perf_counter()
    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    design = plan.design
    times = frame_times(plan, frames)
    poses = plan.motion.evaluate(times, jerk=False).x
    xlim, ylim = _view_limits(design, poses)
    T = plan.spec.duration
    fps = len(times) / (slowdown * T)
    t_all = plan.trajectory.time
    tau = plan.dynamics.tau

    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=size, dpi=dpi, layout="constrained")
        canvas = FigureCanvasAgg(fig)
        gs = fig.add_gridspec(1, 2, width_ratios=[1.0, 1.35])
        ax_r = fig.add_subplot(gs[0, 0])
        ax_t = fig.add_subplot(gs[0, 1])
        done, markers = [], []
        for i in range(3):
            col = COLORS[f"tau{i + 1}"]
            lw = 1.6 if i == 2 else 1.0
            ax_t.plot(t_all, tau[:, i], color=col, lw=lw, alpha=0.25)
            (ln,) = ax_t.plot([], [], color=col, lw=lw, label=f"τ{i + 1}", gid=f"tau{i + 1}")
            (mk,) = ax_t.plot([], [], "o", color=col, ms=4)
            done.append(ln)
            markers.append(mk)
        for ts in plan.singular_times:
            ax_t.axvline(ts, color=COLORS["singular"], ls="--", lw=0.8)
        cursor = ax_t.axvline(0.0, color="k", lw=0.8)
        lims = [torque_axis_limit(plan, i) for i in range(3)]
        if any(v is not None for v in lims):
            lim = max(v for v in lims if v is not None)
            ax_t.set_ylim(-lim, lim)
        ax_t.set_xlim(0.0, T)
        ax_t.set_xlabel("t (s)")
        ax_t.set_ylabel("τ (N m)")
        # beside the panel: inside, the optimised plan's tau3 ran under it (issue 26)
        ax_t.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False, handlelength=1.2)
        ax_t.set_title(f"actuator torques, {plan_label(plan)}")
        sing_tol = 0.5 * T / max(frames - 1, 1)

        ax_r.set_xticks([])
        ax_r.set_yticks([])
        for side in ax_r.spines.values():
            side.set_visible(False)
        ax_r.grid(False)
        dense = plan.motion.evaluate(np.linspace(0.0, T, 241), jerk=False).x  # path of B3, faint
        ax_r.plot(
            dense[:, 0] + design.R * np.cos(dense[:, 2]),
            dense[:, 1] + design.R * np.sin(dense[:, 2]),
            color=COLORS["reference"],
            lw=0.8,
            ls=":",
            zorder=1,
        )
        robot_artists: list = []
        title_y: list[float | None] = [
            None
        ]  # automatic until the layout is fixed, then pinned (axes without axis move it)

        def draw(k: int):
            t = times[k]
            for a in robot_artists:  # remove last frame's robot, keep the axes as they are
                a.remove()
            before = set(ax_r.get_children())
            draw_robot(ax_r, design, poses[k], labels=False)
            robot_artists[:] = [a for a in ax_r.get_children() if a not in before]
            ax_r.set_xlim(*xlim)
            ax_r.set_ylim(*ylim)
            ax_r.set_aspect("equal")
            near = [ts for ts in plan.singular_times if abs(t - ts) < sing_tol]
            note = "  singular" if near else ""
            ax_r.set_title(
                f"t = {t:.3f} s   φ = {np.degrees(poses[k, 2]):.1f}°{note}",
                color=COLORS["tau3"] if near else "k",
                y=title_y[0],
            )
            n = int(np.searchsorted(t_all, t, side="right"))
            for i in range(3):
                done[i].set_data(t_all[:n], tau[:n, i])
                y = float(np.interp(t, t_all, tau[:, i]))
                markers[i].set_data([t], [y] if np.isfinite(y) else [np.nan])
            cursor.set_xdata([t, t])

        out_gif = output_dir / f"{stem}.gif"
        out_mp4 = output_dir / f"{stem}.mp4" if (mp4 and FFMpegWriter.isAvailable()) else None
        mp4_writer = None
        if out_mp4 is not None:
            mp4_writer = FFMpegWriter(
                fps=fps,
                codec="libx264",
                bitrate=-1,
                extra_args=["-pix_fmt", "yuv420p", "-preset", "veryfast", "-crf", "26"],
            )
        bar = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(times), desc="animation", unit="frame", leave=False)
        draw(0)
        fig.canvas.draw()  # lay the figure out once, then keep that layout for every frame
        fig.set_layout_engine("none")
        title_y[0] = y_title = float(ax_r.title.get_position()[1])
        ax_r.title.set_y(y_title)
        background = _freeze_background(
            fig,
            dynamic=done + markers + [cursor] + robot_artists,
            titles=[ax_r.title],
            image=mp4_writer is not None,
        )
        back = background[..., :3].astype(np.float32)
        images: list[np.ndarray] = []
        with contextlib.ExitStack() as stack:  # ffmpeg is closed even on error
            if mp4_writer is not None:
                stack.enter_context(mp4_writer.saving(fig, str(out_mp4), dpi))
            if bar is not None:
                stack.callback(bar.close)
            for k in range(len(times)):
                draw(k)
                if mp4_writer is not None:  # draws the whole frame, background image included
                    mp4_writer.grab_frame()
                    images.append(np.asarray(canvas.buffer_rgba())[..., :3].copy())
                else:  # the moving artists on a transparent canvas, laid over the background
                    fig.canvas.draw()
                    fg = np.asarray(canvas.buffer_rgba())
                    a = fg[..., 3:4].astype(np.float32) / 255.0
                    images.append((fg[..., :3] * a + back * (1.0 - a) + 0.5).astype(np.uint8))
                if bar is not None:
                    bar.update()
        _write_gif(images, out_gif, fps)
        width, height = (int(round(v * dpi)) for v in size)
    return AnimationResult(
        gif=out_gif,
        mp4=out_mp4,
        times=times,
        fps=fps,
        size=(width, height),
        seconds=_time.perf_counter() - tic,
    )
