"""Estimator health: does the filter still agree with its observations, and is its covariance sane?

``health_report(sol)`` reads only the public fields of ``estimator.runner.Solution``:
``sol.innovations`` (per group: used / rejected / available flags and normalised innovations),
``sol.states["sigma"]`` (filter 1-sigma per epoch and state) and ``sol.filter_table`` / ``sol.table``
(the solution), and returns a JSON-able dict::

    {"verdict": "ok" | "suspect" | "failed", "reasons": [...],
     "observations": {group: {candidates, used, rejected, rejected_frac, nis_mean_sq, nis_rms,
                              nis_p95_abs, frac_abs_gt3}},
     "covariance": {epochs, states, nonfinite, nonpositive, positive_definite (diagonal check),
                    max_position_sigma_m},
     "solution": {nonfinite, max_speed_mps}}

Rules (``THRESHOLDS``): an observation group with at least ``min_candidates`` candidate components
is *suspect* when more than ``suspect_rejected_frac`` of them were rejected by the gate (or used only
because the gate was forced open after a long rejection: re-admitted, ``readmitted``), or when the
mean squared normalised innovation of the used ones (1 for a consistent filter) is above
``suspect_nis`` ; *failed* when more than ``failed_rejected_frac`` were rejected, or more than
``suspect_rejected_frac`` with at least one forced re-admission (which widened the filter's
covariance: the filter was wrong for longer than the gate allows), or the mean squared
normalised innovation is above ``failed_nis``. The solution fails when any sigma is non-finite or
not positive (the covariance diagonal of a positive-definite matrix), when the solution has
non-finite values, or when its speed exceeds ``max_speed_mps`` (no pig runs at 50 m/s).

The command line (``pigtwin estimate``) writes the report to ``estimate.json["health"]``, prints one
``pigtwin: warning: estimator health suspect: ...`` line for ``suspect`` and exits with
``EXIT_HEALTH_FAILED`` (4, after writing every output) for ``failed``.

An observation may pool its statistics into another group's (``Observation.health_group``: the
joint-length rows are the odometer's, so the wheel is judged over both) and may declare its gate a
classifier (``gate_is_classifier``: the straight-joint gate turns away the spans that hold a bend; its
rejections are not a health signal, its NIS is). ``observations`` in the report stays per group.
"""
from __future__ import annotations

import math

import numpy as np

EXIT_HEALTH_FAILED = 4

THRESHOLDS = {
    "min_candidates": 50,
    "suspect_rejected_frac": 0.05,
    "failed_rejected_frac": 0.30,
    "suspect_nis": 4.0,
    "failed_nis": 25.0,
    "max_speed_mps": 50.0,
}


def _group_stats(g: dict) -> dict:
    avail = np.asarray(g.get("available"), bool)
    used = np.asarray(g.get("used"), bool)
    rej = np.asarray(g.get("rejected"), bool)
    nis = np.asarray(g.get("nis"), float)
    n_av, n_used, n_rej = int(avail.sum()), int(used.sum()), int(rej.sum())
    ra = g.get("readmitted")
    n_ra = int(np.asarray(ra, bool).sum()) if ra is not None else 0
    z = nis[used] if nis.shape == used.shape else np.zeros(0)
    z = z[np.isfinite(z)]
    # a row used only because its gate was forced open (re-admission) counts as one the gate rejected
    out = {"candidates": n_av, "used": n_used, "rejected": n_rej, "readmitted": n_ra,
           "rejected_frac": ((n_rej + n_ra) / n_av) if n_av else 0.0}
    if len(z):
        out.update(nis_mean_sq=float(np.mean(z * z)), nis_rms=float(np.sqrt(np.mean(z * z))),
                   nis_p95_abs=float(np.percentile(np.abs(z), 95)), frac_abs_gt3=float(np.mean(np.abs(z) > 3.0)))
    else:
        out.update(nis_mean_sq=None, nis_rms=None, nis_p95_abs=None, frac_abs_gt3=None)
    return out


def _declarations() -> dict:
    """name -> (health_group, gate_is_classifier) of the registered observations."""
    try:
        from .observations import registry
    except ImportError:
        return {}
    return {o.name: (o.health_group, o.gate_is_classifier) for o in registry()}


def _pooled(obs: dict, decl: dict) -> dict:
    """The groups the rules judge: a group with a ``health_group`` pooled into that one (counts summed,
    mean squared NIS weighted by the used rows); the others as they are."""
    out = {k: dict(v) for k, v in obs.items() if not decl.get(k, (None, False))[0]}
    for k, v in obs.items():
        tgt = decl.get(k, (None, False))[0]
        if not tgt:
            continue
        if tgt not in out:
            out[tgt] = dict(v)
            continue
        a = out[tgt]
        ms = [(x["nis_mean_sq"], x["used"]) for x in (a, v) if x["nis_mean_sq"] is not None and x["used"]]
        n_av = a["candidates"] + v["candidates"]
        a.update(candidates=n_av, used=a["used"] + v["used"], rejected=a["rejected"] + v["rejected"],
                 readmitted=a["readmitted"] + v["readmitted"],
                 rejected_frac=((a["rejected"] + v["rejected"] + a["readmitted"] + v["readmitted"]) / n_av) if n_av else 0.0,
                 nis_mean_sq=(sum(m * u for m, u in ms) / sum(u for _m, u in ms)) if ms else None)
    return out


