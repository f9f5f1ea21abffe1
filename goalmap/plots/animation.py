"""Animations of instructions being followed: the Reacher rendered by MuJoCo, MassPoint in its arena.

:func:`follow_frames` replays chosen controllers, one per instruction, from
the fixed start and returns the frames of all of them side by side, one
panel per instruction, in step. On the Reacher every frame is MuJoCo's own
render of the arm (top view), with the targets drawn in the scene as grey
discs, the waypoints as white ones, the instruction's waypoint and target
ringed in its colour, and the fingertip's path so far in that colour; the
15 steps of an episode are interpolated in joint space to ``substeps``
frames each, for a smooth picture (only the picture: the episode is the
simulator's). MassPoint is drawn with :func:`goalmap.envs.drawing.draw_arena`
and the path so far. :func:`save_animation` writes a GIF (or an animated
WebP, by the file's suffix) with Pillow, atomically.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from goalmap.envs.drawing import draw_arena, instruction_colors

__all__ = ["ANIMATION_SUFFIXES", "animation_bytes", "follow_frames", "path_frames", "save_animation", "stack_frames"]

ANIMATION_SUFFIXES = (".gif", ".webp")


def _replay(task, params) -> tuple[np.ndarray, np.ndarray]:
    """Joint angles ``(n, T + 1, 2)`` (Reacher; zeros on MassPoint) and observations ``(n, T + 1, 2)`` of each
    row of ``params`` rolled out in the Gymnasium environment, padded with the last state."""
    n, T = len(params), task.max_steps
    qpos, obs = np.zeros((n, T + 1, 2)), np.zeros((n, T + 1, 2))
    env = task.make_env()
    for i in range(n):
        w = task.policy.unpack(params[i: i + 1])
        o, _ = env.reset(seed=0)
        data = getattr(env.unwrapped, "data", None)
        t = 0
        obs[i, 0] = o
        if data is not None:
            qpos[i, 0] = data.qpos[:2]
        for t in range(T):
            o, _, term, trunc, _ = env.step(task.policy.forward(w, o[None], t)[0])
            obs[i, t + 1] = o
            if data is not None:
                qpos[i, t + 1] = data.qpos[:2]
            if term or trunc:
                break
        obs[i, t + 2:], qpos[i, t + 2:] = obs[i, t + 1], qpos[i, t + 1]
    env.close()
    return qpos, obs


def _reacher_panels(task, qpos, instructions, size, substeps, bar=None):
    """MuJoCo frames ``(frames, n, size, size, 3)`` of the replayed joint angles."""
    import mujoco

    from goalmap.envs.reacher import fingertip

    env = task.make_env().unwrapped
    env.reset(seed=0)
    model, data = env.model, env.data  # this environment's own copy: its colours change only this picture
    # A light floor under dark targets (MuJoCo's default lighting renders the pale floor mid grey, the
    # targets' grey on it)
    model.vis.headlight.ambient[:] = 0.65
    model.vis.headlight.diffuse[:] = 0.35
    model.vis.headlight.specular[:] = 0.0
    renderer = mujoco.Renderer(model, size, size)
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = (0.0, 0.0, 0.0)
    cam.distance, cam.elevation, cam.azimuth = 0.62, -90.0, 90.0
    palette = instruction_colors(task.n_instructions)
    r_touch = float(task.cfg.r_touch)
    eye = np.eye(3).flatten()

    def disc(scene, xy, radius, rgba, z):
        if scene.ngeom >= scene.maxgeom:
            return
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_CYLINDER,
                            np.array([radius, 0.0005, 0.0]), np.array([xy[0], xy[1], z]), eye,
                            np.asarray(rgba, dtype=np.float32))
        scene.ngeom += 1

    steps = qpos.shape[1]
    times = np.linspace(0.0, steps - 1, (steps - 1) * substeps + 1)
    lengths = env.lengths
    frames = np.zeros((len(times), len(instructions), size, size, 3), np.uint8)
    for j, k in enumerate(instructions):
        way, tgt = task.instruction_points([k])
        color = (*palette[k][:3], 1.0)
        q = np.stack([np.interp(times, np.arange(steps), qpos[j, :, d]) for d in range(2)], axis=1)
        tips = fingertip(q, lengths)
        for f, qf in enumerate(q):
            data.qpos[:2] = qf
            data.qvel[:] = 0.0
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera=cam)
            scene = renderer.scene
            for p in task.targets:
                disc(scene, p, r_touch, (0.12, 0.12, 0.12, 0.85), 0.001)
            for p in task.waypoints:
                disc(scene, p, 0.006, (1.0, 1.0, 1.0, 0.9), 0.001)
            for p in ([] if np.isnan(way).any() else [way[0]]) + [tgt[0]]:
                disc(scene, p, 1.9 * r_touch, color, 0.0005)
                disc(scene, p, 1.4 * r_touch, (1.0, 1.0, 1.0, 1.0), 0.0007)
            for p in tips[: f + 1: max(1, substeps // 2)]:
                disc(scene, p, 0.0035, color, 0.002)
            frames[f, j] = renderer.render()
        if bar is not None:
            bar.update(1)
    renderer.close()
    return frames


def _masspoint_panels(task, obs, instructions, size, substeps, bar=None):
    """Matplotlib frames ``(frames, n, size, size, 3)`` of the paths in the arena."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    palette = instruction_colors(task.n_instructions)
    steps = obs.shape[1]
    times = np.linspace(0.0, steps - 1, (steps - 1) * substeps + 1)
    frames = np.zeros((len(times), len(instructions), size, size, 3), np.uint8)
    dpi = 100
    for j, k in enumerate(instructions):
        fig = Figure(figsize=(size / dpi, size / dpi), dpi=dpi)
        FigureCanvasAgg(fig)
        ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
        draw_arena(ax, task, instruction=int(k), labels=False)
        ax.set_axis_off()
        path = np.stack([np.interp(times, np.arange(steps), obs[j, :, d]) for d in range(2)], axis=1)
        (line,) = ax.plot([], [], "-", color=palette[k], lw=2.0, zorder=7)
        (dot,) = ax.plot([], [], "o", color=palette[k], mec="black", ms=6, zorder=8)
        for f in range(len(times)):
            line.set_data(path[: f + 1, 0], path[: f + 1, 1])
            dot.set_data(path[f: f + 1, 0], path[f: f + 1, 1])
            fig.canvas.draw()
            frames[f, j] = np.asarray(fig.canvas.buffer_rgba())[..., :3]
        if bar is not None:
            bar.update(1)
    return frames


