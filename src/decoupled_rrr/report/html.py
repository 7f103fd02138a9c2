"""``report.html``: the run rendered with Jinja2 from ``templates/report.html.j2``.

The template holds the page and its prose; this module gives it the run's values: numbers are
formatted by the filters of :mod:`.text` (rounded for reading; summary.json keeps every digit),
tables arrive as rows of strings, and every value is escaped by the template engine
(autoescape). Figures are inline SVG (:func:`decoupled_rrr.figures.svg.inline_svg`), the player
is a JSON data block and a small script allowed by its hash (:mod:`.player`).
"""

from __future__ import annotations

import datetime as _dt
import math
import platform
from functools import cache

import jinja2
import markupsafe
import numpy as np

from ..dynamics import reduced_parameters
from ..paper import PAPER_CITATION, PAPER_S_COEFFICIENTS, PAPER_SINGULAR_DEG
from .player import player_data, player_json, player_script, script_hash
from .real_robot import CONTROLLERS
from .summary import design_dict, robot_poses
from .text import FILTERS, deg, fix, num, nums, pct

__all__ = ["render_html"]

_UNITS = {
    "R": "m",
    "L1": "m",
    "L2": "m",
    "xO2": "m",
    "xO3": "m",
    "yO3": "m",
    "m1": "kg",
    "m2": "kg",
    "I1": "kg\u00a0m²",
    "I2": "kg\u00a0m²",
    "r1": "–",
    "r2": "–",
    "mp": "kg",
    "Ip": "kg\u00a0m²",
    "rp": "–",
    "working": "sign",
}
_MEANING = {
    "R": "platform length |C B₃|",
    "L1": "proximal links |O_i A_i|",
    "L2": "distal links |A_i B_i|",
    "xO2": "O₂ = (x_O2, 0)",
    "xO3": "O₃ = (x_O3, y_O3)",
    "yO3": "O₃ = (x_O3, y_O3)",
    "m1": "masses of links O_i A_i",
    "m2": "masses of links A_i B_i",
    "I1": "inertias of links O_i A_i about their centres of mass",
    "I2": "inertias of links A_i B_i about their centres of mass",
    "r1": "centre of mass O_i S_1i = r1 L1",
    "r2": "centre of mass A_i S_2i = r2 L2",
    "mp": "platform mass",
    "Ip": "platform inertia about C",
    "rp": "platform centre of mass C S_p = rp R",
    "working": "working modes of legs 1-3 (+1: A_i left of O_i→B_i)",
}
_SUB = "₁₂₃"


@cache
def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("decoupled_rrr.report", "templates"),
        autoescape=True,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters.update(FILTERS)
    return env


# ------------------------------------------------------------------------------------------------
# Table rows of each section (strings; the template escapes them)
# ------------------------------------------------------------------------------------------------
def _design_rows(run) -> tuple[list, list]:
    rows = []
    for name, value in design_dict(run.design).items():
        v = (
            ", ".join(
                f"{x:+d}".replace("-", "−") if isinstance(x, int) and not isinstance(x, bool) else num(x, 4)
                for x in value
            )
            if isinstance(value, tuple)
            else num(value, 4)
        )
        rows.append((name, v, _UNITS.get(name, ""), _MEANING.get(name, "")))
    p = reduced_parameters(run.design)
    kgm, kgm2 = "kg\u00a0m", "kg\u00a0m²"
    red = [
        ("I_r1i = J_i (inertia seen by actuator i)", ", ".join(num(v) for v in p.J), kgm2),
        ("I_r2i = K_i (coupling of q̇_1i with v_C)", ", ".join(num(v) for v in p.K), kgm),
        ("m_rp", num(p.m_rp), "kg"),
        ("I_rp", num(p.I_rp), kgm2),
        ("I_r3", num(p.I_r3), kgm2),
        ("I_r4", num(p.I_r4), kgm),
    ]
    return rows, red


def _singularity_rows(run) -> list:
    s = run.sing
    rows = []
    for k in range(len(s.phi)):
        times = [
            fix(run.plans[key].singular_times[k], 3) if k < len(run.plans[key].singular_times) else "–"
            for key in ("case1", "case2", "optimal")
        ]
        rows.append(
            (
                f"φ_s{k + 1}",
                fix(np.degrees(s.phi[k]), 2),
                fix(np.degrees(s.q13[k]), 2),
                "C between A₃ and B₃" if s.extended[k] else "B₃ between C and A₃",
                *times,
            )
        )
    return rows


