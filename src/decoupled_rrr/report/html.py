"""``report.html``: the run rendered with Jinja2 from ``templates/report.html.j2``.

The template holds the page and its prose; this module gives it the run's values: numbers are
formatted by the ``fmt`` and ``fmts`` filters, tables arrive as rows of strings, and every value
is escaped by the template engine (autoescape). Images are embedded as data: URIs.
"""

from __future__ import annotations

import base64
import datetime as _dt
import math
import platform
from functools import cache
from pathlib import Path

import jinja2
import numpy as np

from ..dynamics import reduced_parameters
from ..paper import PAPER_CITATION, PAPER_S_COEFFICIENTS, PAPER_SINGULAR_DEG
from .summary import design_dict, robot_poses

__all__ = ["render_html"]

_UNITS = {"R": "m", "L1": "m", "L2": "m", "xO2": "m", "xO3": "m", "yO3": "m", "m1": "kg", "m2": "kg",
          "I1": "kg m²", "I2": "kg m²", "r1": "–", "r2": "–", "mp": "kg", "Ip": "kg m²", "rp": "–",
          "working": "sign"}
_MEANING = {
    "R": "platform length |C B₃|", "L1": "proximal links |O_i A_i|", "L2": "distal links |A_i B_i|",
    "xO2": "O₂ = (x_O2, 0)", "xO3": "O₃ = (x_O3, y_O3)", "yO3": "O₃ = (x_O3, y_O3)",
    "m1": "masses of links O_i A_i", "m2": "masses of links A_i B_i",
    "I1": "inertias of links O_i A_i about their centres of mass", "I2": "inertias of links A_i B_i about their centres of mass",
    "r1": "centre of mass O_i S_1i = r1 L1", "r2": "centre of mass A_i S_2i = r2 L2", "mp": "platform mass",
    "Ip": "platform inertia about C", "rp": "platform centre of mass C S_p = rp R",
    "working": "working modes of legs 1-3 (+1: A_i left of O_i→B_i)",
}


def _fmt(x, digits: int = 4) -> str:
    if x is None:
        return "–"
    if isinstance(x, (bool, np.bool_)):
        return "yes" if x else "no"
    x = float(x)
    if not math.isfinite(x):
        return "∞" if x > 0 else ("−∞" if x < 0 else "NaN")
    return f"{x:.{digits}g}"


def _fmts(values, digits: int = 4, unit: str = "") -> str:
    """Formatted values joined by ", ", each followed by ``unit``."""
    return ", ".join(_fmt(v, digits) + unit for v in values)


def _data_uri(path: Path) -> str:
    mime = {".png": "image/png", ".gif": "image/gif", ".mp4": "video/mp4", ".svg": "image/svg+xml"}[path.suffix]
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


@cache
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(loader=jinja2.PackageLoader("decoupled_rrr.report", "templates"), autoescape=True,
                             undefined=jinja2.StrictUndefined, trim_blocks=True, lstrip_blocks=True,
                             keep_trailing_newline=True)
    env.filters.update(fmt=_fmt, fmts=_fmts)
    return env


# ------------------------------------------------------------------------------------------------
# Table rows of each section (strings; the template escapes them)
# ------------------------------------------------------------------------------------------------
def _design_rows(run) -> tuple[list, list]:
    rows = []
    for name, value in design_dict(run.design).items():
        v = ", ".join(_fmt(x, 6) if not isinstance(x, int) or isinstance(x, bool) else f"{x:+d}" for x in value) \
            if isinstance(value, tuple) else _fmt(value, 6)
        rows.append((name, v, _UNITS.get(name, ""), _MEANING.get(name, "")))
    p = reduced_parameters(run.design)
    red = [("I_r1i = J_i (inertia seen by actuator i)", _fmts(p.J), "kg m²"),
           ("I_r2i = K_i (coupling of q̇_1i with v_C)", _fmts(p.K), "kg m"),
           ("m_rp", _fmt(p.m_rp), "kg"), ("I_rp", _fmt(p.I_rp), "kg m²"), ("I_r3", _fmt(p.I_r3), "kg m²"),
           ("I_r4", _fmt(p.I_r4), "kg m")]
    return rows, red


def _singularity_rows(run) -> list:
    s = run.sing
    rows = []
    for k in range(len(s.phi)):
        times = []
        for key in ("case1", "case2", "optimal"):
            ts = run.plans[key].singular_times
            times.append(_fmt(ts[k], 4) if k < len(ts) else "–")
        rows.append((f"φ_s{k + 1}", _fmt(np.degrees(s.phi[k]), 6), _fmt(np.degrees(s.q13[k]), 6),
                     "C between A₃ and B₃" if s.extended[k] else "B₃ between C and A₃", *times))
    return rows