def follow_frames(task, params, instructions=None, *, size: int = 200, columns: int = 5,
                  substeps: int | None = None, hold: int = 8, progress: bool = False) -> np.ndarray:
    """Frames ``(n_frames, height, width, 3)`` uint8 of ``params`` (row ``k``: the controller chosen for
    instruction ``instructions[k]``, default every instruction in order) followed side by side.

    Panels of ``size`` pixels, ``columns`` per row; ``substeps`` frames per environment step (default: 4
    on the Reacher's 15 steps, 1 on MassPoint's 50); the last frame is held ``hold`` more times.
    ``progress`` shows a bar over the panels rendered.
    """
    from tqdm import tqdm  # text bars: tqdm.auto warns in notebooks without ipywidgets

    params = np.asarray(params, dtype=np.float64)
    instructions = np.arange(task.n_instructions) if instructions is None else np.asarray(instructions)
    if params.ndim != 2 or len(params) != len(instructions):
        raise ValueError(f"params must have one row per instruction ({len(instructions)}), got {params.shape}")
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 32:
        raise ValueError(f"size must be an int >= 32 (pixels), got {size!r}")
    qpos, obs = _replay(task, params)
    with tqdm(total=len(instructions), desc=f"video {task.name}", unit="panel", disable=not progress,
              leave=False) as bar:
        if task.arena == "reacher":
            panels = _reacher_panels(task, qpos, instructions, size, 4 if substeps is None else substeps, bar)
        else:
            panels = _masspoint_panels(task, obs, instructions, size, 1 if substeps is None else substeps, bar)
    return _tile(panels, columns, hold)


