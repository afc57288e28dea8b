"""A whole cloud from a camera's views: the seen points and the learned completion's surface on
the side the cameras never saw (issue 29), so a method trained on whole clouds plans from one.

`completed_cloud` evaluates the completion's signed distance (`CompletedDistance`) on a grid of
``COMPLETION_CELLS``^3 round the seen cloud, takes the grid points within a cell of its zero
level, moves each onto it by Newton steps along the distance's gradient and keeps those the
completion puts on its surface, farther than ``BACK_GAP`` from every seen point (the seen side
is the camera's, not the model's). Their normals are the gradient's direction. The union with the
seen cloud is farthest-point sampled to the seen cloud's size, so its spacing is even all round,
as a whole surface cloud's is. It reads only the cloud and its cameras' views.
"""

from __future__ import annotations

import numpy as np
import torch

from diagrams.methods.grasp_projection import CompletedDistance
from learned.completion.model import shipped_completion
from learned.points.cloud_checks import farthest_point_index
from learned.points.free_space import DepthView

COMPLETION_CELLS = 32
"""Grid cells per side of the cube round the seen cloud where the completion's surface is sought."""
BACK_GAP = 0.006
"""m: a completed surface point nearer a seen point than this is the seen side, left to the camera."""
NEWTON_STEPS = 5
"""Newton steps from the grid onto the completion's zero level."""
ON_SURFACE = 0.0002
"""m: a point the Newton steps leave farther than this from the completion's zero level is dropped.
With `NEWTON_STEPS`, chosen on the selection holdout: palm-diffusion from one view held 84.6% at 5
steps and 0.2 mm, 82.4% at 2 steps and 2 mm, whose rougher back Where2Grasp scores lower
(docs/results.md, "Planning on the completed cloud")."""


def completed_cloud(points_F, normals_F, views: tuple[DepthView, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(points, normals) (N, 3) in F: the cloud (points, normals (N, 3) in F) seen by ``views``
    (in F) completed by the shipped view completion, N its size. A ValueError without views."""
    points_F, normals_F = np.asarray(points_F, float), np.asarray(normals_F, float)
    distance = CompletedDistance(shipped_completion(), torch.as_tensor(points_F, dtype=torch.float32),
                                 torch.as_tensor(normals_F, dtype=torch.float32), views)
    back_points, back_normals = _completed_surface(distance, points_F)
    union = np.concatenate([points_F, back_points])
    keep = farthest_point_index(union, len(points_F))
    return union[keep], np.concatenate([normals_F, back_normals])[keep]


def _completed_surface(distance: CompletedDistance, points_F: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The completion's surface points and normals (M, 3) in F away from the seen ``points_F``."""
    p_FK = distance.p_FK
    half = 0.75 * float(np.ptp(points_F, axis=0).max()) + 0.02  # the back may reach past the seen extent
    cell = 2 * half / COMPLETION_CELLS
    axis = (np.arange(COMPLETION_CELLS) + 0.5) * cell - half
    grid = torch.as_tensor(np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)).to(p_FK) + p_FK
    phi = torch.cat([distance.query(chunk[None])[0] for chunk in grid.split(8192)])
    p_FQ = grid[phi.abs() < cell]
    for _ in range(NEWTON_STEPS):
        phi, normal = distance.value_and_normal(p_FQ)
        p_FQ = p_FQ - phi[:, None] * normal
    phi, normal = distance.value_and_normal(p_FQ)
    on_surface = phi.abs() < ON_SURFACE
    p_FQ, normal = (a[on_surface].double().cpu().numpy() for a in (p_FQ, normal))
    if len(p_FQ):
        back = torch.cdist(torch.as_tensor(p_FQ), torch.as_tensor(points_F)).amin(-1).numpy() > BACK_GAP
        p_FQ, normal = p_FQ[back], normal[back]
    return p_FQ, normal
