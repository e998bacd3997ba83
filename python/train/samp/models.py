"""MotionNet (cVAE with a mixture-of-experts decoder) and GoalNet (cVAE), as in SAMP
(`../shared/reference/samp-nsm.md` 1(c)): z is concatenated at every expert layer, the gate
sees [z, X], the interaction voxel goes through its own encoder. Sizes are arguments so a
CPU-trainable model (fewer experts, narrower layers) and SAMP's full size share one code."""

import torch
from torch import nn
import torch.nn.functional as F

STATE_DIM = 647
VOXEL_DIM = 2048
GOAL_DIM = 6


class Experts(nn.Module):
    """One layer of K experts blended per sample. Computes every expert's output and blends
    the outputs (equal to blending the weights, since the layer is linear) - K times the
    matmul cost of one layer instead of K times a weight copy per sample."""

    def __init__(self, experts, fan_in, fan_out):
        super().__init__()
        bound = (6.0 / (fan_in + fan_out)) ** 0.5
        self.weight = nn.Parameter(torch.empty(experts, fan_in, fan_out).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.zeros(experts, 1, fan_out))

    def forward(self, x, gate):
        # x [B, in], gate [B, K] -> [B, out]
        h = torch.matmul(x.unsqueeze(0), self.weight) + self.bias  # [K, B, out]
        return torch.einsum("kbo,bk->bo", h, gate)


class MotionNetDecoder(nn.Module):
    """(z, x1, x2) -> Y_hat, all normalised: the part exported to ONNX."""

    def __init__(self, experts=12, hidden=512, gate_hidden=512, voxel_hidden=256, latent=64):
        super().__init__()
        self.latent = latent
        self.gate = nn.Sequential(
            nn.Linear(latent + STATE_DIM, gate_hidden), nn.ELU(),
            nn.Linear(gate_hidden, gate_hidden // 2), nn.ELU(),
            nn.Linear(gate_hidden // 2, experts),
        )
        self.voxel = nn.Sequential(
            nn.Linear(VOXEL_DIM, voxel_hidden), nn.ELU(),
            nn.Linear(voxel_hidden, voxel_hidden), nn.ELU(),
            nn.Linear(voxel_hidden, voxel_hidden), nn.ELU(),
        )
        self.l1 = Experts(experts, latent + STATE_DIM + voxel_hidden, hidden)
        self.l2 = Experts(experts, latent + hidden, hidden)
        self.l3 = Experts(experts, latent + hidden, STATE_DIM)

    def forward(self, z, x1, x2):
        gate = torch.softmax(self.gate(torch.cat([z, x1], dim=1)), dim=1)
        i = self.voxel(x2)
        h = F.elu(self.l1(torch.cat([z, x1, i], dim=1), gate))
        h = F.elu(self.l2(torch.cat([z, h], dim=1), gate))
        return self.l3(torch.cat([z, h], dim=1), gate)


class MotionNetEncoder(nn.Module):
    """q(z | X_i, X_{i+1}, I): training only."""

    def __init__(self, hidden=512, voxel_hidden=256, latent=64):
        super().__init__()
        self.pose = nn.Sequential(
            nn.Linear(2 * STATE_DIM, hidden), nn.ELU(),
            nn.Linear(hidden, hidden // 2), nn.ELU(),
            nn.Linear(hidden // 2, voxel_hidden), nn.ELU(),
        )
        self.voxel = nn.Sequential(
            nn.Linear(VOXEL_DIM, voxel_hidden), nn.ELU(),
            nn.Linear(voxel_hidden, voxel_hidden), nn.ELU(),
        )
        self.mu = nn.Linear(2 * voxel_hidden, latent)
        self.logvar = nn.Linear(2 * voxel_hidden, latent)

    def forward(self, x, y, i):
        h = torch.cat([self.pose(torch.cat([x, y], dim=1)), self.voxel(i)], dim=1)
        return self.mu(h), self.logvar(h)


class MotionNet(nn.Module):
    def __init__(self, experts=12, hidden=512, gate_hidden=512, voxel_hidden=256, latent=64):
        super().__init__()
        self.config = dict(experts=experts, hidden=hidden, gate_hidden=gate_hidden,
                           voxel_hidden=voxel_hidden, latent=latent)
        self.encoder = MotionNetEncoder(hidden, voxel_hidden, latent)
        self.decoder = MotionNetDecoder(experts, hidden, gate_hidden, voxel_hidden, latent)

    def forward(self, x, i, y):
        mu, logvar = self.encoder(x, y, i)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)
        return self.decoder(z, x, i), mu, logvar


class GoalNet(nn.Module):
    """cVAE over the pelvis goal (position, forward) in the object frame, conditioned on the
    object-frame interaction voxel. Sizes as SAMP: cond 2048 -> 512 -> 512 -> 64, decoder
    (3 + 64) -> 32 -> 16 -> 8 -> 6."""

    def __init__(self, latent=3, cond=64):
        super().__init__()
        self.latent = latent
        self.cond = nn.Sequential(
            nn.Linear(VOXEL_DIM, 512), nn.ReLU(), nn.Linear(512, 512), nn.ReLU(),
            nn.Linear(512, cond), nn.ReLU(),
        )
        self.enc = nn.Sequential(
            nn.Linear(GOAL_DIM + cond, 32), nn.ReLU(), nn.Linear(32, 16), nn.ReLU(),
            nn.Linear(16, 8), nn.ReLU(),
        )
        self.mu = nn.Linear(8, latent)
        self.logvar = nn.Linear(8, latent)
        self.dec = nn.Sequential(
            nn.Linear(latent + cond, 32), nn.ReLU(), nn.Linear(32, 16), nn.ReLU(),
            nn.Linear(16, 8), nn.ReLU(), nn.Linear(8, GOAL_DIM),
        )

    def decode(self, z, cond):
        return self.dec(torch.cat([z, self.cond(cond)], dim=1))

    def forward(self, y, cond):
        c = self.cond(cond)
        h = self.enc(torch.cat([y, c], dim=1))
        mu, logvar = self.mu(h), self.logvar(h)
        z = mu + torch.randn_like(mu) * torch.exp(0.5 * logvar)
        return self.dec(torch.cat([z, c], dim=1)), mu, logvar


class GoalNetDecoder(nn.Module):
    """(Z, Cond) -> Y_hat, the exported part."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, z, cond):
        return self.net.decode(z, cond)


def kl_divergence(mu, logvar):
    """KL(q || N(0, I)), summed over latent dims, mean over the batch."""
    return (-0.5 * (1 + logvar - mu.pow(2) - logvar.exp()).sum(dim=1)).mean()