def health_report(sol, thresholds: dict | None = None) -> dict:
    """The health report of a ``Solution`` (see the module docstring)."""
    th = dict(THRESHOLDS, **(thresholds or {}))
    suspect: list[str] = []
    failed: list[str] = []
    obs = {}
    decl = _declarations()
    for name, g in (getattr(sol, "innovations", None) or {}).items():
        obs[name] = _group_stats(g)
    for name, st in _pooled(obs, decl).items():
        if st["candidates"] < th["min_candidates"]:
            continue
        rf = 0.0 if decl.get(name, (None, False))[1] else st["rejected_frac"]
        what = "rejected" + (f" or re-admitted ({st['readmitted']} forced)" if st["readmitted"] else "")
        # a forced re-admission widens the covariance because the filter was wrong for longer than the
        # gate allows (estimator.stages.readmit_inflate); with rejections above the suspect level the
        # filter spent a significant part of the run disagreeing with the sensor: the estimate went wrong
        forced = st["readmitted"] > 0 and rf > th["suspect_rejected_frac"]
        if rf > th["failed_rejected_frac"] or forced:
            failed.append(f"{name}: {100 * rf:.0f} % of {st['candidates']} updates {what}")
        elif rf > th["suspect_rejected_frac"]:
            suspect.append(f"{name}: {100 * rf:.0f} % of {st['candidates']} updates {what}")
        m = st["nis_mean_sq"]
        if m is not None:
            if m > th["failed_nis"]:
                failed.append(f"{name}: mean squared normalised innovation {m:.3g} (1 when consistent)")
            elif m > th["suspect_nis"]:
                suspect.append(f"{name}: mean squared normalised innovation {m:.3g} (1 when consistent)")
    # covariance: the filter's 1-sigma of every state at every epoch
    cov = {}
    states = getattr(sol, "states", None) or {}
    sig = states.get("sigma")
    if sig is not None:
        s = np.asarray(sig, float)
        nonfinite = int(np.count_nonzero(~np.isfinite(s)))
        nonpos = int(np.count_nonzero(np.isfinite(s) & (s <= 0)))
        cov = {"epochs": int(s.shape[0]), "states": int(s.shape[1]) if s.ndim > 1 else 1,
               "nonfinite": nonfinite, "nonpositive": nonpos, "positive_definite": nonfinite == 0 and nonpos == 0}
        if nonfinite:
            failed.append(f"covariance: {nonfinite} non-finite sigma values")
        if nonpos:
            failed.append(f"covariance: {nonpos} sigma values <= 0 (not positive definite)")
    tab = getattr(sol, "table", None) or getattr(sol, "filter_table", None) or {}
    soln = {}
    if tab:
        nf = sum(int(np.count_nonzero(~np.isfinite(np.asarray(v, float)))) for v in tab.values()
                 if np.asarray(v).dtype.kind == "f")
        soln["nonfinite"] = nf
        if nf:
            failed.append(f"solution: {nf} non-finite values")
        if all(k in tab for k in ("vel_e_mps", "vel_n_mps", "vel_u_mps")):
            sp = np.sqrt(np.asarray(tab["vel_e_mps"]) ** 2 + np.asarray(tab["vel_n_mps"]) ** 2
                         + np.asarray(tab["vel_u_mps"]) ** 2)
            vmax = float(np.nanmax(sp)) if len(sp) else 0.0
            soln["max_speed_mps"] = vmax
            if not vmax <= th["max_speed_mps"]:
                failed.append(f"solution: speed reaches {vmax:.3g} m/s (> {th['max_speed_mps']:g} m/s)")
        if all(k in tab for k in ("sigma_e_m", "sigma_n_m")):
            ps = np.hypot(np.asarray(tab["sigma_e_m"]), np.asarray(tab["sigma_n_m"]))
            cov["max_position_sigma_m"] = float(np.nanmax(ps)) if len(ps) else None
    verdict = "failed" if failed else "suspect" if suspect else "ok"
    return {"verdict": verdict, "reasons": failed + suspect, "observations": obs, "covariance": cov,
            "solution": soln, "thresholds": th}


def one_line(rep: dict) -> str:
    """The health verdict and its reasons on one line."""
    r = "; ".join(rep.get("reasons") or []) or "all checks passed"
    return f"estimator health {rep['verdict']}: {r}"


