"""The straight line of a flank's outline as a generator drew it: a picture's own truth.

The generators draw a heap's flank as a straight line with seeds along it. Placed at
random, the seeds make the drawn edge a little rough, and its best straight line turns
by chance from the line it was drawn along (0.1-0.15 deg rms on the bench scenes). A
reading of the picture can at best find the edge it shows, so the generators also give
that edge's line (``truth["left_outline_deg"]``, ``["right_outline_deg"]``): the reading's
own errors are measured against it, the heap's against the drawn line.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

__all__ = ["outline_tilt"]


def outline_tilt(coverage: np.ndarray, toe, apex, inside, grain: float,
                 window: tuple[float, float]) -> float:
    """How much steeper (deg) the drawn outline of one flank is than its line toe-apex.

    ``coverage`` is the heap's coverage of each pixel as drawn (cone and grains, before
    blur and noise); ``toe`` and ``apex`` are the ends of the flank's line and ``inside``
    a point on the heap's side of it, as image points (x, y); ``grain`` the seed size. The
    outline is found along normals to the line toe-apex, every half pixel from
    ``window[0]`` to ``window[1]`` of the way up, as the outermost point where the
    coverage reaches one half; a least-squares line through those points gives its tilt
    from the line toe-apex. Positive: the outline rises faster (outwards towards the apex).
    NaN where fewer than 10 such points are found (a flank a few pixels long).
    """
    toe, apex = np.asarray(toe, float), np.asarray(apex, float)
    u = apex - toe
    length = float(np.hypot(*u))
    u /= length
    n = np.array([u[1], -u[0]])
    if np.dot(n, np.asarray(inside, float) - toe) > 0:
        n = -n  # outwards, away from the heap
    s = np.arange(window[0] * length, window[1] * length, 0.5)
    reach = 2.0 * grain + 3.0
    d = np.arange(reach, -reach, -0.1)  # from outside inwards
    pts = toe + s[:, None, None] * u + d[None, :, None] * n
    cov = cv2.remap(coverage.astype(np.float32), pts[..., 0].astype(np.float32),
                    pts[..., 1].astype(np.float32), cv2.INTER_LINEAR,
                    borderMode=cv2.BORDER_CONSTANT, borderValue=0.0)
    hit = np.argmax(cov >= 0.5, axis=1)
    keep = (cov[np.arange(len(s)), hit] >= 0.5) & (hit > 0)
    if keep.sum() < 10:
        return math.nan
    i, rows = hit[keep], np.nonzero(keep)[0]
    c0, c1 = cov[rows, i - 1], cov[rows, i]
    edge = d[i - 1] + (d[i] - d[i - 1]) * (0.5 - c0) / (c1 - c0)
    slope = np.polyfit(s[keep], edge, 1)[0]
    return math.degrees(math.atan(slope))