def _paper_rows(pc: dict) -> dict:
    """The tables of the paper section, from ``summary["paper_comparison"]``."""
    sa, co = pc["singular_angles"], pc["coefficients"]
    g6 = lambda v: num(v, 6)  # noqa: E731  (the comparison keeps six digits)
    angles = []
    for k in range(2):

        def pick(key, k=k):
            return g6(sa[key][k]) if k < len(sa[key]) else "–"

        angles.append(
            (
                f"phi_s{k + 1}_deg",
                num(PAPER_SINGULAR_DEG[k], 4),
                pick("model_phi_deg"),
                pick("model_q13_deg_0_360"),
                pick("implied_by_printed_coefficients_deg"),
            )
        )
    printed, ours, rel = co["printed"], co["ours"], co["relative_difference"]
    coefficients = []
    for k in range(min(3, len(ours))):
        for n in range(8):
            if printed[k][n] == 0 and abs(ours[k][n]) < 1e-9:
                continue
            r = rel[k][n] if rel is not None else None
            coefficients.append(
                (
                    f"s{_SUB[k] if k < 3 else k + 1}",
                    f"(t − t_f{k})^{n}" if k else f"t^{n}",
                    num(printed[k][n], 8),
                    num(ours[k][n], 8),
                    "–" if r is None else pct(r),
                )
            )
    ends = []
    for e in co["end_values"]:
        if e["ours"] is None:
            continue
        for d, name in enumerate(["s(t_end)", "s′(t_end) (1/s)", "s″(t_end) (1/s²)", "s‴(t_end) (1/s³)"]):
            ends.append((f"s{_SUB[e['segment'] - 1]}", name, fix(e["printed"][d], 4), fix(e["ours"][d], 4)))
    tc = pc["tau12_claim"]
    far = tc["case1_peak_tau_away_from_singularities"]
    claim = [
        (
            f"peak |τ{_SUB[i]}| (N m)",
            "0" if i < 2 else "(Fig. 2)",
            num(tc["case2_peak_tau"][i]),
            num(far[i]) if far else "–",
        )
        for i in range(3)
    ]
    pole = [
        (fix(p["t_s"], 4), fix(1e3 * s["dt"], 3), num(s["tau3"]), num(s["product"]))
        for p in pc["case1_pole"]
        for s in p["samples"]
    ]
    pole_c = [(fix(p["t_s"], 4), nums(p["pole_coefficient_Nms"])) for p in pc["case1_pole"]]
    return {
        "angles": angles,
        "coefficients": coefficients,
        "ends": ends,
        "claim": claim,
        "pole": pole,
        "pole_c": pole_c,
    }


def _optimal_rows(run) -> list:
    c2, opt = run.plans["case2"], run.plans["optimal"]
    s = run.summary["optimised_vs_case2"]
    rows = [(f"peak |τ{_SUB[i]}| (N m)", num(c2.peak_tau[i]), num(opt.peak_tau[i])) for i in range(3)]
    rows.append(("peak |τ| (N m)", num(s["peak_tau_case2"]), num(s["peak_tau_optimal"])))
    rows.append(
        (
            "crossing instants (s)",
            ", ".join(fix(t, 3) for t in c2.singular_times),
            ", ".join(fix(t, 3) for t in opt.singular_times),
        )
    )
    rows.append(
        (
            "|φ̇| at the crossings (rad/s)",
            ", ".join(num(v) for v in c2.crossing_speeds),
            ", ".join(num(v) for v in opt.crossing_speeds),
        )
    )
    rows.append(("planning time (s)", num(c2.planning_seconds, 2), num(opt.planning_seconds, 2)))
    return rows


def _simulation_rows(sim: dict) -> list:
    return [
        (
            r["description"],
            "yes" if r["crossings_made"] else "no",
            num(r["peak_phi_error_deg"], 2),
            num(r["peak_closure_error"], 2),
            r["outcome_text"],
        )
        for r in sim["runs"].values()
    ]


def _robustness_rows(rb: dict) -> list:
    if not rb.get("ran"):
        return []
    names = dict(CONTROLLERS)
    label = {"case2": "Case 2", "optimal": "optimised"}
    rows = []
    for key, entry in rb["plans"].items():
        slow = min(entry["crossing_speeds"]) if entry["crossing_speeds"] else math.nan
        for kind, c in entry["controllers"].items():
            e1, e2 = c["peak_phi_error_median"], c["final_phi_error_median"]
            rows.append(
                (
                    f"{label.get(key, key)} ({num(slow, 2)} rad/s)",
                    names.get(kind, kind),
                    f"{c['successes']} of {c['runs']}",
                    "–" if e1 is None else num(math.degrees(e1), 2),
                    "–" if e2 is None else num(math.degrees(e2), 2),
                )
            )
    return rows


