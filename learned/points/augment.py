"""Augmentations: random rigid rotations and scalings about O, and partial clouds seen from a random viewpoint."""

import numpy as np


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """A uniformly distributed rotation matrix R (3, 3) (from a random unit quaternion)."""
    q = rng.normal(size=4)
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def random_direction(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def visible_points(points: np.ndarray, normals: np.ndarray, view: np.ndarray, pixel: float = 0.006,
                   depth_tolerance: float = 0.012) -> np.ndarray:
    """Indices of the points seen by an orthographic camera looking along -view (from far along +view):
    facing it (n . view > 0) and within `depth_tolerance` of the nearest point in their `pixel`-sized
    image cell (a z-buffer; where the occluder is sampled sparser than a pixel, some hidden points leak through)."""
    view = np.asarray(view, float) / np.linalg.norm(view)
    facing = normals @ view > 0.0
    helper = np.array([1.0, 0, 0]) if abs(view[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(view, helper)
    u /= np.linalg.norm(u)
    w = np.cross(view, u)
    cell = np.floor(np.stack([points @ u, points @ w], 1) / pixel).astype(np.int64)
    height = points @ view  # larger = nearer the camera
    _, key = np.unique(cell, axis=0, return_inverse=True)
    key = key.reshape(-1)
    nearest = np.full(key.max() + 1, -np.inf)
    np.maximum.at(nearest, key, height)
    seen = facing & (height >= nearest[key] - depth_tolerance)
    return np.nonzero(seen)[0]


def resample(index: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """`n` entries of `index`: a random subset if there are more, all plus random repeats if fewer."""
    if len(index) == 0:
        raise ValueError("resample: no points to resample from")
    if len(index) >= n:
        return rng.choice(index, size=n, replace=False)
    return np.concatenate([index, rng.choice(index, size=n - len(index), replace=True)])


def partial_view(points: np.ndarray, normals: np.ndarray, rng: np.random.Generator, n: int | None = None,
                 min_visible: int = 64) -> np.ndarray:
    """Indices (n,) of a partial cloud seen from a random direction, resampled to n (default: all N).
    Falls back to the full cloud if fewer than `min_visible` points are seen."""
    n = len(points) if n is None else n
    seen = visible_points(points, normals, random_direction(rng))
    if len(seen) < min_visible:
        seen = np.arange(len(points))
    return resample(seen, n, rng)


def augment(points: np.ndarray, normals: np.ndarray, rng: np.random.Generator, partial_probability: float = 0.5,
            rotate: bool = True, jitter: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(points', normals', index): a random rotation about O, and with `partial_probability` a
    partial view; `index` (N,) says which original point each output point is (for targets)."""
    R = random_rotation(rng) if rotate else np.eye(3)
    p, nrm = points @ R.T, normals @ R.T
    if rng.random() < partial_probability:
        index = partial_view(p, nrm, rng)
    else:
        index = np.arange(len(p))
    p = p[index]
    if jitter > 0.0:
        p = p + rng.normal(scale=jitter, size=p.shape)
    return p, nrm[index], index
