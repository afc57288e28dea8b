"""Penetration-aware projection of sampled grasps: a few gradient steps on q that push the hand
out of the object while staying near the sample (issue 14; the diffusion sampler's last step).

The energy per grasp is the force-closure optimiser's penetration term
(`diagrams.methods.force_closure.energies.penetration_energy`: the object's cloud points inside the
hand's primitives, plus the hand's capsule spheres inside the object) plus a proximity term
w_prox ||(q' - q) / scale||^2, so a grasp that does not penetrate is left where it is.

The object's signed distance comes from one of
- its SDF grid (`object_models.sdf_torch.TorchSdf`), where the object model is known;
- `CloudDistance`, a proxy from the cloud alone (points and outward normals, what a camera
  gives): the distance to the nearest cloud point, negative where the point lies behind that
  point's tangent plane (the sampler's projection);
- `WindingDistance`, the same distance signed, farther off, by the cloud's winding number (the
  pre-check stand-in's, `CloudPreCheck`: the tangent plane calls points beside a bowl's rim
  inside);
- `ViewAwareDistance`, where the cameras that gave the cloud are known (their depth images,
  `learned.points.free_space`): inside the object where the free-space model says the space
  they never saw is occupied (negative, its depth there), outside (the cloud distance, positive)
  wherever they saw free space or the shadow behind the object ends. The cloud proxy alone
  gets the unseen side wrong both ways: behind the visible surface every point is "inside",
  however far behind, and near the silhouette the back of the object is "outside". With it, the
  boxes' probe points (`HandGeometry.box_probe_points`) are queried too, since the unseen side
  has no cloud points to find inside them;
- `CompletedDistance`, where the cameras are known: the learned view completion's signed distance
  (`learned.completion.model.ViewCompletion`), which also places the object's unseen back. The
  pre-check's stand-in reads it beside `ViewAwareDistance` (`CloudPreCheck`).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch

from diagrams.methods.force_closure.energies import penetration_energy
from diagrams.methods.force_closure.hand_geometry import HandGeometry
from diagrams.protocol.precheck import passes_penetration
from diagrams.station.config import ProtocolConfig
from hand_models import HandKinematics, HandSpec, grasp_to_transform, matrix_to_rotation_6d, rotation_6d_to_matrix
from learned.completion.model import ViewCompletion, camera_directions, shipped_completion
from learned.points.free_space import VIEW_CENTRE_OFFSET, DepthView, FreeSpace, seen_centre


class CloudDistance:
    """A signed distance proxy from a cloud: phi(p) = sign((p - c) . n_c) ||p - c||, c the
    nearest cloud point and n_c its outward normal. ``query`` has `TorchSdf.query`'s signature."""

    def __init__(self, points_O: torch.Tensor, normals_O: torch.Tensor):
        self.points_O = points_O
        self.normals_O = torch.nn.functional.normalize(normals_O, dim=-1)

    def query(self, p_OQ: torch.Tensor) -> torch.Tensor:
        """phi (B, N) at points p_OQ (B, N, 3)."""
        with torch.no_grad():
            distances = torch.cdist(p_OQ.reshape(-1, 3), self.points_O)
        return self._signed(p_OQ, distances)

    def _signed(self, p_OQ: torch.Tensor, distances: torch.Tensor) -> torch.Tensor:
        """phi (B, N) at points p_OQ (B, N, 3), given their distances (B N, cloud) to the cloud."""
        nearest = distances.argmin(dim=-1).reshape(p_OQ.shape[:-1])
        offset = p_OQ - self.points_O[nearest]
        side = torch.sign((offset * self.normals_O[nearest]).sum(-1)).detach()
        return torch.where(side < 0, -1.0, 1.0) * offset.norm(dim=-1)


WINDING_NEAR = 0.01
"""m: nearer the cloud than this, `WindingDistance` keeps the nearest point's sign."""


