"""Batched point-cloud operations in plain torch (any device): FPS, KNN, ball query, grouping, 3-NN
interpolation, and the repetition of a cloud too small for an encoder."""

import torch


def farthest_point_sample(p: torch.Tensor, num: int, generator: torch.Generator | None = None,
                          start: torch.Tensor | None = None) -> torch.Tensor:
    """Indices (B, num) of `num` farthest-point samples of points p (B, N, 3).

    The first sample is `start` (B,) when given, else a random point when `generator` is given, else point 0.
    """
    B, N, _ = p.shape
    if num > N:
        raise ValueError(f"farthest_point_sample: num = {num} exceeds the {N} points")
    index = torch.empty(B, num, dtype=torch.long, device=p.device)
    if start is not None:
        current = start.to(p.device, torch.long)
    elif generator is None:
        current = torch.zeros(B, dtype=torch.long, device=p.device)
    else:
        current = torch.randint(0, N, (B,), generator=generator, device=generator.device).to(p.device)
    distance = torch.full((B, N), float("inf"), dtype=p.dtype, device=p.device)
    rows = torch.arange(B, device=p.device)
    for k in range(num):
        index[:, k] = current
        d = ((p - p[rows, current][:, None, :]) ** 2).sum(-1)
        distance = torch.minimum(distance, d)
        current = distance.argmax(-1)
    return index


def repeated_index(count: int, num: int, device=None) -> torch.Tensor:
    """Indices (num,) of a cloud of ``count`` < ``num`` points, each point repeated in turn up to
    ``num``: how the models see a cloud smaller than their encoder takes (a small object far
    from the camera)."""
    return torch.arange(num, device=device) % count


def gather_points(p: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """p (B, N, C) gathered at index (B, ...) -> (B, ..., C)."""
    B = p.shape[0]
    flat = index.reshape(B, -1)
    out = torch.gather(p, 1, flat[..., None].expand(-1, -1, p.shape[-1]))
    return out.reshape(*index.shape, p.shape[-1])


def knn(query: torch.Tensor, p: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """The k nearest points of p (B, N, 3) to each query (B, M, 3): (squared distances, indices),
    each (B, M, k), nearest first."""
    if k > p.shape[1]:
        raise ValueError(f"knn: k = {k} exceeds the {p.shape[1]} points")
    d2 = torch.cdist(query, p).square()
    d2, index = d2.topk(k, dim=-1, largest=False, sorted=True)
    return d2, index


def ball_query(query: torch.Tensor, p: torch.Tensor, radius: float, k: int) -> torch.Tensor:
    """Indices (B, M, k) of the k nearest points of p (B, N, 3) within `radius` of each query (B, M, 3), nearest first.

    A ball holding fewer than k points is padded with the first (nearest) neighbour found; an empty
    ball gives k copies of the nearest point. Unlike the CUDA PointNet++ op, which keeps the first k
    in index order, the nearest k are kept, so the neighbourhoods do not depend on the point order.
    """
    d2, index = knn(query, p, k)
    return torch.where(d2 <= radius * radius, index, index[..., :1])


def group(p: torch.Tensor, num_groups: int, group_size: int,
          generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """FPS centres (B, G, 3) and their KNN neighbourhoods relative to the centre (B, G, k, 3) (no ball radius)."""
    centres = gather_points(p, farthest_point_sample(p, num_groups, generator))
    _, index = knn(centres, p, group_size)
    return centres, gather_points(p, index) - centres[:, :, None, :]


def interpolate(query: torch.Tensor, p: torch.Tensor, features: torch.Tensor, k: int = 3,
                eps: float = 1e-8) -> torch.Tensor:
    """Inverse-distance interpolation of features (B, M, C) at points p (B, M, 3) to query (B, N, 3)
    from the k nearest."""
    d2, index = knn(query, p, min(k, p.shape[1]))
    w = 1.0 / (d2.clamp_min(0.0).sqrt() + eps)
    w = w / w.sum(-1, keepdim=True)
    return (gather_points(features, index) * w[..., None]).sum(-2)


def chamfer_l2(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Symmetric Chamfer distance (mean squared nearest distance both ways) of point sets
    a (..., n, 3), b (..., m, 3), averaged."""
    d2 = ((a[..., :, None, :] - b[..., None, :, :]) ** 2).sum(-1)
    return d2.min(-1).values.mean() + d2.min(-2).values.mean()
