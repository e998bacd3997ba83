"""Export the open Anny body (anny==0.6.2) to hsi's torch-free body asset.

Writes, in hsi's frame (Y up, metres, +Z forward, +X the body's left):
  assets/body/anny.safetensors   template mesh, K shape directions (PCA of adult rest shapes),
                                 22-joint skeleton, merged LBS weights, COCO-17+6 keypoint
                                 regressor, UVs, body-part labels, a ~655-vertex downsampling
  assets/body/anny.json          names, parents, licences, the export's own measurements
  assets/body/reference.safetensors  a numpy forward pass on a few random inputs (Rust tests)

The 22-joint model (ARCHITECTURE.md order) drives Anny's 104-bone rig: each Anny bone is
assigned to one joint (twist, finger, toe, eye and extra spine/neck bones follow their joint
rigidly) and its skinning weights are summed onto that joint. Pose = per-joint axis-angle in
world-aligned axes about the joint (SMPL's convention), root translation added to the pelvis.
With the unmapped bones at rest this is exactly Anny's LBS; the script checks that against
Anny itself and prints the error.

Run (CPU, ~3 min after a ~2 min install, ~6 GB venv):
  python3 -m venv .venv-anny && .venv-anny/bin/pip install anny==0.6.2 safetensors
  .venv-anny/bin/python python/train/body/export_anny.py [--rank 16] [--seed 0]
"""

import argparse
import datetime
import json
import pathlib

import numpy as np
import torch
from safetensors.numpy import save_file

import anny

JOINTS = [
    "pelvis", "left_hip", "left_knee", "left_ankle", "left_foot",
    "right_hip", "right_knee", "right_ankle", "right_foot",
    "spine1", "spine2", "spine3",
    "left_collar", "left_shoulder", "left_elbow", "left_wrist",
    "neck", "head",
    "right_collar", "right_shoulder", "right_elbow", "right_wrist",
]
PARENTS = [-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 12, 13, 14, 11, 16, 11, 18, 19, 20]
# Joint -> the Anny bone whose head is the joint (left_foot/right_foot: mean of toe bases).
PRIMARY = {
    0: "root", 1: "upperleg01.L", 2: "lowerleg01.L", 3: "foot.L",
    5: "upperleg01.R", 6: "lowerleg01.R", 7: "foot.R",
    9: "spine04", 10: "spine02", 11: "spine01",
    12: "clavicle.L", 13: "upperarm01.L", 14: "lowerarm01.L", 15: "wrist.L",
    16: "neck01", 17: "head",
    18: "clavicle.R", 19: "upperarm01.R", 20: "lowerarm01.R", 21: "wrist.R",
}
KEYPOINTS_BODY25_FROM = {"neck": ("left_shoulder", "right_shoulder"), "mid_hip": ("left_hip", "right_hip")}
PARTS = [
    "head", "torso_front", "torso_back", "gluteus", "left_upper_arm", "right_upper_arm",
    "left_forearm", "right_forearm", "left_hand", "right_hand", "left_thigh", "right_thigh",
    "left_shin", "right_shin", "left_foot", "right_foot",
]
# Anny frame: Z up, the body faces -Y, +X is its left. hsi: Y up, +Z forward, +X left.
HSI_FROM_ANNY = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])


def bone_joint(label: str) -> int:
    """The joint an Anny bone follows."""
    side = 0 if label.endswith(".L") else (1 if label.endswith(".R") else None)
    base = label.split(".")[0]
    leg = [1, 5][side] if side is not None else None
    if base in ("root", "pelvis", "spine05"):
        return 0
    if base.startswith("upperleg"):
        return leg
    if base.startswith("lowerleg"):
        return leg + 1
    if base == "foot":
        return leg + 2
    if base.startswith("toe"):
        return leg + 3
    if base in ("spine04", "spine03"):
        return 9
    if base == "spine02":
        return 10
    if base == "spine01":
        return 11
    arm = [12, 18][side] if side is not None else None
    if base in ("clavicle", "shoulder01"):
        return arm
    if base.startswith("upperarm"):
        return arm + 1
    if base.startswith("lowerarm"):
        return arm + 2
    if base in ("wrist",) or base.startswith("finger") or base.startswith("metacarpal"):
        return arm + 3
    if base.startswith("neck"):
        return 16
    if base in ("head", "eye"):
        return 17
    raise ValueError(f"unmapped Anny bone {label}")