class WindingDistance(CloudDistance):
    """The `CloudDistance` signed, farther than `WINDING_NEAR` from the cloud, by the oriented
    cloud's winding number (Barill et al. 2018, "Fast winding numbers for soups and clouds"):
    w(p) = sum_i a_i (c_i - p) . n_i / (4 pi |c_i - p|^3), about 1 inside the closed surface the
    cloud samples and 0 outside, with a_i = pi d_i^2 / 8 each point's share of the surface (d_i
    the distance to its 8th-nearest neighbour); inside where w > 1/2. The nearest point's
    tangent plane is right near the surface and wrong farther off wherever the surface bends
    away: beside a bowl's rim a point well outside lies behind the rim's tangent plane. The
    winding number sums the whole surface, so it needs a cloud all round the object; nearer
    than the point spacing it is noisy, which is where the tangent plane is right."""

    NEIGHBOURS = 8

    def __init__(self, points_O: torch.Tensor, normals_O: torch.Tensor):
        super().__init__(points_O, normals_O)
        spacing = torch.cdist(points_O, points_O).topk(self.NEIGHBOURS + 1, largest=False).values[:, -1]
        self.area = np.pi * spacing**2 / self.NEIGHBOURS

    def query(self, p_OQ: torch.Tensor) -> torch.Tensor:
        """phi (B, N) at points p_OQ (B, N, 3)."""
        with torch.no_grad():
            points = p_OQ.reshape(-1, 3)
            distances = torch.cdist(points, self.points_O)
            facing = (self.points_O * self.normals_O).sum(-1)[None] - points @ self.normals_O.T  # (c_i - p) . n_i
            winding = (facing * self.area / (4 * np.pi * distances.clamp(min=1e-4) ** 3)).sum(-1)
        phi = self._signed(p_OQ, distances)
        inside = winding.reshape(phi.shape) > 0.5
        far = phi.detach().abs() > WINDING_NEAR
        return torch.where(far, torch.where(inside, -1.0, 1.0) * phi.abs(), phi)


class ViewAwareDistance:
    """A signed distance proxy from a cloud and its cameras' free space: -depth where a point
    is in the occupied shadow (`FreeSpace.occupied_depth`), |phi| of the `CloudDistance`
    elsewhere. ``query`` has `TorchSdf.query`'s signature."""

    def __init__(self, cloud: CloudDistance, free_space: FreeSpace):
        self.cloud, self.free_space = cloud, free_space

    def query(self, p_OQ: torch.Tensor) -> torch.Tensor:
        """phi (B, N) at points p_OQ (B, N, 3)."""
        occupied = self.free_space.occupied_depth(p_OQ)
        return torch.where(occupied > 0, -occupied, self.cloud.query(p_OQ).abs())


