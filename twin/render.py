"""Offscreen pictures of the pig in the pipe (pybullet's TinyRenderer, no display needed).

The camera sits on the pipe axis behind the pig, looking forward along the tangent, so the picture
shows the pig's rear cup, its odometer arm and the bore curving away into the bend.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np


def render_pig_at(pipe, pig, twin_cfg, drive, s_m: float, *, width=480, height=360, back_m=0.75, seed=0):
    """RGB image (height, width, 3) uint8 of the pig placed at arclength ``s_m`` of ``pipe``."""
    from .world import Twin

    tw = Twin(pipe.cl, pipe.sections, pig, replace(twin_cfg, start_s_m=float(s_m)), drive, seed,
              pipe.bore_inscribed_m)
    try:
        p, c = tw.p, tw.c
        for body, _ in tw._loaded.values():
            p.changeVisualShape(body, -1, rgbaColor=[0.55, 0.6, 0.68, 1], physicsClientId=c)
        # the pig keeps its URDF colours (twin.pig.VISUAL_COLOURS: body, cups, arm, wheel, pendulums)
        sc = max(0.0, s_m - back_m)
        eye = pipe.cl.position(sc)[0] + 0.06 * pipe.cl.frame(sc)[0][:, 2]
        target = eye + pipe.cl.tangent(sc)[0]
        up = pipe.cl.frame(sc)[0][:, 2]
        view = p.computeViewMatrix(eye.tolist(), target.tolist(), up.tolist(), physicsClientId=c)
        proj = p.computeProjectionMatrixFOV(fov=85, aspect=width / height, nearVal=0.02, farVal=30.0,
                                            physicsClientId=c)
        img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                               lightDirection=(-np.asarray(pipe.cl.tangent(sc)[0]) + [0, 0, 1]).tolist(),
                               shadow=0, physicsClientId=c)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))
        return rgba[:, :, :3].copy()
    finally:
        tw.close()


def render_pig_cutaway(pipe, pig, twin_cfg, drive, s_m: float, *, width=640, height=480, seed=0):
    """Two views of the pig placed at arclength ``s_m``, from outside the pipe (the pipe's triangles face
    inwards and the renderer culls back faces, so the near wall is cut away): from the side (body, cups,
    the wheel on its arm on top, the pendulums below) and from above, 4 m up (the bend around the pig).
    Returns an RGB image (height, 2 * width, 3) uint8."""
    from .world import Twin

    tw = Twin(pipe.cl, pipe.sections, pig, replace(twin_cfg, start_s_m=float(s_m)), drive, seed,
              pipe.bore_inscribed_m)
    try:
        p, c = tw.p, tw.c
        for body, _ in tw._loaded.values():
            p.changeVisualShape(body, -1, rgbaColor=[0.62, 0.67, 0.74, 1], physicsClientId=c)
        pos = pipe.cl.position(s_m)[0]
        t = pipe.cl.tangent(s_m)[0]
        fr = pipe.cl.frame(s_m)[0]
        up = np.array([0.0, 0.0, 1.0])
        side = np.cross(up, t)
        side = side / max(np.linalg.norm(side), 1e-9)
        views = [(pos + 0.9 * side + 0.25 * up - 0.15 * t, up, 45),       # from the left, slightly above
                 (pos + 4.0 * up + 1e-3 * t, t, 50)]                       # from above, pig heading up the image
        imgs = []
        for eye, vup, fov in views:
            view = p.computeViewMatrix(eye.tolist(), pos.tolist(), vup.tolist(), physicsClientId=c)
            proj = p.computeProjectionMatrixFOV(fov=fov, aspect=width / height, nearVal=0.02, farVal=30.0,
                                                physicsClientId=c)
            img = p.getCameraImage(width, height, view, proj, renderer=p.ER_TINY_RENDERER,
                                   lightDirection=(0.3 * side + up).tolist(), shadow=0, physicsClientId=c)
            imgs.append(np.reshape(np.asarray(img[2], dtype=np.uint8), (height, width, 4))[:, :, :3])
        del fr
        return np.concatenate(imgs, axis=1)
    finally:
        tw.close()


def bend_s_for_render(cl, bend_index: int | None = None) -> float:
    """An arclength just inside a bend (the widest one unless ``bend_index``), mid-pipe if there is none."""
    b = cl.bends
    if len(b["bend_id"]) == 0:
        return 0.5 * cl.length_m
    i = int(np.argmax(b["radius_m"])) if bend_index is None else min(bend_index, len(b["bend_id"]) - 1)
    return float(b["s_start_m"][i]) + min(2.0, 0.3 * (b["s_end_m"][i] - b["s_start_m"][i]))


def render_pig_at_bend(sc, *, bend_index: int | None = None, cutaway: bool = True, **kw):
    """Picture of scenario ``sc``'s pig just inside the entry of a bend of its pipeline (``cutaway``: the
    two outside views of ``render_pig_cutaway``; else the camera inside the pipe behind the pig)."""
    from .run import open_pipeline

    pipe = open_pipeline(sc.pipeline)
    s = bend_s_for_render(pipe.cl, bend_index)
    if cutaway:
        return render_pig_cutaway(pipe, sc.pig, sc.twin, sc.drive, s, **kw)
    return render_pig_at(pipe, sc.pig, sc.twin, sc.drive, s, **kw)