def path_frames(task, obs, instructions, *, size: int = 200, columns: int = 5, substeps: int | None = None,
                hold: int = 8) -> np.ndarray:
    """Frames, as :func:`follow_frames`, of given paths ``obs`` ``(n, T + 1, 2)`` (demonstrations, say) drawn in
    ``task``'s arena, row ``k`` for instruction ``instructions[k]``."""
    obs = np.asarray(obs, dtype=np.float64)
    instructions = np.asarray(instructions)
    if obs.ndim != 3 or obs.shape[2] != 2 or len(obs) != len(instructions):
        raise ValueError(f"obs must be (n, T + 1, 2) with one row per instruction ({len(instructions)}), "
                         f"got {obs.shape}")
    default = 4 if obs.shape[1] <= 20 else 1
    return _tile(_masspoint_panels(task, obs, instructions, size, default if substeps is None else substeps),
                 columns, hold)


def _tile(panels, columns, hold):
    frames, n, size = panels.shape[:3]
    cols = min(columns, n)
    rows = int(np.ceil(n / cols))
    gap = 4
    out = np.full((frames, rows * size + (rows - 1) * gap, cols * size + (cols - 1) * gap, 3), 255, np.uint8)
    for j in range(n):
        r, c = divmod(j, cols)
        out[:, r * (size + gap): r * (size + gap) + size, c * (size + gap): c * (size + gap) + size] = panels[:, j]
    return np.concatenate([out, np.repeat(out[-1:], hold, axis=0)]) if hold else out


def stack_frames(animations, *, gap: int = 6) -> np.ndarray:
    """Animations ``(frames, height, width, 3)`` one above the other, ``gap`` white rows apart: each held at
    its last frame until the longest ends, each padded with white to the widest."""
    animations = [np.asarray(a) for a in animations]
    if not animations or any(a.ndim != 4 for a in animations):
        raise ValueError("animations must be a non-empty list of (frames, height, width, channels) arrays")
    n, width = max(len(a) for a in animations), max(a.shape[2] for a in animations)
    held = [np.concatenate([a, np.repeat(a[-1:], n - len(a), axis=0)]) for a in animations]
    padded = [np.pad(a, ((0, 0), (0, gap), (0, width - a.shape[2]), (0, 0)), constant_values=255) for a in held]
    return np.concatenate(padded, axis=1)


def animation_bytes(frames, *, fps: int = 12, format: str = "gif", colors: int = 128) -> bytes:
    """``frames`` as an animated GIF or WebP (``format``), looping, ``colors`` colours per GIF frame."""
    from PIL import Image

    if format not in ("gif", "webp"):
        raise ValueError(f"format must be 'gif' or 'webp', got {format!r}")
    images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
    if format == "gif":
        sample = np.concatenate([np.asarray(frames[i], dtype=np.uint8) for i in (0, len(frames) // 2, -1)])
        palette = Image.fromarray(sample).quantize(colors=colors, method=Image.Quantize.MEDIANCUT)
        images = [im.quantize(palette=palette, dither=Image.Dither.NONE) for im in images]
    buf = io.BytesIO()
    images[0].save(buf, format=format.upper(), save_all=True, append_images=images[1:],
                   duration=int(round(1000 / fps)), loop=0, **({"optimize": True} if format == "gif" else
                                                                {"quality": 70}))
    return buf.getvalue()


def save_animation(frames, path, *, fps: int = 12) -> Path:
    """Write ``frames`` to ``path`` (``.gif`` or ``.webp``) atomically; returns the path."""
    from goalmap.core.io import write_bytes_atomic

    path = Path(path)
    if path.suffix.lower() not in ANIMATION_SUFFIXES:
        raise ValueError(f"path must end in one of {ANIMATION_SUFFIXES}, got {path.name!r}")
    write_bytes_atomic(path, animation_bytes(frames, fps=fps, format=path.suffix.lower().lstrip(".")))
    return path
