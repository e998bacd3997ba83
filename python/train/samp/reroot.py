"""Scheduled sampling's feedback, batched in torch: a predicted output Y (frame i+1 in frame
i's root, trajectory-end and pivot-goal frames) re-expressed as the next input X_{i+1}.
Mirrors `hsi_motionnet::features::reroot_output` line for line; `test_reroot.py` checks it
against consecutive rows of an export, where reroot(X_i, Y_i) must equal X_{i+1}."""

import torch

JOINTS = 22
KEYS = 13
PIVOT = 6
POSE, INV_POSE, TRAJ, CONTACTS, INV_TRAJ, GOAL = 0, 264, 330, 447, 452, 504
LEFT_HIP, RIGHT_HIP, LEFT_SHOULDER, RIGHT_SHOULDER = 1, 5, 13, 19


def _frame(position, forward):
    """(position [B,3], unit horizontal forward [B,2] as (x, z)); +Z when degenerate."""
    f = torch.stack([forward[:, 0], forward[:, 2]], dim=1)
    n = f.norm(dim=1, keepdim=True)
    fallback = torch.tensor([0.0, 1.0], dtype=f.dtype, device=f.device).expand_as(f)
    f = torch.where(n > 1e-12, f / n.clamp_min(1e-12), fallback)
    return position, f


def _to_local(frame, v, point):
    """local_from_world on [B, N, 3]; `point` subtracts the origin first."""
    pos, f = frame
    if point:
        v = v - pos[:, None, :]
    s, c = f[:, None, 0], f[:, None, 1]
    return torch.stack([v[..., 0] * c - v[..., 2] * s, v[..., 1], v[..., 0] * s + v[..., 2] * c], dim=-1)


def _to_world(frame, v, point):
    pos, f = frame
    s, c = f[:, None, 0], f[:, None, 1]
    w = torch.stack([v[..., 0] * c + v[..., 2] * s, v[..., 1], -v[..., 0] * s + v[..., 2] * c], dim=-1)
    return w + pos[:, None, :] if point else w


def _flat(v2):
    """[B, N, 2] xz -> [B, N, 3] on the floor."""
    return torch.stack([v2[..., 0], torch.zeros_like(v2[..., 0]), v2[..., 1]], dim=-1)


def _trajectory_end(s):
    k = s[:, TRAJ + (KEYS - 1) * 9: TRAJ + KEYS * 9]
    return _frame(_flat(k[:, None, 0:2])[:, 0], _flat(k[:, None, 2:4])[:, 0])


def _pivot_goal(s):
    g = s[:, GOAL + PIVOT * 11: GOAL + (PIVOT + 1) * 11]
    return _frame(g[:, 0:3], g[:, 3:6])


def reroot(x, y):
    """x, y: [B, 647] unnormalised. Returns y in its own root frame, [B, 647]."""
    b = y.shape[0]
    joints = y[:, POSE:INV_POSE].reshape(b, JOINTS, 4, 3)
    p = joints[:, :, 0]
    across = (p[:, LEFT_HIP] - p[:, RIGHT_HIP]) + (p[:, LEFT_SHOULDER] - p[:, RIGHT_SHOULDER])
    root_pos = torch.stack([p[:, 0, 0], torch.zeros_like(p[:, 0, 0]), p[:, 0, 2]], dim=1)
    root_fwd = torch.stack([-across[:, 2], torch.zeros_like(across[:, 0]), across[:, 0]], dim=1)
    root = _frame(root_pos, root_fwd)
    old_end, new_end = _trajectory_end(x), _trajectory_end(y)
    old_goal, new_goal = _pivot_goal(x), _pivot_goal(y)

    pos = _to_local(root, joints[:, :, 0], True)
    vec = _to_local(root, joints[:, :, 1:].reshape(b, JOINTS * 3, 3), False).reshape(b, JOINTS, 3, 3)
    pose = torch.cat([pos[:, :, None], vec], dim=2).reshape(b, INV_POSE - POSE)

    inv = y[:, INV_POSE:TRAJ].reshape(b, JOINTS, 3)
    inv = _to_local(new_end, _to_world(old_end, inv, True), True).reshape(b, TRAJ - INV_POSE)

    t = y[:, TRAJ:CONTACTS].reshape(b, KEYS, 9)
    tp = _to_local(root, _flat(t[..., 0:2]), True)[..., [0, 2]]
    td = _to_local(root, _flat(t[..., 2:4]), False)[..., [0, 2]]
    traj = torch.cat([tp, td, t[..., 4:9]], dim=2).reshape(b, CONTACTS - TRAJ)

    it = y[:, INV_TRAJ:GOAL].reshape(b, KEYS, 4)
    ip = _to_local(new_goal, _to_world(old_goal, _flat(it[..., 0:2]), True), True)[..., [0, 2]]
    idr = _to_local(new_goal, _to_world(old_goal, _flat(it[..., 2:4]), False), False)[..., [0, 2]]
    inv_traj = torch.cat([ip, idr], dim=2).reshape(b, GOAL - INV_TRAJ)

    g = y[:, GOAL:].reshape(b, KEYS, 11)
    gp = _to_local(root, g[..., 0:3], True)
    gf = _to_local(root, g[..., 3:6], False)
    goal = torch.cat([gp, gf, g[..., 6:11]], dim=2).reshape(b, -1)

    return torch.cat([pose, inv, traj, y[:, CONTACTS:INV_TRAJ], inv_traj, goal], dim=1)
