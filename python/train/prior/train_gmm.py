"""Train the body-pose prior of `hsi fit prox`: an 8-component full-covariance Gaussian
mixture over the 21 non-root joint rotations (63-D axis-angle), SMPLify's GMM prior refit on
open motion clips because VPoser and the SMPL GMM are licence-gated.

Clips are retargeted onto the canonical skeleton by the project's own `hsi motion pack`.
The clips the PROX benchmark (`hsi bench prox`) draws its ground-truth poses from are held out
(see HELD_OUT); the model card reports the held-out log-likelihood.

  /path/to/venv/bin/python python/train/prior/train_gmm.py [--components 8] [--seed 0]

Needs numpy only. Writes assets/models/prior/gmm.json and model_card.json.
"""
import argparse, datetime, json, os, subprocess, sys, tempfile
import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "../../.."))
DATA = os.path.abspath(os.path.join(ROOT, "../shared/data/motions"))
BASE = f"{DATA}/mesh2motion/human-base-animations.glb"
ADDON = f"{DATA}/mesh2motion/human-addon-animations.glb"
# Held out: the benchmark's sitting, lying, standing and table-touching poses
# (crates/fitting/src/synth.rs, BENCH_CLIPS).
HELD_OUT = ["Sitting_Idle_Loop", "Sitting_Talking_Loop", "Sleeping", "Idle_Loop",
            "Idle_Talking_Loop", "PickUp_Table", "Interact"]
TRAIN = {
    BASE: ["Crouch_Fwd_Loop", "Crouch_Idle_Loop", "Dance_Loop", "Driving_Loop", "Fixing_Kneeling",
           "Idle", "Idle_Torch_Loop", "Jog_Fwd_Loop", "Jump_Land", "Jump_Loop", "Jump_Start",
           "Pistol_Idle_Loop", "Push_Loop", "Roll", "Sit", "Sitting_Enter", "Sitting_Exit",
           "Sprint_Loop", "Walk", "Walk_Formal_Loop", "Walk_Loop", "Sword_Idle", "Punch_Jab"],
    ADDON: ["Bow", "Confused", "Consume Item", "Crawl", "Greeting", "Idle Listening",
            "Kneeling Tired", "Meditate", "Pushup", "Reject", "Tired Hunched", "Victory",
            "Dance Reach Hip", "Throw Object"],
    f"{DATA}/cmu/113_15.bvh": None,
    f"{DATA}/cmu/143_10.bvh": None,
    f"{DATA}/deepmimic/humanoid3d_getup_faceup.txt": None,
    f"{DATA}/deepmimic/humanoid3d_getup_facedown.txt": None,
    f"{DATA}/deepmimic/humanoid3d_walk.txt": None,
}


def hsi(*args):
    exe = os.path.join(ROOT, "target/release/hsi")
    cmd = [exe] if os.path.exists(exe) else ["cargo", "run", "-q", "--release", "-p", "hsi-cli", "--"]
    return subprocess.run(cmd + list(args), check=True, capture_output=True, text=True).stdout


def clip_names(path):
    return [c["name"] for c in json.loads(hsi("motion", "info", path, "--json"))["clips"]]


def axis_angle(q):
    """(N, 4) xyzw unit quaternions -> (N, 3) rotation vectors (shortest arc)."""
    q = q * np.where(q[:, 3:4] < 0, -1.0, 1.0)
    s = np.linalg.norm(q[:, :3], axis=1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[:, 3:4])
    scale = np.where(s > 1e-8, angle / np.maximum(s, 1e-12), 2.0)
    return q[:, :3] * scale


def poses(files_clips, fps, groups=None):
    with tempfile.TemporaryDirectory() as tmp:
        out = []
        clip_id = 0
        for path, wanted in files_clips.items():
            names = wanted or clip_names(path)
            lib = os.path.join(tmp, "lib.json")
            hsi("motion", "pack", path, "--fps", str(fps), "-o", lib,
                "--clip", ",".join(f"c{i}={n}" for i, n in enumerate(names)))
            for clip in json.load(open(lib)):
                for p in clip["poses"]:
                    rot = np.array(p["rotations"], dtype=np.float64)[1:]
                    out.append(axis_angle(rot).reshape(-1))
                    if groups is not None:
                        groups.append(clip_id)
                clip_id += 1
        return np.array(out)


def log_gauss(X, mean, cov):
    L = np.linalg.cholesky(cov)
    z = np.linalg.solve(L, (X - mean).T)
    return -0.5 * (z * z).sum(0) - np.log(np.diag(L)).sum() - 0.5 * X.shape[1] * np.log(2 * np.pi)


