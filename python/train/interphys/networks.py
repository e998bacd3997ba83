"""Policy, value and discriminator networks of the InterPhys trainer (AMP's layout, smaller:
MLPs with ReLU; the policy's standard deviation is fixed, as AMP's). Sizes are arguments."""

import torch
from torch import nn


def mlp(inp, hidden, out):
    layers, d = [], inp
    for h in hidden:
        layers += [nn.Linear(d, h), nn.ReLU()]
        d = h
    layers.append(nn.Linear(d, out))
    return nn.Sequential(*layers)


class RunningNorm(nn.Module):
    """Observation normalisation (running mean and variance), exported inside the ONNX graph."""

    def __init__(self, dim, clip=5.0):
        super().__init__()
        self.register_buffer("mean", torch.zeros(dim))
        self.register_buffer("var", torch.ones(dim))
        self.register_buffer("count", torch.tensor(1e-4))
        self.clip = clip

    @torch.no_grad()
    def update(self, x):
        b_mean, b_var, b_n = x.mean(0), x.var(0, unbiased=False), x.shape[0]
        n = self.count + b_n
        delta = b_mean - self.mean
        self.mean += delta * b_n / n
        self.var = (self.var * self.count + b_var * b_n + delta**2 * self.count * b_n / n) / n
        self.count = n

    def forward(self, x):
        return ((x - self.mean) / torch.sqrt(self.var + 1e-5)).clamp(-self.clip, self.clip)


class Actor(nn.Module):
    def __init__(self, obs_dim, act_dim, hidden=(512, 256), log_std=-1.6):
        super().__init__()
        self.norm = RunningNorm(obs_dim)
        self.mu = mlp(obs_dim, hidden, act_dim)
        self.register_buffer("log_std", torch.full((act_dim,), float(log_std)))
        with torch.no_grad():
            self.mu[-1].weight.mul_(0.01)
            self.mu[-1].bias.zero_()

    def forward(self, obs):
        return self.mu(self.norm(obs))


class Critic(nn.Module):
    def __init__(self, obs_dim, hidden=(512, 256)):
        super().__init__()
        self.v = mlp(obs_dim, hidden, 1)

    def forward(self, normed_obs):
        return self.v(normed_obs).squeeze(-1)


class Discriminator(nn.Module):
    """D(s_t, s_t+1) on the 114-D character + object features of both states."""

    def __init__(self, amp_dim, hidden=(256, 256)):
        super().__init__()
        self.norm = RunningNorm(2 * amp_dim)
        self.d = mlp(2 * amp_dim, hidden, 1)

    def forward(self, x):
        return self.d(self.norm(x)).squeeze(-1)