def rodrigues(aa: np.ndarray) -> np.ndarray:
    """Axis-angle (..., 3) to rotation matrices (..., 3, 3)."""
    theta = np.linalg.norm(aa, axis=-1, keepdims=True)
    k = np.where(theta > 1e-12, aa / np.maximum(theta, 1e-12), 0.0)
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    z = np.zeros_like(kx)
    K = np.stack([z, -kz, ky, kz, z, -kx, -ky, kx, z], -1).reshape(aa.shape[:-1] + (3, 3))
    s, c = np.sin(theta)[..., None], np.cos(theta)[..., None]
    eye = np.broadcast_to(np.eye(3), K.shape)
    return eye + s * K + (1 - c) * (K @ K)


def skinning_matrices(rest_joints, rot, trans):
    """Per joint 3x4 [A | b] with x -> A x + b mapping rest to posed (SMPL-style FK)."""
    G = np.zeros((22, 3, 4))
    for j in range(22):
        if PARENTS[j] < 0:
            G[j, :, :3] = rot[j]
            G[j, :, 3] = trans + rest_joints[j]
        else:
            p = G[PARENTS[j]]
            G[j, :, :3] = p[:, :3] @ rot[j]
            G[j, :, 3] = p[:, :3] @ (rest_joints[j] - rest_joints[PARENTS[j]]) + p[:, 3]
    S = G.copy()
    S[:, :, 3] = G[:, :, 3] - np.einsum("jab,jb->ja", G[:, :, :3], rest_joints)
    return G, S


def lbs(rest_vertices, offsets, joints, weights, S):
    out = np.zeros_like(rest_vertices)
    for v in range(len(rest_vertices)):
        a, b = offsets[v], offsets[v + 1]
        M = np.einsum("k,kab->ab", weights[a:b], S[joints[a:b]])
        out[v] = M[:, :3] @ rest_vertices[v] + M[:, 3]
    return out


def lbs_fast(rest_vertices, dense_w, S):
    M = np.einsum("vj,jab->vab", dense_w, S)
    return np.einsum("vab,vb->va", M[:, :, :3], rest_vertices) + M[:, :, 3]


