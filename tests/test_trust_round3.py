"""Trust, round three (issue 20): three leftovers of the last audit, each reproduced first.

1. ``show`` replaced any ``.png``/``.svg`` of a plan or simulation folder (a user's ``fig_x.png``, a
   file of the same name as its default) in silence; it now replaces only the figures it wrote.
2. ``robustness --calibrate`` at a control rate too slow for the calibration was refused only after
   the calibration had run (about 35 s); it is now refused before any calibration or run.
3. The direct geometry of a robot from its file, continued along a motion, could converge in
   silence to another solution of the same assembly mode (det Phi_p of the same sign) on a cuspidal
   robot; a step much larger than the motion's rate predicts is now refined, or refused.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from test_trust_cli import cli, one_line

matplotlib.use("Agg")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


# ---- 1. show replaces only its own figures --------------------------------------------------------
@pytest.fixture(scope="module")
def foreign_png(tmp_path_factory):
    """A PNG that ``show`` did not write (matplotlib's own default metadata), as bytes."""
    import matplotlib.pyplot as plt

    path = tmp_path_factory.mktemp("png") / "fig.png"
    fig = plt.figure(figsize=(1, 1))
    fig.savefig(path, dpi=20)
    plt.close(fig)
    return path.read_bytes()


@pytest.mark.parametrize("name, output", [("fig_x.png", True), ("fig_x.svg", True), ("plan.png", False)])
def test_show_refuses_to_replace_a_file_it_did_not_write(case2_folder, tmp_path, foreign_png, name, output):
    # audit: `show case2 --output case2/fig_x.png` replaced the user's own figure, exit 0; and
    # `show case2` replaced a user's plan.png (show's default name) in the same way
    folder = tmp_path / "case2"
    shutil.copytree(case2_folder, folder)
    mine = folder / name
    mine.write_bytes(foreign_png if name.endswith(".png") else b'<svg xmlns="http://www.w3.org/2000/svg"/>')
    before = sorted((p.name, p.read_bytes()) for p in folder.iterdir())
    code, out, err = cli("show", folder, *(["--output", mine] if output else []), "--dpi", 20)
    line = one_line(err, "show")
    assert code == 2 and f"{mine}" in line and "was not written by decoupled-rrr show" in line, (code, err)
    assert "--force" in line
    assert sorted((p.name, p.read_bytes()) for p in folder.iterdir()) == before  # nothing changed

    if not output:  # --force replaces it (once: a figure costs a second)
        code, out, err = cli("show", folder, "--dpi", 20, "--force")
        assert code == 0 and mine.read_bytes() != foreign_png, err


def test_show_replaces_its_own_figure_and_marks_it(case2_folder, tmp_path):
    from decoupled_rrr.cli.show import MARK, shows_figure

    folder = tmp_path / "case2"
    shutil.copytree(case2_folder, folder)
    written = []
    for out, dpi in ((folder / "plan.png", 20), (folder / "plan.png", 30), (folder / "plan.svg", 20)):
        code, _, err = cli("show", folder, "--output", out, "--dpi", dpi)  # the second replaces the first
        assert code == 0, err
        assert shows_figure(out) and MARK.encode() in out.read_bytes()[:8192]
        written.append(out.read_bytes())
        copy = tmp_path / f"copy{out.suffix}"
        copy.write_bytes(written[-1].replace(MARK.encode(), b"another program"))
        assert not shows_figure(copy)
    assert written[0] != written[1]  # the second run's dpi: it was replaced


# ---- 2. robustness --calibrate refuses a rate too slow for the calibration before calibrating -----
def test_a_rate_too_slow_for_the_calibration_is_refused_before_it(case2_folder, tmp_path, monkeypatch):
    # audit: `robustness --calibrate` at conditions.rate_hz = 10 ran the calibration (about 35 s),
    # then stopped on "the identified R is 20 mm or more from the nominal design's (the readings
    # are too noisy ...)", a message that blames the noise
    import decoupled_rrr.robustness.task as task
    import decoupled_rrr.simulation.calibration as calibration

    calls = []
    for module, name in ((task, "calibrate_block"), (calibration, "calibrate"), (task, "_calibrated")):
        monkeypatch.setattr(module, name, lambda *a, name=name, **k: calls.append(name))
    text = (EXAMPLES / "robustness_calibration.toml").read_text()
    text = text.replace("rate_hz = 1000.0", "rate_hz = 10.0").replace("seeds = 300", "seeds = 1")
    spec = tmp_path / "calibrate10.toml"
    spec.write_text(text.split('[[controllers]]\nkind = "computed_torque"')[0])  # joint PD only
    out = tmp_path / "study"
    code, _, err = cli(
        "robustness", "--plan", case2_folder, "--spec", spec, "--output", out, "--calibrate",
        "--scheduler", "synchronous", "--quiet",
    )  # fmt: skip
    assert code == 2 and calls == [] and not out.exists(), (code, calls, err)  # main: calls, exit 0
    line = one_line(err, "robustness")
    from decoupled_rrr.simulation.calibration import MIN_RATE

    # below the rate its identification was measured worse than the nominal model (300 Hz)
    assert f"{spec}: conditions.rate_hz = 10 Hz is too slow for the calibration (--calibrate)" in line
    assert f"give conditions.rate_hz >= {MIN_RATE:g} Hz" in line and MIN_RATE == 300.0


# ---- 3. the direct geometry along a motion follows it, not another assembly of the same mode ------
@pytest.fixture(scope="module")
def turn_of_the_motors():
    """The symmetric 3-RRR (cuspidal: several assemblies share a sign of det Phi_p) driven from home
    by the actuated step d = (1.06, 0.07, 1.33) rad, and the motion's q continued on 400 substeps,
    each from the one before (seeds per sample: no continuation of the assembler's own)."""
    from decoupled_rrr.robots import load_robot

    robot = load_robot(EXAMPLES / "robots" / "symmetric_3rrr.toml")
    home, act = robot.model.home_q, robot.model.tree.actuated
    d = np.array([1.06, 0.07, 1.33])
    q, walked = home, [home]
    for s in np.linspace(0.0, 1.0, 401)[1:]:
        q, _ = robot.direct_geometry(home[act] + s * d, near=q)
        walked.append(q)
    return robot, home[act], d, np.array(walked)


def _angle(a):
    return np.angle(np.exp(1j * a))


def _seeds_newton(robot, qa0, d):
    """Newton from the home seed at the two samples qa0, qa0 + d (the assembler's first pass on the
    2-sample motion), at the second; converged."""
    asm, home = robot.model.assembler, robot.model.home_q
    q, ok = asm.newton(np.stack([home, home]), np.stack([qa0, qa0 + d]), inverse=False)
    assert ok.all()
    return q[1]


@pytest.mark.parametrize("samples", [2, 41])
def test_the_direct_geometry_of_a_motion_does_not_jump_to_another_assembly(turn_of_the_motors, samples):
    # audit: Newton from the home seed took sample 1 of 2 (and sample 34 of 41) to another assembly,
    # 2.98 rad (2.44 rad) away in the joints, with det Phi_p of the same sign: accepted in silence
    robot, qa0, d, walked = turn_of_the_motors
    det = robot.model.mode_sines(walked, ["det_Phi_p"])[:, 0]
    assert det.min() > 0.13  # regular all along, in the home mode (det > 0): no Type 2 crossed
    s = np.linspace(0.0, 1.0, samples)
    q, _ = robot.direct_geometry(qa0 + s[:, None] * d)
    expected = walked[np.round(s * 400).astype(int)]
    assert np.abs(_angle(q - expected)).max() < 1e-9

    # not vacuous: the seed's Newton (the assembler's first pass) gives another assembly, same mode
    other = _seeds_newton(robot, qa0, d)
    assert np.abs(_angle(other - walked[-1])).max() > 2.0
    assert robot.model.mode_sines(other[None], ["det_Phi_p"])[0, 0] > 0


def test_a_step_is_a_jump_when_it_is_far_from_its_first_order_prediction(turn_of_the_motors):
    from decoupled_rrr.robots.continuation import JUMP, jumps

    robot, qa0, d, walked = turn_of_the_motors
    asm, act = robot.model.assembler, robot.model.tree.actuated
    k = np.arange(0, 400, 40)  # steps of 40 substeps along the motion: a smooth motion, no jump
    assert not jumps(
        asm, walked[k], walked[k + 40], walked[k][:, act], walked[k + 40][:, act], inverse=False
    ).any()
    other = _seeds_newton(robot, qa0, d)
    step = jumps(asm, walked[:1], other[None], walked[:1, act], other[None, act], inverse=False)
    assert step.all() and JUMP < 1  # the one-step Newton's answer is a jump


def test_a_motion_the_geometry_cannot_follow_between_two_samples_is_refused(turn_of_the_motors):
    # main: sample 1 of this 2-sample motion came back as an assembly in the mode (det > 0), though
    # the motion between the samples leaves every assembly: it is now one line naming the sample
    from decoupled_rrr.errors import InputError

    robot, qa0, _, _ = turn_of_the_motors
    d = np.array([0.85, 0.68, 1.68])
    q, dets = robot.model.home_q, []  # the motion walked on 400 substeps, seeds per sample
    for s in np.linspace(0.0, 1.0, 401)[1:]:
        try:
            q, _ = robot.direct_geometry(qa0 + s * d, near=q)
        except InputError:
            break
        dets.append(robot.model.mode_sines(q[None], ["det_Phi_p"])[0, 0])
    assert (
        0.5 < s < 0.6 and dets[-1] < 0.2 * dets[0]
    )  # no assembly past s = 0.54, det falling: a Type 2 boundary
    with pytest.raises(InputError) as exc:
        robot.direct_geometry(np.stack([qa0, qa0 + d]))
    message = str(exc.value)
    assert (
        "\n" not in message and "symmetric_3rrr.toml: sample 1: the direct geometry cannot follow" in message
    )
    assert "from sample 0 to sample 1" in message
