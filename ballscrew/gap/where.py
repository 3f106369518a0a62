"""Where the gap lies: residuals per observable, the displacement residual's shape, stage shares.

Residuals are measured minus model, z = residual / std.  The displacement residual of each test is
split into offset, slope (a stiffness error) and curvature by a least-squares quadratic in the
force [kN].  The stage substitution of docs/diagnosis.md runs the structural stage on the measured
temperatures: the share of the displacement gap (sum of z^2) that disappears lies in the thermal
stage, the rest in the structural stage.
"""

from __future__ import annotations

import numpy as np

from .measurements import Campaign


def sensor_rows(campaign: Campaign, T_model_C: np.ndarray) -> list[dict]:
    t = campaign.temperatures
    res = t.T_C - T_model_C
    return [
        {
            "test_id": str(t.test_id[i]),
            "sensor": str(t.sensor[i]),
            "component": str(t.component[i]),
            "x_mm": float(t.x_mm[i]),
            "measured_C": float(t.T_C[i]),
            "model_C": float(T_model_C[i]),
            "residual_K": float(res[i]),
            "z": float(res[i] / t.std_C[i]),
        }
        for i in range(len(t))
    ]


def load_step_rows(campaign: Campaign, u_model_um: np.ndarray) -> list[dict]:
    d = campaign.displacement
    res = d.displacement_um - u_model_um
    return [
        {
            "test_id": str(d.test_id[i]),
            "force_N": float(d.force_N[i]),
            "measured_um": float(d.displacement_um[i]),
            "model_um": float(u_model_um[i]),
            "residual_um": float(res[i]),
            "z": float(res[i] / d.std_um[i]),
        }
        for i in range(len(d))
    ]


def decompose(force_N: np.ndarray, residual_um: np.ndarray, std_um: np.ndarray) -> dict:
    """Weighted fit residual = a + b F + c F^2 (F in kN): offset a [um], slope b [um/kN], curvature c [um/kN^2].

    With fewer than three load steps the curvature is 0 (and with one, the slope too).
    """
    F = np.asarray(force_N, dtype=float) * 1e-3
    w = 1.0 / np.asarray(std_um, dtype=float)
    deg = min(2, len(np.unique(F)) - 1)
    A = np.vander(F, deg + 1, increasing=True)
    coef, *_ = np.linalg.lstsq(A * w[:, None], residual_um * w, rcond=None)
    coef = np.concatenate([coef, np.zeros(3 - len(coef))])
    return {"offset_um": float(coef[0]), "slope_um_per_kN": float(coef[1]), "curvature": float(coef[2])}


def decomposition_rows(campaign: Campaign, u_model_um: np.ndarray) -> list[dict]:
    d = campaign.displacement
    out = []
    for tid in campaign.test_ids:
        m = d.test_id == tid
        row = {"test_id": tid}
        row.update(decompose(d.force_N[m], d.displacement_um[m] - u_model_um[m], d.std_um[m]))
        out.append(row)
    return out


def stage_share(campaign: Campaign, u_model_um: np.ndarray, u_substituted_um: np.ndarray) -> dict:
    """Shares of the displacement gap (sum of z^2) carried by the thermal and the structural stage."""
    d = campaign.displacement
    s_model = float(np.sum(((d.displacement_um - u_model_um) / d.std_um) ** 2))
    s_sub = float(np.sum(((d.displacement_um - u_substituted_um) / d.std_um) ** 2))
    thermal = 0.0 if s_model <= 0 else float(np.clip((s_model - s_sub) / s_model, 0.0, 1.0))
    return {"thermal": thermal, "structural": 1.0 - thermal, "chi2_model": s_model, "chi2_measured_temperatures": s_sub}