def sample_phenotypes(rng, n, labels):
    """Adults: age from 'young' (2/3) to 'old' (1); the others uniform on [0, 1]."""
    x = rng.uniform(0.0, 1.0, size=(n, len(labels)))
    x[:, labels.index("age")] = rng.uniform(0.6, 1.0, size=n)
    return x


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rank", type=int, default=16)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--train", type=int, default=1200)
    ap.add_argument("--test", type=int, default=300)
    ap.add_argument("--out", default=str(pathlib.Path(__file__).resolve().parents[3] / "assets" / "body"))
    args = ap.parse_args()
    out_dir = pathlib.Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    torch.manual_seed(args.seed)

    model = anny.Anny()
    labels = list(model.bone_labels)
    ph_labels = list(model.phenotype_labels)
    bone_to_joint = np.array([bone_joint(b) for b in labels])
    nv = model.template_vertices.shape[0]

    def rest(ph: np.ndarray):
        """Rest vertices and joints (hsi frame) for a batch of phenotypes."""
        verts, joints = [], []
        for i in range(0, len(ph), 50):
            with torch.no_grad():
                o = model(phenotype_kwargs=torch.tensor(ph[i:i + 50], dtype=model.dtype))
            v = o["rest_vertices"].numpy() @ HSI_FROM_ANNY.T
            h = o["rest_bone_heads"].numpy() @ HSI_FROM_ANNY.T
            j = np.zeros((len(v), 22, 3))
            for jj, name in PRIMARY.items():
                j[:, jj] = h[:, labels.index(name)]
            for foot, side in ((4, "L"), (8, "R")):
                j[:, foot] = np.mean([h[:, labels.index(f"toe{t}-1.{side}")] for t in range(1, 6)], axis=0)
            verts.append(v)
            joints.append(j)
        return np.concatenate(verts), np.concatenate(joints)

    print(f"sampling {args.train} + {args.test} adult phenotypes ...", flush=True)
    v_train, j_train = rest(sample_phenotypes(rng, args.train, ph_labels))
    v_test, j_test = rest(sample_phenotypes(rng, args.test, ph_labels))
    mean_v, mean_j = v_train.mean(0), j_train.mean(0)
    X = np.concatenate([(v_train - mean_v).reshape(len(v_train), -1), (j_train - mean_j).reshape(len(j_train), -1)], 1)
    _, sing, vt = np.linalg.svd(X, full_matrices=False)
    k = args.rank
    # Directions scaled so that shape coefficients of the training set have unit variance.
    scale = sing[:k] / np.sqrt(len(X))
    dirs = vt[:k] * scale[:, None]
    shape_dirs = dirs[:, : nv * 3].reshape(k, nv, 3)
    joint_dirs = dirs[:, nv * 3:].reshape(k, 22, 3)
    # Held-out reconstruction error of rest vertices with k and a few other ranks.
    Xt = np.concatenate([(v_test - mean_v).reshape(len(v_test), -1), (j_test - mean_j).reshape(len(j_test), -1)], 1)
    errors = {}
    for r in sorted({4, 8, k, 32}):
        if r > len(vt):
            continue
        rec = (Xt @ vt[:r].T) @ vt[:r]
        e = np.linalg.norm((rec - Xt)[:, : nv * 3].reshape(len(Xt), nv, 3), axis=-1)
        errors[str(r)] = {"mean_mm": float(e.mean() * 1e3), "p99_mm": float(np.percentile(e, 99) * 1e3), "max_mm": float(e.max() * 1e3)}
    print("held-out rest vertex error by rank:", json.dumps(errors), flush=True)
    explained = float((sing[:k] ** 2).sum() / (sing ** 2).sum())

    # Skinning: Anny's sparse weights summed per joint.
    w = model.vertex_bone_weights.numpy()
    idx = model.vertex_bone_indices.numpy()
    dense = np.zeros((nv, 22))
    for c in range(w.shape[1]):
        np.add.at(dense, (np.arange(nv), bone_to_joint[idx[:, c]]), w[:, c])
    dense[dense < 1e-6] = 0.0
    dense /= dense.sum(1, keepdims=True)
    offsets = np.zeros(nv + 1, dtype=np.uint32)
    sk_j, sk_w = [], []
    for v in range(nv):
        nz = np.nonzero(dense[v])[0]
        sk_j.extend(nz)
        sk_w.extend(dense[v, nz])
        offsets[v + 1] = len(sk_j)
    sk_j = np.array(sk_j, dtype=np.uint8)
    sk_w = np.array(sk_w, dtype=np.float32)

    # Keypoints: Anny's COCO-17 + 6 foot regressor, sparse.
    kp = anny.KeypointsRegressor.coco(model)
    kw = kp.regression_weights.numpy()
    if kp.is_sparse:
        full = np.zeros((kw.shape[0], nv))
        for r in range(kw.shape[0]):
            np.add.at(full[r], kp.regression_indices.numpy()[r], kw[r])
        kw = full
    kp_off = np.zeros(kw.shape[0] + 1, dtype=np.uint32)
    kp_v, kp_w = [], []
    for r in range(kw.shape[0]):
        nz = np.nonzero(np.abs(kw[r]) > 0)[0]
        kp_v.extend(nz)
        kp_w.extend(kw[r, nz])
        kp_off[r + 1] = len(kp_v)

    faces = model.get_triangular_faces().numpy().astype(np.uint32)
    # Anny faces are counter-clockwise seen from outside in its frame; a rotation keeps that.
    uvs = model.texture_coordinates.numpy().astype(np.float32)
    face_uvs = model.face_texture_coordinate_indices.numpy().astype(np.uint32)

    # Body parts from the dominant joint, torso split by the normal's facing.
    normals = np.zeros((nv, 3))
    tri = mean_v[faces]
    fn = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    for c in range(3):
        np.add.at(normals, faces[:, c], fn)
    normals /= np.maximum(np.linalg.norm(normals, axis=1, keepdims=True), 1e-12)
    dom = dense.argmax(1)
    part_of_joint = {
        17: "head", 16: "head", 13: "left_upper_arm", 12: "torso_back", 19: "right_upper_arm", 18: "torso_back",
        14: "left_forearm", 20: "right_forearm", 15: "left_hand", 21: "right_hand", 1: "left_thigh", 5: "right_thigh",
        2: "left_shin", 6: "right_shin", 3: "left_foot", 4: "left_foot", 7: "right_foot", 8: "right_foot",
    }
    parts = np.zeros(nv, dtype=np.uint8)
    hip_y = mean_j[1, 1]
    for v in range(nv):
        name = part_of_joint.get(int(dom[v]))
        if name is None or name == "torso_back":
            back = normals[v, 2] < 0.0
            if back and mean_v[v, 1] < hip_y + 0.08 and int(dom[v]) in (0, 1, 5, 9):
                name = "gluteus"
            elif int(dom[v]) in (12, 18) and not back:
                name = "torso_front"
            else:
                name = "torso_back" if back else "torso_front"
        if name in ("left_thigh", "right_thigh") and normals[v, 2] < -0.3 and mean_v[v, 1] > hip_y - 0.12:
            name = "gluteus"
        parts[v] = PARTS.index(name)

    # A fixed ~655-vertex downsampling (farthest points from the top of the head), with the
    # nearest sample of every vertex, for POSA's downsampled body.
    n_down = 655
    chosen = [int(np.argmax(mean_v[:, 1]))]
    d = np.linalg.norm(mean_v - mean_v[chosen[0]], axis=1)
    for _ in range(n_down - 1):
        nxt = int(np.argmax(d))
        chosen.append(nxt)
        d = np.minimum(d, np.linalg.norm(mean_v - mean_v[nxt], axis=1))
    chosen = np.array(chosen, dtype=np.uint32)
    dmap = np.argmin(np.linalg.norm(mean_v[:, None, :] - mean_v[chosen][None, :, :], axis=2), axis=1).astype(np.uint32)

    tensors = {
        "template_vertices": mean_v.astype(np.float32),
        "shape_dirs": shape_dirs.astype(np.float32),
        "joint_template": mean_j.astype(np.float32),
        "joint_shape_dirs": joint_dirs.astype(np.float32),
        "faces": faces,
        "uvs": uvs,
        "face_uvs": face_uvs,
        "skin_offsets": offsets,
        "skin_joints": sk_j,
        "skin_weights": sk_w,
        "keypoint_offsets": kp_off,
        "keypoint_vertices": np.array(kp_v, dtype=np.uint32),
        "keypoint_weights": np.array(kp_w, dtype=np.float32),
        "parts": parts,
        "downsample_indices": chosen,
        "downsample_map": dmap,
    }
    save_file(tensors, str(out_dir / "anny.safetensors"))

    # Check against Anny itself: its exact rest shape, posed through the merged skeleton with
    # the other bones at rest ('world' deltas), against this script's LBS on the same rest.
    check = {}
    ph = sample_phenotypes(rng, 2, ph_labels)
    with torch.no_grad():
        o = model(phenotype_kwargs=torch.tensor(ph, dtype=model.dtype))
    rest_bone_poses = o["rest_bone_poses"].numpy()
    worst_v, worst_k = 0.0, 0.0
    for b in range(2):
        rv = o["rest_vertices"].numpy()[b] @ HSI_FROM_ANNY.T
        heads = o["rest_bone_heads"].numpy()[b] @ HSI_FROM_ANNY.T
        rj = np.zeros((22, 3))
        for jj, name in PRIMARY.items():
            rj[jj] = heads[labels.index(name)]
        for foot, side in ((4, "L"), (8, "R")):
            rj[foot] = np.mean([heads[labels.index(f"toe{t}-1.{side}")] for t in range(1, 6)], axis=0)
        pose = rng.normal(0.0, 0.35, size=(22, 3))
        trans = rng.normal(0.0, 0.5, size=3)
        _, S = skinning_matrices(rj, rodrigues(pose), trans)
        ours = lbs_fast(rv, dense, S)
        # The same transforms for every bone, in Anny's frame: T_b = C^T S_j(b) C.
        C = HSI_FROM_ANNY
        deltas = np.zeros((len(labels), 4, 4))
        for bi in range(len(labels)):
            Sj = S[bone_to_joint[bi]]
            T = np.eye(4)
            T[:3, :3] = C.T @ Sj[:, :3] @ C
            T[:3, 3] = C.T @ Sj[:, 3]
            deltas[bi] = T @ rest_bone_poses[b, bi]
        with torch.no_grad():
            oa = model(
                pose_parameters=torch.tensor(deltas[None], dtype=model.dtype),
                phenotype_kwargs=torch.tensor(ph[b : b + 1], dtype=model.dtype),
                pose_parameterization="world",
            )
        theirs = oa["vertices"].numpy()[0] @ C.T
        worst_v = max(worst_v, float(np.abs(theirs - ours).max()))
        k_theirs = kp({"vertices": oa["vertices"]}).numpy()[0] @ C.T
        k_ours = kw @ ours
        worst_k = max(worst_k, float(np.abs(k_theirs - k_ours).max()))
    check = {"posed_vertices_max_abs_m": worst_v, "posed_keypoints_max_abs_m": worst_k}
    print("against Anny:", check, flush=True)

    # Reference outputs for the Rust tests: this file's numpy forward on random inputs.
    cases = 3
    betas = rng.normal(0.0, 0.8, size=(cases, k))
    poses = rng.normal(0.0, 0.4, size=(cases, 22, 3))
    transl = rng.normal(0.0, 0.5, size=(cases, 3))
    ref_v, ref_j, ref_k = [], [], []
    for c in range(cases):
        rv = mean_v + np.einsum("k,kvd->vd", betas[c], shape_dirs)
        rj = mean_j + np.einsum("k,kjd->jd", betas[c], joint_dirs)
        G, S = skinning_matrices(rj, rodrigues(poses[c]), transl[c])
        pv = lbs(rv, offsets, sk_j, sk_w.astype(np.float64), S)
        ref_v.append(pv)
        ref_j.append(G[:, :, 3])
        ref_k.append(np.array([kp_w_row(kp_off, kp_v, kp_w, r) @ pv[kp_v[kp_off[r]:kp_off[r + 1]]] for r in range(len(kp_off) - 1)]))
    save_file(
        {
            "betas": betas.astype(np.float32),
            "pose_axis_angle": poses.astype(np.float32),
            "translation": transl.astype(np.float32),
            "vertices": np.array(ref_v, dtype=np.float32),
            "joints": np.array(ref_j, dtype=np.float32),
            "keypoints": np.array(ref_k, dtype=np.float32),
        },
        str(out_dir / "reference.safetensors"),
    )

    meta = {
        "format": "hsi-body",
        "version": 1,
        "source": f"anny {anny.__version__} (Apache-2.0 code, CC0 MakeHuman assets), anny.Anny() defaults",
        "exported": datetime.date.today().isoformat(),
        "command": "python/train/body/export_anny.py " + " ".join(f"--{a} {v}" for a, v in vars(args).items() if a != "out"),
        "frame": "Y up, metres, +Z forward, +X the body's left; origin near the pelvis (Anny's)",
        "joints": JOINTS,
        "parents": PARENTS,
        "primary_bones": {JOINTS[j]: b for j, b in PRIMARY.items()} | {"left_foot": "mean of toe*-1.L", "right_foot": "mean of toe*-1.R"},
        "bone_to_joint": {b: JOINTS[int(j)] for b, j in zip(labels, bone_to_joint)},
        "pose": "per joint axis-angle in world-aligned axes about the joint (rest = Anny's A-pose); root translation adds to the pelvis",
        "keypoints": list(kp.labels),
        "keypoints_body25_derived": KEYPOINTS_BODY25_FROM,
        "parts": PARTS,
        "shape": {
            "rank": k,
            "training": f"{args.train} adult phenotypes (age 0.6-1.0, others uniform), held-out {args.test}",
            "explained_variance": explained,
            "held_out_rest_vertex_error": errors,
        },
        "check_against_anny": check,
        "counts": {"vertices": int(nv), "faces": int(len(faces)), "skin_nnz": int(len(sk_j)), "keypoint_nnz": int(len(kp_v)), "downsample": n_down},
    }
    (out_dir / "anny.json").write_text(json.dumps(meta, indent=1) + "\n")
    print("wrote", out_dir, flush=True)


def kp_w_row(off, verts, weights, r):
    """One keypoint's weights as stored (float32), so the reference matches the asset."""
    return np.array(weights[off[r]:off[r + 1]], dtype=np.float32).astype(np.float64)


if __name__ == "__main__":
    main()