def fit_gmm(X, k, seed, reg=1e-3, iters=300):
    rng = np.random.default_rng(seed)
    n, d = X.shape
    # k-means++ initialisation.
    centres = [X[rng.integers(n)]]
    for _ in range(1, k):
        d2 = np.min([((X - c) ** 2).sum(1) for c in centres], 0)
        centres.append(X[rng.choice(n, p=d2 / d2.sum())])
    means = np.array(centres)
    covs = np.array([np.cov(X.T) + reg * np.eye(d)] * k)
    weights = np.full(k, 1.0 / k)
    prev = -np.inf
    for it in range(iters):
        logp = np.stack([np.log(weights[c]) + log_gauss(X, means[c], covs[c]) for c in range(k)], 1)
        m = logp.max(1, keepdims=True)
        ll = (m[:, 0] + np.log(np.exp(logp - m).sum(1))).mean()
        r = np.exp(logp - m)
        r /= r.sum(1, keepdims=True)
        nk = r.sum(0) + 1e-9
        weights = nk / n
        means = (r.T @ X) / nk[:, None]
        for c in range(k):
            D = X - means[c]
            covs[c] = (r[:, c, None] * D).T @ D / nk[c] + reg * np.eye(d)
        if ll - prev < 1e-6:
            break
        prev = ll
    return weights, means, covs, ll, it + 1


def mixture_ll(X, w, mu, cov):
    logp = np.stack([np.log(w[c]) + log_gauss(X, mu[c], cov[c]) for c in range(len(w))], 1)
    m = logp.max(1, keepdims=True)
    return (m[:, 0] + np.log(np.exp(logp - m).sum(1))).mean()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--components", type=int, default=8)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--out", default=os.path.join(ROOT, "assets/models/prior"))
    args = ap.parse_args()
    groups = []
    X = poses(TRAIN, args.fps, groups)
    groups = np.array(groups)
    held = poses({BASE: [n for n in HELD_OUT if n != "Sleeping"], ADDON: ["Sleeping"]}, args.fps)
    print(f"{len(X)} training poses, {len(held)} held-out poses", flush=True)
    # Model selection on whole training clips held back (every 5th clip), never on HELD_OUT.
    val = groups % 5 == 2
    best = None
    for k in sorted({1, 2, 4, args.components}):
        for reg in (1e-3, 1e-2, 3e-2, 1e-1):
            fit = fit_gmm(X[~val], k, args.seed, reg)
            v = mixture_ll(X[val], *fit[:3])
            print(f"  k={k} reg={reg:g}: validation log-likelihood {v:.2f}", flush=True)
            if best is None or v > best[0]:
                best = (v, k, reg)
    _, k_best, reg_best = best
    print(f"chosen: {k_best} components, reg {reg_best:g}", flush=True)
    w, mu, cov, ll, iters = fit_gmm(X, k_best, args.seed, reg_best)
    held_ll = mixture_ll(held, w, mu, cov)
    one = fit_gmm(X, 1, args.seed)
    held_ll_one = mixture_ll(held, *one[:3])
    print(f"train mean log-likelihood {ll:.2f}, held-out {held_ll:.2f} "
          f"(one Gaussian: {held_ll_one:.2f}); {iters} EM iterations", flush=True)
    os.makedirs(args.out, exist_ok=True)
    json.dump({"format": "hsi-pose-gmm", "dim": 63,
               "joints": "canonical joints 1..21 (after the pelvis), axis-angle, parent-relative",
               "weights": w.tolist(), "means": mu.tolist(), "covariances": cov.tolist()},
              open(os.path.join(args.out, "gmm.json"), "w"))
    card = {
        "model": "max-mixture GMM body-pose prior (SMPLify's GMM prior form)",
        "components": int(k_best), "dim": 63, "covariance": f"full, +{reg_best:g} I",
        "selection": {"validation": "every 5th training clip", "validation_log_likelihood": round(float(best[0]), 3),
                      "grid": "components {1,2,4,K} x reg {1e-3,1e-2,3e-2,1e-1}"},
        "training": {"poses": int(len(X)), "fps": args.fps,
                     "clips": {os.path.relpath(k, DATA): v or "all" for k, v in TRAIN.items()}},
        "held_out": {"clips": HELD_OUT, "poses": int(len(held)),
                     "note": "the PROX benchmark draws its ground-truth poses from the first five "
                             "(assets/motions/samp_source.json: sit_idle, sit_talk, lie, idle, idle_talk); "
                             "PickUp_Table and Interact are kept out too"},
        "mean_log_likelihood": {"train": round(float(ll), 3), "held_out": round(float(held_ll), 3),
                                "held_out_single_gaussian": round(float(held_ll_one), 3)},
        "command": ("python/train/prior/train_gmm.py " + " ".join(sys.argv[1:])).strip(),
        "date": datetime.date.today().isoformat(),
        "seed": args.seed,
    }
    json.dump(card, open(os.path.join(args.out, "model_card.json"), "w"), indent=2)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
