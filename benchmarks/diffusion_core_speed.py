"""Prints the speed of the diffusion building blocks on the CPU: DDIM samples per second of a
`Denoiser` (with and without classifier-free guidance) and the time to encode one point cloud
with the default `PointNet2Encoder`.

    python benchmarks/diffusion_core_speed.py [--batch 512] [--steps 25] [--width 512] [--blocks 4]
                                              [--cond-dim 512] [--data-dim 29] [--points 1024] [--threads 1]

Weights are random (speed does not depend on them); each figure is the best of `--repeats` runs
after one warm-up, in eval mode without gradients, on `--threads` torch threads.
"""

import argparse
import time

import torch

from learned.diffusion import Denoiser, DenoiserConfig, NoiseSchedule, sample
from learned.points.pointnet2 import PointNet2Config, PointNet2Encoder


def best_seconds(call, repeats: int) -> float:
    call()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        call()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--batch", type=int, default=512)
    parser.add_argument("--steps", type=int, default=25)
    parser.add_argument("--width", type=int, default=512)
    parser.add_argument("--blocks", type=int, default=4)
    parser.add_argument("--cond-dim", type=int, default=512)
    parser.add_argument("--data-dim", type=int, default=29)
    parser.add_argument("--points", type=int, default=1024)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)

    config = DenoiserConfig(data_dim=args.data_dim, cond_dim=args.cond_dim, width=args.width, blocks=args.blocks)
    denoiser, schedule = Denoiser(config).eval(), NoiseSchedule()
    cond = torch.randn(args.batch, args.cond_dim, generator=torch.Generator().manual_seed(0))
    print(f"denoiser: {config}, {sum(p.numel() for p in denoiser.parameters()) / 1e6:.2f} M parameters; "
          f"{args.threads} thread(s)")
    for w_cfg in (1.0, 2.0):
        seconds = best_seconds(lambda: sample(denoiser, schedule, cond, args.steps, torch.Generator().manual_seed(1),
                                              w_cfg=w_cfg), args.repeats)
        print(f"  DDIM {args.steps} steps, batch {args.batch}, w_cfg {w_cfg}: {seconds:.3f} s, "
              f"{args.batch / seconds:.0f} samples/s, {seconds / args.steps * 1e3:.1f} ms per step")

    encoder = PointNet2Encoder(PointNet2Config(extra_channels=1)).eval()
    g = torch.Generator().manual_seed(2)
    for batch in (1, 16):
        p = torch.randn(batch, args.points, 3, generator=g)
        p = 0.05 * p / p.norm(dim=-1, keepdim=True)
        s = torch.rand(batch, args.points, 1, generator=g)
        with torch.no_grad():
            seconds = best_seconds(lambda: encoder(p, s), args.repeats)
        print(f"PointNet2Encoder (default config, extra_channels=1, "
              f"{sum(q.numel() for q in encoder.parameters()) / 1e6:.2f} M parameters): batch {batch} of "
              f"{args.points} points: {seconds * 1e3:.1f} ms ({seconds / batch * 1e3:.1f} ms per cloud)")


if __name__ == "__main__":
    main()