def _fivebar_rows(fb: dict) -> list:
    """The crossing table of the five-bar section, from ``summary["fivebar_crossing"]``."""
    if not fb.get("ran"):
        return []
    speed_unit = {"five-bar": "m/s", "leg 3": "rad/s"}
    res_unit = {"five-bar": "N", "leg 3": "N\u00a0m"}
    return [
        (
            c["kind"],
            fix(c["time"], 4),
            f"{num(c['pose'][0], 4)}, {num(c['pose'][1], 4)}",
            fix(math.degrees(c["pose"][2]), 2),
            ", ".join(num(v, 4) for v in c["t_s"]),
            f"{num(c['speed'], 4)} {speed_unit.get(c['kind'], '')}",
            f"{num(c['residual'], 2, zero=0.0)} {res_unit.get(c['kind'], '')}",
            " → ".join(f"{m:+d}".replace("-", "−") for m in c["modes"]),
        )
        for c in fb["crossings"]
    ]


def _findings(run) -> dict:
    """The numbers of the three findings at the top of the page."""
    c2, opt, s = run.plans["case2"], run.plans["optimal"], run.sing
    k = int(np.argmax(c2.peak_tau))
    return {
        "phi": [deg(np.degrees(v), 1) for v in s.phi],
        "q13": [deg(np.degrees(v), 2) for v in s.q13],
        "q13_mod": [deg(np.mod(np.degrees(v), 360.0), 1) for v in s.q13],
        "printed": [deg(v, 0) for v in PAPER_SINGULAR_DEG],
        "peak_actuator": k + 1,
        "c2_peak": num(c2.peak_tau[k]),
        "c2_peaks": [num(v) for v in c2.peak_tau],
        "opt_peak": num(opt.peak_tau.max()),
        "saving": pct(run.summary["optimised_vs_case2"]["reduction"]),
        "c1_times": ", ".join(fix(t, 3) for t in run.plans["case1"].singular_times) + " s",
        "sim": _sim_sentence(run.summary["simulation"]),
    }


def _sim_sentence(sim: dict) -> str:
    """The simulation's verdict in one short sentence (the section's own verdict gives the numbers)."""
    if not sim["ran"]:
        return ""
    r = sim["runs"]
    good = [
        name
        for key, name in (("case2_feedforward", "Case 2"), ("optimal_feedforward", "the optimised plan"))
        if r[key]["crossings_made"]
    ]
    out = (
        "In MuJoCo, "
        + " and ".join(good)
        + (" cross" if len(good) > 1 else " crosses")
        + " both singularities on the planned torques alone"
        if good
        else "In MuJoCo, neither Case 2 nor the optimised plan tracks its plan on the planned torques alone"
    )
    c1 = r["case1_clipped"]
    lost = c1["details"].get("time_phi_error_exceeded")
    if not c1["crossings_made"]:
        out += (
            "; Case 1 (Eq. 8, one polynomial blind to the singularities), its torques clipped at ten times "
            "Case 2's peak, loses the motion" + (f" at t = {fix(lost, 2)} s" if lost else "")
        )
    return out + " (section 6)."


def _svg(run, stem: str) -> markupsafe.Markup:
    return markupsafe.Markup(run.inline[stem])  # noqa: S704  (our own SVG, made by figures.svg.inline_svg)


def render_html(run) -> str:
    """The self-contained report (a string): inline SVG figures, the player, inline CSS, no external
    reference."""
    sim, rb = run.summary["simulation"], run.summary["robustness"]
    design_rows, reduced_rows = _design_rows(run)
    script = player_script()
    data = player_data(run.plans)
    return (
        _environment()
        .get_template("report.html.j2")
        .render(
            run=run,
            c1=run.plans["case1"],
            c2=run.plans["case2"],
            opt=run.plans["optimal"],
            s=run.summary,
            sim=sim,
            rb=rb,
            pc=run.summary["paper_comparison"],
            fr=run.fullrot,
            anim=run.animation,
            f=_findings(run),
            svg=lambda stem: _svg(run, stem),
            has_figure=lambda stem: stem in run.inline,
            citation=PAPER_CITATION,
            printed_deg=PAPER_SINGULAR_DEG,
            printed_s=PAPER_S_COEFFICIENTS,
            when=_dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC"),
            python=platform.python_version(),
            source=run.design.source
            or "built-in: the paper's Section 3.2 (parameters from Chablat et al., ARK 2012)",
            design_rows=design_rows,
            reduced_rows=reduced_rows,
            singularity_rows=_singularity_rows(run),
            robots=[(stem, title) for stem, title, _ in robot_poses(run)],
            paper=_paper_rows(run.summary["paper_comparison"]),
            optimal_rows=_optimal_rows(run),
            simulation_rows=_simulation_rows(sim) if sim["ran"] else [],
            robustness_rows=_robustness_rows(rb),
            fb=run.summary["fivebar_crossing"],
            fivebar_rows=_fivebar_rows(run.summary["fivebar_crossing"]),
            timing_rows=[(k, num(v, 2)) for k, v in run.timings.items()],
            player_json=markupsafe.Markup(player_json(data)),
            player_script=markupsafe.Markup(script),  # noqa: S704
            script_hash=script_hash(script),
            player_plans=[(p["key"], p["label"]) for p in data["plans"]],
        )
    )