class CompletedDistance:
    """The signed distance a `ViewCompletion` predicts from a cloud (points, normals (N, 3) in a
    frame F) and its cameras' ``views`` (in F), each query taken in the cloud frame K the model
    reads (F shifted to `seen_centre`, as `diagrams.runs.cloud_grasps.cloud_frame` puts it). The
    cloud is encoded once. ``query`` has `TorchSdf.query`'s signature."""

    def __init__(self, model: ViewCompletion, points_F: torch.Tensor, normals_F: torch.Tensor,
                 views: tuple[DepthView, ...]):
        if not views:
            raise ValueError("completed distance: needs the cameras' views")
        self.model = model
        param = next(model.parameters())
        p_FK = seen_centre(points_F.detach().cpu().numpy(), views, VIEW_CENTRE_OFFSET)
        self.p_FK = torch.as_tensor(p_FK, dtype=param.dtype, device=param.device)
        cameras = camera_directions(np.array([np.asarray(v.X_FC, float)[:3, 3] for v in views]) - p_FK)
        with torch.no_grad():
            self.encoding = model.encode(points_F.to(param)[None] - self.p_FK,
                                         torch.nn.functional.normalize(normals_F.to(param), dim=-1)[None],
                                         torch.as_tensor(cameras, dtype=param.dtype, device=param.device)[None])

    def query(self, p_FQ: torch.Tensor) -> torch.Tensor:
        """phi (B, N) at points p_FQ (B, N, 3)."""
        with torch.no_grad():
            phi = self.model.decode(self.encoding, p_FQ.reshape(1, -1, 3).to(self.p_FK) - self.p_FK)
        return phi.reshape(p_FQ.shape[:-1]).to(p_FQ)

    def value_and_normal(self, p_FQ: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(phi (N,), the unit gradient of phi (N, 3), the outward normal) at points p_FQ (N, 3)."""
        p_KQ = p_FQ.detach().to(self.p_FK).sub(self.p_FK).requires_grad_(True)
        with torch.enable_grad():
            phi = self.model.decode(self.encoding, p_KQ[None])[0]
            (gradient,) = torch.autograd.grad(phi.sum(), p_KQ)
        return phi.detach().to(p_FQ), torch.nn.functional.normalize(gradient, dim=-1).to(p_FQ)


@dataclasses.dataclass(frozen=True)
class ProjectionConfig:
    """``steps`` of Adam at ``lr`` on the unit-scale q (position / ``position_scale``, the 6-D
    rotation / ``rotation_scale``, joints / ``joint_scale``); ``w_prox`` weighs the proximity to the sample;
    ``object_points`` of the cloud enter the penetration term. ``steps`` 0: no projection."""

    steps: int = 30
    lr: float = 0.1  # chosen on the selection holdout: 75.9% of candidates pass at 0.1, 71.5% at 0.05
    w_prox: float = 1e-3
    position_scale: float = 0.01  # m
    rotation_scale: float = 0.1
    joint_scale: float = 0.1  # rad
    object_points: int = 1024


class GraspProjection:
    """Projects grasps on one object, given as its cloud and a signed distance (`CloudDistance`,
    `ViewAwareDistance` or a `TorchSdf`); with ``probe_boxes`` the signed distance is also
    queried at the boxes' probe points; tensors on the cloud's device and dtype."""

    def __init__(self, hand: HandSpec, points_O: torch.Tensor, distance, config: ProjectionConfig | None = None,
                 probe_boxes: bool = False):
        self.config = c = config if config is not None else ProjectionConfig()
        dtype, device = points_O.dtype, points_O.device
        self.kinematics = HandKinematics(hand, dtype=dtype, device=device)
        self.geometry = HandGeometry(hand, dtype=dtype, device=device)
        stride = max(1, len(points_O) // c.object_points)
        self.points_O = points_O[::stride][: c.object_points]
        self.distance = distance
        self.probe_boxes = probe_boxes
        self.lower = torch.tensor(hand.lower, dtype=dtype, device=device)
        self.upper = torch.tensor(hand.upper, dtype=dtype, device=device)
        self.scale = torch.tensor([c.position_scale] * 3 + [c.rotation_scale] * 6 + [c.joint_scale] * len(hand.lower),
                                  dtype=dtype, device=device)

    def penetration(self, q: torch.Tensor) -> torch.Tensor:
        """The penetration energy (B,) of grasps q (B, 29), in m."""
        X_OL, points = self._link_poses_and_points(q)
        energy = penetration_energy(self.geometry.penetration(X_OL, points),
                                    self.distance.query(self.geometry.sphere_centres(X_OL)),
                                    self.geometry.sphere_radius.to(q))
        return energy + self._box_depths(X_OL).sum(-1) if self.probe_boxes else energy

    @torch.no_grad()
    def deepest(self, q: torch.Tensor) -> torch.Tensor:
        """The deepest penetration (B,) of each grasp q (B, 29) by the same two measures, in m: a
        cloud-based stand-in for the pre-check's penetration where no object model is known."""
        X_OL, points = self._link_poses_and_points(q)
        return self._deepest(X_OL, points, self._sphere_gaps(X_OL))

    @torch.no_grad()
    def spheres_near(self, q: torch.Tensor, gap: float) -> torch.Tensor:
        """How many of the hand's capsule spheres (B,) come within ``gap`` (m) of the surface, or
        into it, at grasps q (B, 29), by the signed distance: how much of the hand wraps the object."""
        X_OL, _ = self._link_poses_and_points(q)
        return (self._sphere_gaps(X_OL) < gap).sum(-1)

    @torch.no_grad()
    def deepest_and_near(self, q: torch.Tensor, gap: float) -> tuple[torch.Tensor, torch.Tensor]:
        """`deepest` and `spheres_near` of grasps q (B, 29), the hand posed and the distances queried once."""
        X_OL, points = self._link_poses_and_points(q)
        gaps = self._sphere_gaps(X_OL)
        return self._deepest(X_OL, points, gaps), (gaps < gap).sum(-1)

    @torch.no_grad()
    def deepest_by_distance(self, q: torch.Tensor) -> torch.Tensor:
        """The part of `deepest` (B,) that reads the signed distance alone: how deep the capsule
        spheres (and, with ``probe_boxes``, the boxes' probe points) reach into the object, in m."""
        X_OL, _ = self._link_poses_and_points(q)
        return self._distance_depth(X_OL, self._sphere_gaps(X_OL))

    def _deepest(self, X_OL: torch.Tensor, points: torch.Tensor, sphere_gaps: torch.Tensor) -> torch.Tensor:
        return torch.maximum(self.geometry.penetration(X_OL, points, deepest=True),
                             self._distance_depth(X_OL, sphere_gaps))

    def _distance_depth(self, X_OL: torch.Tensor, sphere_gaps: torch.Tensor) -> torch.Tensor:
        deepest = (-sphere_gaps).amax(-1).clamp(min=0.0)
        return torch.maximum(deepest, self._box_depths(X_OL).amax(-1)) if self.probe_boxes else deepest

    def _sphere_gaps(self, X_OL: torch.Tensor) -> torch.Tensor:
        """The gap (B, S) between each capsule sphere and the surface by the signed distance (< 0: inside)."""
        return self.distance.query(self.geometry.sphere_centres(X_OL)) - self.geometry.sphere_radius.to(X_OL)

    def _box_depths(self, X_OL: torch.Tensor) -> torch.Tensor:
        """The depth (B, 27 per box) of the box probe points inside the object, by the signed distance."""
        return (-self.distance.query(self.geometry.box_probe_points(X_OL))).clamp(min=0.0)

    def _link_poses_and_points(self, q: torch.Tensor):
        X_OH, theta = grasp_to_transform(q)
        return self.kinematics.link_poses(X_OH, theta), self.points_O.expand(len(q), -1, -1)

    def __call__(self, q: torch.Tensor) -> torch.Tensor:
        """The projected grasps (B, 29): rotation re-orthonormalised, joints within their limits."""
        c = self.config
        if c.steps == 0:
            return q
        z0 = (q / self.scale).detach()
        z = z0.clone().requires_grad_(True)
        optimizer = torch.optim.Adam([z], lr=c.lr)
        with torch.enable_grad():
            for _ in range(c.steps):
                energy = self.penetration(z * self.scale) + c.w_prox * ((z - z0) ** 2).sum(-1)
                optimizer.zero_grad(set_to_none=True)
                energy.sum().backward()
                optimizer.step()
        q = (z * self.scale).detach()
        rotation = matrix_to_rotation_6d(rotation_6d_to_matrix(q[:, 3:9]))
        return torch.cat([q[:, :3], rotation, torch.maximum(torch.minimum(q[:, 9:], self.upper), self.lower)], -1)


def cloud_projection(hand: HandSpec, points_O, normals_O, config: ProjectionConfig | None = None,
                     dtype: torch.dtype = torch.float32, device=None,
                     views: tuple[DepthView, ...] = (), winding: bool = False) -> GraspProjection:
    """A `GraspProjection` that knows only the cloud (`CloudDistance`; with ``winding``,
    `WindingDistance`) or, given the ``views`` (in O) of the cameras that gave it, the cloud and
    their free space (`ViewAwareDistance`, which reads the cloud's distance only, not its sign)."""
    points = torch.as_tensor(np.asarray(points_O), dtype=dtype, device=device)
    normals = torch.as_tensor(np.asarray(normals_O), dtype=dtype, device=device)
    if views:
        distance = ViewAwareDistance(CloudDistance(points, normals), FreeSpace(tuple(views), dtype, device))
    else:
        distance = (WindingDistance if winding else CloudDistance)(points, normals)
    return GraspProjection(hand, points, distance, config, probe_boxes=bool(views))


STAND_IN_MARGIN = 0.003
"""m: the cloud's stand-in passes a grasp by the protocol's penetration bound less this margin,
since its depth is measured against a sampled cloud, not the object. Chosen on the selection
holdout (palm-diffusion's 64 candidates on 39 objects, from the whole cloud): at the protocol's
5 mm, 6 of the 1,607 grasps that pass the stand-in fail the model's pre-check (1 of the proxy's
best 8 per object); at 2 mm none do, and 1.5% fewer grasps pass."""


COMPLETION_ALLOWANCE = 0.004
"""m: where the cameras are known, the stand-in's depth is also the learned completion's
(`CompletedDistance`) less this allowance, so a grasp passes only if the completion puts the hand
no deeper than the stand-in's bound plus this into the object. The completion's depth is smooth
and errs both ways near the surface. Chosen on the selection holdout (docs/results.md, "From a
cloud alone")."""


CONTACT_GAP = 0.01
"""m: a capsule sphere this near the cloud's surface counts toward a grasp's contact coverage
(`CloudPreCheck.coverage`)."""


class CloudPreCheck:
    """Phase 1's stand-in where only a cloud is known: the deepest overlap of the hand with the
    cloud's surface at q (`GraspProjection.deepest`), against the protocol's bound less
    `STAND_IN_MARGIN`; `of_cloud` signs the cloud's distance by its winding number
    (`WindingDistance`), or with the cameras' views reads their free space and the learned
    completion (``completion``, a `GraspProjection` on a `CompletedDistance`: the depth is the
    larger of the two, the completion's less ``completion_allowance``,
    `COMPLETION_ALLOWANCE` as shipped; None: without the completion, the stand-in before it). It has
    `diagrams.protocol.precheck.PreCheck`'s ``depths``, ``passes`` and ``protocol`` (here the
    protocol with the stand-in's bound), so a ranker reads either."""

    def __init__(self, projection: GraspProjection, protocol: ProtocolConfig,
                 completion: GraspProjection | None = None, completion_allowance: float | None = COMPLETION_ALLOWANCE):
        self.projection, self.completion, self.completion_allowance = projection, completion, completion_allowance
        self.protocol = dataclasses.replace(
            protocol, max_penetration=max(0.0, protocol.max_penetration - STAND_IN_MARGIN))

    @classmethod
    def of_cloud(cls, hand: HandSpec, points_O, normals_O, protocol: ProtocolConfig,
                 views: tuple[DepthView, ...] = (), completion_allowance: float | None = COMPLETION_ALLOWANCE
                 ) -> CloudPreCheck:
        projection = cloud_projection(hand, points_O, normals_O, views=views, winding=True)
        completion = None
        if views and completion_allowance is not None:
            points, normals = (torch.as_tensor(np.asarray(a), dtype=torch.float32) for a in (points_O, normals_O))
            completion = GraspProjection(hand, points, CompletedDistance(shipped_completion(), points, normals, views),
                                         probe_boxes=True)
        return cls(projection, protocol, completion, completion_allowance)

    def depths(self, q: np.ndarray) -> np.ndarray:
        """The stand-in penetration (m) at each grasp q (B, 29)."""
        grasps = self._grasps(q)
        return self._completed(self.projection.deepest(grasps), grasps).double().cpu().numpy()

    def passes(self, q: np.ndarray) -> np.ndarray:
        """Whether each grasp q (B, 29) is within the protocol's penetration bound."""
        return passes_penetration(self.depths(q), self.protocol)

    def coverage(self, q: np.ndarray) -> np.ndarray:
        """How many of the hand's capsule spheres come within `CONTACT_GAP` of the cloud's
        surface at each grasp q (B, 29) (`GraspProjection.spheres_near`)."""
        return self.projection.spheres_near(self._grasps(q), CONTACT_GAP).cpu().numpy()

    def depths_and_coverage(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`depths` and `coverage` at grasps q (B, 29), in one pass."""
        grasps = self._grasps(q)
        depths, near = self.projection.deepest_and_near(grasps, CONTACT_GAP)
        return self._completed(depths, grasps).double().cpu().numpy(), near.cpu().numpy()

    def _completed(self, depths: torch.Tensor, grasps: torch.Tensor) -> torch.Tensor:
        if self.completion is None:
            return depths
        # the cloud points inside the hand's boxes are in ``depths`` already; the completion adds its distance
        return torch.maximum(depths, self.completion.deepest_by_distance(grasps) - self.completion_allowance)

    def _grasps(self, q: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(np.atleast_2d(np.asarray(q, dtype=float))).to(self.projection.points_O)
