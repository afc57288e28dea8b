import pytest
import torch

from learned.diffusion import Denoiser, DenoiserConfig, NoiseSchedule, ScheduleConfig, sample, x0_loss
from learned.threads import torch_threads

MODES = torch.tensor([[1.0, 1.0], [1.0, -1.0], [-1.0, 1.0], [-1.0, -1.0]])


def mixture(n: int, g: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Points (n, 2) of 4 Gaussians (std 0.05) at (+-1, +-1), and the one-hot mode of each (n, 4)."""
    k = torch.randint(0, 4, (n,), generator=g)
    return MODES[k] + 0.05 * torch.randn(n, 2, generator=g), torch.nn.functional.one_hot(k, 4).float()


def mode_statistics(x: torch.Tensor) -> tuple[float, list[float]]:
    """The fraction of samples within 0.25 of a mode, and each mode's share of all samples (so held)."""
    nearest = torch.cdist(x, MODES).min(dim=1)
    held = nearest.values < 0.25
    return held.float().mean().item(), (torch.bincount(nearest.indices[held], minlength=4) / len(x)).tolist()


@pytest.fixture(scope="module")
def toy():
    """A denoiser of the mixture conditioned on the one-hot mode, trained with p_cfg = 0.3 so that the null
    condition c = 0 gives the whole mixture (about 10 s on one CPU thread)."""
    with torch_threads(1):  # module-scoped fixtures set up before the autouse one_torch_thread
        torch.manual_seed(0)
        schedule = NoiseSchedule(ScheduleConfig(num_steps=100))
        model = Denoiser(DenoiserConfig(data_dim=2, cond_dim=4, width=128, blocks=2, time_embed_dim=32))
        iterations = 1200
        opt = torch.optim.Adam(model.parameters(), lr=2e-3)
        lr = torch.optim.lr_scheduler.CosineAnnealingLR(opt, iterations)
        g = torch.Generator().manual_seed(0)
        for _ in range(iterations):
            x0, c = mixture(256, g)
            loss = x0_loss(model, schedule, x0, c, g, p_cfg=0.3)
            opt.zero_grad()
            loss.backward()
            opt.step()
            lr.step()
    return model.eval(), schedule


# The schedule.

def test_cosine_schedule_alpha_bar_decreases_in_the_unit_interval():
    s = NoiseSchedule(ScheduleConfig(num_steps=100))
    ab = s.alpha_bar
    assert ab.shape == (100,) and (ab > 0).all() and (ab <= 1).all()
    assert (ab[1:] < ab[:-1]).all()
    assert ab[0] > 0.999 and ab[-1] < 1e-3 and s.betas.max() <= 0.999
    assert torch.allclose(torch.cumprod(1 - s.betas, 0), ab)


def test_q_sample_has_the_forward_marginal():
    s = NoiseSchedule()
    g = torch.Generator().manual_seed(0)
    x0 = torch.full((20000, 2), 0.7, dtype=torch.float64)
    t = torch.full((20000,), 60)
    x_t = s.q_sample(x0, t, torch.randn(20000, 2, generator=g, dtype=torch.float64))
    ab = float(s.alpha_bar[60])
    assert abs(x_t.mean().item() - ab ** 0.5 * 0.7) < 0.02
    assert abs(x_t.std().item() - (1 - ab) ** 0.5) < 0.02


def test_ddim_with_the_true_x0_retraces_the_forward_noise_and_eta_1_is_the_posterior():
    s = NoiseSchedule()
    g = torch.Generator().manual_seed(0)
    x0, eps, z = (torch.randn(8, 5, generator=g, dtype=torch.float64) for _ in range(3))
    x_t = s.q_sample(x0, torch.full((8,), 70), eps)
    x_prev = s.ddim_step(x_t, 70, 40, x0)
    assert torch.allclose(x_prev, s.q_sample(x0, torch.full((8,), 40), eps), atol=1e-12)
    assert torch.allclose(s.ddim_step(x_t, 70, 40, x0, eta=1.0, noise=z), s.posterior_step(x_t, 70, 40, x0, z),
                          atol=1e-12)
    assert torch.equal(s.posterior_step(x_t, 70, -1, x0, None), x0)  # the last step ends at x0_hat


def test_timesteps_span_the_schedule():
    s = NoiseSchedule(ScheduleConfig(num_steps=100))
    ts = s.timesteps(25)
    assert len(ts) == 25 and ts[0] == 99 and ts[-1] == 0 and all(a > b for a, b in zip(ts, ts[1:]))
    assert s.timesteps() == list(range(99, -1, -1))
    with pytest.raises(ValueError, match="101 sampling steps"):
        s.timesteps(101)


# The denoiser.

def test_denoiser_shapes_and_errors():
    model = Denoiser(DenoiserConfig(data_dim=29, cond_dim=16, width=64, blocks=2))
    x0_hat = model(torch.zeros(3, 29), torch.tensor([0, 5, 99]), torch.zeros(3, 16))
    assert x0_hat.shape == (3, 29)
    with pytest.raises(ValueError, match=r"c \(B, 16\).*c \(3, 15\)"):
        model(torch.zeros(3, 29), torch.tensor([0, 5, 99]), torch.zeros(3, 15))


# Training and sampling on the toy mixture.

@pytest.mark.parametrize("method, steps", [("ddpm", None), ("ddim", 25)])
def test_null_condition_samples_the_whole_mixture(toy, method, steps):
    model, schedule = toy
    x = sample(model, schedule, torch.zeros(2000, 4), steps, torch.Generator().manual_seed(1), method=method)
    held, shares = mode_statistics(x)
    assert held >= 0.9, (held, shares)
    assert all(abs(share - 0.25) < 0.15 for share in shares), shares


def test_the_condition_selects_the_mode_and_guidance_keeps_it(toy):
    model, schedule = toy
    k = torch.arange(1000) % 4
    cond = torch.nn.functional.one_hot(k, 4).float()
    on_mode = {}
    for w in (1.0, 3.0):
        x = sample(model, schedule, cond, 25, torch.Generator().manual_seed(2), w_cfg=w)
        on_mode[w] = ((x - MODES[k]).norm(dim=1) < 0.25).float().mean().item()
    assert on_mode[1.0] >= 0.95 and on_mode[3.0] >= on_mode[1.0], on_mode


def test_guidance_is_eq_3_from_one_batched_forward(toy):
    model, schedule = toy
    cond = torch.nn.functional.one_hot(torch.arange(8) % 4, 4).float()
    x = sample(model, schedule, cond, 1, torch.Generator().manual_seed(3), w_cfg=2.5)  # one DDIM step: x0_hat(x_T)
    x_T = torch.randn(8, 2, generator=torch.Generator().manual_seed(3))
    t = torch.full((8,), 99)
    with torch.no_grad():
        x0_c, x0_u = model(x_T, t, cond), model(x_T, t, torch.zeros_like(cond))
    assert torch.allclose(x, x0_u + 2.5 * (x0_c - x0_u), atol=1e-5)


def test_unit_guidance_is_the_conditional_sampler_exactly(toy):
    model, schedule = toy
    cond = torch.nn.functional.one_hot(torch.arange(16) % 4, 4).float()
    x = sample(model, schedule, cond, 10, torch.Generator().manual_seed(4), w_cfg=1.0)
    ts = schedule.timesteps(10)
    y = torch.randn(16, 2, generator=torch.Generator().manual_seed(4))
    with torch.no_grad():
        for t, t_prev in zip(ts, ts[1:] + [-1]):
            y = schedule.ddim_step(y, t, t_prev, model(y, torch.full((16,), t), cond))
    assert torch.equal(x, y)
    with pytest.raises(ValueError, match="w_cfg = 0.5 < 1"):
        sample(model, schedule, cond, 10, torch.Generator().manual_seed(4), w_cfg=0.5)


@pytest.mark.parametrize("method, eta", [("ddpm", 0.0), ("ddim", 0.0), ("ddim", 0.5)])
def test_sampler_is_deterministic_for_a_fixed_generator(toy, method, eta):
    model, schedule = toy
    cond = torch.zeros(64, 4)

    def draw(seed):
        return sample(model, schedule, cond, 20, torch.Generator().manual_seed(seed), method=method, w_cfg=2.0,
                      clip=1.5, eta=eta)

    a, b, c = draw(5), draw(5), draw(6)
    assert torch.equal(a, b) and not torch.allclose(a, c)
    assert a.abs().max() <= 1.5  # clip bounds every x0_hat, the last one included


def test_x0_loss_drops_the_condition_with_probability_p_cfg(toy):
    model, schedule = toy
    x0, cond = mixture(64, torch.Generator().manual_seed(7))

    def loss(c, p_cfg):
        return x0_loss(model, schedule, x0, c, torch.Generator().manual_seed(8), p_cfg)

    with torch.no_grad():
        assert torch.equal(loss(cond, 1.0), loss(torch.zeros_like(cond), 0.0))
        assert loss(cond, 0.0) != loss(cond, 1.0)
    with pytest.raises(ValueError, match="p_cfg = 1.5"):
        loss(cond, 1.5)