def _paper_rows(pc: dict) -> dict:
    """The tables of section 3, from ``summary["paper_comparison"]``."""
    sa, co = pc["singular_angles"], pc["coefficients"]
    angles = []
    for k in range(2):
        angles.append((f"φ_s{k + 1} (deg)", _fmt(PAPER_SINGULAR_DEG[k], 4),
                       _fmt(sa["model_phi_deg"][k], 6) if k < len(sa["model_phi_deg"]) else "–",
                       _fmt(sa["model_q13_deg_0_360"][k], 6) if k < len(sa["model_q13_deg_0_360"]) else "–",
                       _fmt(sa["implied_by_printed_coefficients_deg"][k], 6)))
    printed, ours, rel = co["printed"], co["ours"], co["relative_difference"]
    coefficients = []
    for k in range(min(3, len(ours))):
        for n in range(8):
            if printed[k][n] == 0 and abs(ours[k][n]) < 1e-9:
                continue
            r = rel[k][n] if rel is not None else None
            coefficients.append((f"s{k + 1}", f"(t − t_{k})^{n}" if k else f"t^{n}", _fmt(printed[k][n], 8),
                                 _fmt(ours[k][n], 8), "–" if r is None else f"{100 * r:+.3f} %"))
    ends = []
    for e in co["end_values"]:
        if e["ours"] is None:
            continue
        for d, name in enumerate(["s(t_end)", "s′(t_end) (1/s)", "s″(t_end) (1/s²)", "s‴(t_end) (1/s³)"]):
            ends.append((f"s{e['segment']}", name, _fmt(e["printed"][d], 6), _fmt(e["ours"][d], 6)))
    tc = pc["tau12_claim"]
    far = tc["case1_peak_tau_away_from_singularities"]
    claim = [(f"peak |τ{'₁₂₃'[i]}| (N m)", "0" if i < 2 else "(Fig. 2)", _fmt(tc["case2_peak_tau"][i]),
              _fmt(far[i]) if far else "–") for i in range(3)]
    pole = [(_fmt(p["t_s"], 6), f"{1e3 * s['dt']:+.3g}", _fmt(s["tau3"]), _fmt(s["product"], 4))
            for p in pc["case1_pole"] for s in p["samples"]]
    return {"angles": angles, "coefficients": coefficients, "ends": ends, "claim": claim, "pole": pole}


def _optimal_rows(run) -> tuple[list, str]:
    c2, opt = run.plans["case2"], run.plans["optimal"]
    o = opt.optimiser
    s = run.summary["optimised_vs_case2"]
    rows = [(f"peak |τ{i + 1}| (N m)", _fmt(c2.peak_tau[i]), _fmt(opt.peak_tau[i])) for i in range(3)]
    rows.append(("peak |τ| over all actuators (N m)", _fmt(s["peak_tau_case2"]), _fmt(s["peak_tau_optimal"])))
    rows.append(("crossing instants (s)", _fmts(c2.singular_times, 4), _fmts(opt.singular_times, 4)))
    rates = o.get("crossing_rates")
    rows.append(("crossing velocity rates (1/s)", _fmts([c2.spec.crossing_rate] * len(c2.singular_times), 4),
                 _fmts(rates, 4) if rates else "–"))
    rows.append(("planning time (s)", _fmt(c2.planning_seconds, 3), _fmt(opt.planning_seconds, 3)))
    extra = ", ".join(f"{k} = {_fmt(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v}"
                      for k, v in o.items() if k not in ("crossing_rates", "crossing_times") and not isinstance(v, (list, dict)))
    return rows, extra


def _simulation_rows(sim: dict) -> list:
    return [(r["description"], "yes" if r["crossings_made"] else "no", _fmt(r["peak_phi_error_deg"]),
             _fmt(r["peak_closure_error"], 3), r["outcome"]) for r in sim["runs"].values()]


def render_html(run) -> str:
    """The self-contained report (a string): every image a data: URI, inline CSS, no external reference."""
    sim = run.summary["simulation"]
    design_rows, reduced_rows = _design_rows(run)
    optimal_rows, optimiser = _optimal_rows(run)
    return _environment().get_template("report.html.j2").render(
        run=run, c1=run.plans["case1"], c2=run.plans["case2"], s=run.summary, sim=sim,
        pc=run.summary["paper_comparison"], fr=run.fullrot, anim=run.animation,
        png=lambda stem: _data_uri(run.folder / f"{stem}.png"), data_uri=_data_uri,
        citation=PAPER_CITATION, printed_deg=PAPER_SINGULAR_DEG, printed_s=PAPER_S_COEFFICIENTS,
        when=_dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), python=platform.python_version(),
        source=run.design.source or "built-in: the paper's Section 3.2 (parameters from Chablat et al., ARK 2012)",
        design_rows=design_rows, reduced_rows=reduced_rows, singularity_rows=_singularity_rows(run),
        robots=[(stem, title) for stem, title, _ in robot_poses(run)],
        paper=_paper_rows(run.summary["paper_comparison"]), optimal_rows=optimal_rows, optimiser=optimiser,
        simulation_rows=_simulation_rows(sim) if sim["ran"] else [],
        timing_rows=[(k, _fmt(v, 3)) for k, v in run.timings.items()],
    )
