"""Trajectory errors of the TUM RGB-D benchmark (Sturm et al., IROS 2012), pure numpy.

* Relative pose error (RPE, ``evaluate_rpe.py --fixed_delta``): for every estimated pose i,
  the pose j closest in time to ``t_i + delta`` (pairs whose j is the last pose are dropped,
  as in the benchmark); each side is matched to the nearest ground-truth pose, and the error
  is ``E = (G_i⁻¹ G_j)⁻¹ (P_i⁻¹ P_j)``. Translational RPE is ``|t(E)|`` [m per window],
  rotational is ``angle(E)`` [deg per window]; with ``delta = 1 s`` they read as m/s, deg/s.
* Absolute trajectory error (ATE, ``evaluate_ate.py``): estimated positions rigidly aligned to
  the associated ground-truth positions (Horn/Umeyama, no scale), RMSE of the residuals [m].

Poses are 4×4 camera-to-world transforms ``T_CW`` (any fixed world per trajectory).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drone_link.datasets.association import associate


@dataclass(frozen=True)
class RelativePoseError:
    """RPE statistics over ``count`` windows of ``delta`` (seconds or frames)."""

    trans_rmse: float
    trans_mean: float
    trans_max: float
    rot_rmse_deg: float
    rot_mean_deg: float
    count: int


def _closest(sorted_t: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Index of the value of ``sorted_t`` closest to each query (ties to the lower index)."""
    k = np.clip(np.searchsorted(sorted_t, query), 1, sorted_t.size - 1)
    left = sorted_t[k - 1]
    right = sorted_t[k]
    return np.where(np.abs(query - left) <= np.abs(right - query), k - 1, k)


def _invert_batch(T: np.ndarray) -> np.ndarray:
    """Inverses of rigid transforms (M, 4, 4)."""
    R_inv = np.transpose(T[:, :3, :3], (0, 2, 1))
    inv = np.zeros_like(T)
    inv[:, :3, :3] = R_inv
    inv[:, :3, 3] = -np.einsum("mab,mb->ma", R_inv, T[:, :3, 3])
    inv[:, 3, 3] = 1.0
    return inv


def relative_pose_error(
    t_est: np.ndarray,
    T_est: np.ndarray,
    t_gt: np.ndarray,
    T_gt: np.ndarray,
    delta: float = 1.0,
    delta_in_frames: bool = False,
) -> RelativePoseError | None:
    """Fixed-delta RPE of ``(t_est, T_est)`` against ``(t_gt, T_gt)``; None if no window fits.

    ``delta`` is in seconds, or in frames of the estimate when ``delta_in_frames``. Ground
    truth farther in time than twice its mean sampling interval is skipped, as in the
    benchmark.
    """
    order = np.argsort(t_est)
    t_est, T_est = t_est[order], T_est[order]
    order_gt = np.argsort(t_gt)
    t_gt, T_gt = t_gt[order_gt], T_gt[order_gt]
    n = t_est.size
    if n < 2 or t_gt.size < 2:
        return None
    i = np.arange(n)
    if delta_in_frames:
        j = i + int(delta)
        keep = j < n
    else:
        j = _closest(t_est, t_est + delta)
        keep = j < n - 1
    i, j = i[keep], j[keep]
    gi = _closest(t_gt, t_est[i])
    gj = _closest(t_gt, t_est[j])
    max_dt = 2.0 * (t_gt[-1] - t_gt[0]) / t_gt.size
    ok = (np.abs(t_gt[gi] - t_est[i]) <= max_dt) & (np.abs(t_gt[gj] - t_est[j]) <= max_dt)
    i, j, gi, gj = i[ok], j[ok], gi[ok], gj[ok]
    if i.size == 0:
        return None
    rel_gt = _invert_batch(T_gt[gi]) @ T_gt[gj]
    rel_est = _invert_batch(T_est[i]) @ T_est[j]
    E = _invert_batch(rel_gt) @ rel_est
    trans = np.linalg.norm(E[:, :3, 3], axis=1)
    cos = np.clip(0.5 * (np.trace(E[:, :3, :3], axis1=1, axis2=2) - 1.0), -1.0, 1.0)
    rot = np.degrees(np.arccos(cos))
    return RelativePoseError(
        trans_rmse=float(np.sqrt(np.mean(trans**2))),
        trans_mean=float(np.mean(trans)),
        trans_max=float(np.max(trans)),
        rot_rmse_deg=float(np.sqrt(np.mean(rot**2))),
        rot_mean_deg=float(np.mean(rot)),
        count=int(i.size),
    )


def align_rigid(p_est: np.ndarray, p_gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(R, t)`` minimising ``Σ |R p_est + t − p_gt|²`` (Umeyama 1991 without scale)."""
    mu_e = p_est.mean(axis=0)
    mu_g = p_gt.mean(axis=0)
    C = (p_gt - mu_g).T @ (p_est - mu_e)
    U, _, Vt = np.linalg.svd(C)
    S = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0.0:
        S[2, 2] = -1.0
    R = U @ S @ Vt
    return R, mu_g - R @ mu_e


def absolute_trajectory_error(
    t_est: np.ndarray,
    T_est: np.ndarray,
    t_gt: np.ndarray,
    T_gt: np.ndarray,
    max_difference: float = 0.02,
) -> tuple[float, int] | None:
    """``(ATE RMSE [m], pose count)`` after rigid alignment; None with fewer than 3 matches.

    Estimated and ground-truth poses are matched by the benchmark's greedy association
    (``|Δt| < max_difference`` [s]).
    """
    pairs = associate(t_est, t_gt, max_difference)
    if len(pairs) < 3:
        return None
    ie, ig = (np.array(x) for x in zip(*pairs, strict=True))
    p_est = T_est[ie, :3, 3]
    p_gt = T_gt[ig, :3, 3]
    R, t = align_rigid(p_est, p_gt)
    residual = p_est @ R.T + t - p_gt
    return float(np.sqrt(np.mean(np.sum(residual**2, axis=1)))), len(pairs)
