"""Trajectory segments, profiles and the paper's desired trajectory (section 4)."""

import math

import numpy as np
import pytest
import yaml

from flexjoint_core.exceptions import ConfigError
from flexjoint_core.trajectory import (
    HybridTrajectory,
    Profile,
    Segment,
    SegmentKind,
    paper_trajectory,
)
from flexjoint_core.trajectory_file import trajectory_from_dict, trajectory_to_dict

CONST = SegmentKind.CONSTANT
CYC = SegmentKind.CYCLOIDAL
T1, T, T2 = 0.05, 0.5, 0.05
LEFT = 1e-7  # "t_b minus": well outside the 1e-9 s boundary tolerance


# ---- the printed piecewise definitions of section 4, transcribed literally -------------------------------


def x2_printed(t):
    if t < T1:
        return 0.66
    if t < T1 + T:
        return 0.66 + 0.5 / T * (t - T1 - T / (2 * math.pi) * math.sin(2 * math.pi * (t - T1) / T))
    return 1.16


def x3_printed(t):
    if t < T1:
        return 0.22
    if t < T1 + T:
        return 0.22 - 0.5 / T * (t - T1 - T / (2 * math.pi) * math.sin(2 * math.pi * (t - T1) / T))
    return -0.28


def lambda_printed(t):
    if t < T1:
        return 50 / T1 * (t - T1 / (2 * math.pi) * math.sin(2 * math.pi * t / T1))
    if t < T1 + T:
        return 50.0
    if t < T1 + T + T2:
        tau = t - T1 - T
        return 50 - 50 / T2 * (tau - T2 / (2 * math.pi) * math.sin(2 * math.pi * tau / T2))
    return 0.0


# ---- single segments: exact derivatives against central finite differences ---------------------------

SEGMENTS = [
    Segment(CYC, 0.05, 0.5, 0.66, 1.16),  # the deployment motion
    Segment(CYC, 0.05, 0.5, 0.22, -0.28),
    Segment(CYC, 0.0, 0.05, 0.0, 50.0),  # the force rise
    Segment(CYC, 0.55, 0.05, 50.0, 0.0),  # the force return
    Segment(CONST, 1.0, 2.0, -0.3, -0.3),
]


@pytest.mark.parametrize("seg", SEGMENTS, ids=lambda s: f"{s.kind.name}-{s.start_value}-{s.end_value}")
def test_segment_derivatives_match_central_differences(seg):
    D = seg.duration_s
    h = 1e-5 * D
    delta = seg.end_value - seg.start_value
    omega = 2 * math.pi / D
    for frac in (0.07, 0.25, 0.4, 0.5, 0.77, 0.93):
        t = seg.start_time_s + frac * D
        plus = seg.evaluate(t + h, 4)
        minus = seg.evaluate(t - h, 4)
        at = seg.evaluate(t, 4)
        for k in range(1, 5):
            fd = (plus[k - 1] - minus[k - 1]) / (2 * h)
            scale = max(abs(delta) / D * omega ** (k - 1), 1e-12)  # max |v^(k)| over the segment
            assert abs(at[k] - fd) <= 1e-6 * scale, (frac, k, at[k], fd)


def test_cycloid_matches_its_closed_form_and_rests_at_both_ends():
    seg = Segment(CYC, 0.2, 0.4, 1.0, 3.0)
    D, delta, w = 0.4, 2.0, 2 * math.pi / 0.4
    for tau in (0.0, 0.03, 0.2, 0.31):
        v = seg.evaluate(0.2 + tau, 4)
        assert v[0] == pytest.approx(1.0 + delta * (tau / D - math.sin(w * tau) / (2 * math.pi)), abs=1e-14)
        assert v[1] == pytest.approx(delta / D * (1 - math.cos(w * tau)), abs=1e-12)
        assert v[2] == pytest.approx(delta / D * w * math.sin(w * tau), abs=1e-10)
        assert v[3] == pytest.approx(delta / D * w**2 * math.cos(w * tau), abs=1e-8)
        assert v[4] == pytest.approx(-delta / D * w**3 * math.sin(w * tau), abs=1e-6)
    start, end = seg.evaluate(0.2, 3), seg.evaluate(0.6, 3)
    assert start[:3].tolist() == [1.0, 0.0, 0.0]
    assert end[0] == pytest.approx(3.0, abs=1e-14)
    assert end[1] == pytest.approx(0.0, abs=1e-12) and end[2] == pytest.approx(0.0, abs=1e-9)
    # the jerk is delta/D w^2 at both ends: it jumps against a neighbouring constant segment
    assert start[3] == pytest.approx(delta / D * w**2) and end[3] == pytest.approx(delta / D * w**2)


def test_higher_orders_than_four_are_available():
    seg = Segment(CYC, 0.0, 1.0, 0.0, 1.0)
    v = seg.evaluate(0.3, 6)
    h = 1e-5
    fd = (seg.evaluate(0.3 + h, 5)[5] - seg.evaluate(0.3 - h, 5)[5]) / (2 * h)
    assert v[6] == pytest.approx(fd, rel=1e-6)


def test_constant_segment_has_zero_derivatives():
    v = Segment(CONST, 0.0, math.inf, 2.5, 2.5).evaluate(1e6, 4)
    assert v.tolist() == [2.5, 0.0, 0.0, 0.0, 0.0]


def test_segment_kind_numbers_and_int_kinds():
    assert int(SegmentKind.CONSTANT) == 0 and int(SegmentKind.CYCLOIDAL) == 1
    assert Segment(1, 0.0, 1.0, 0.0, 1.0).kind is SegmentKind.CYCLOIDAL
    with pytest.raises(ConfigError, match="kind"):
        Segment(2, 0.0, 1.0, 0.0, 1.0)


# ---- the paper trajectory -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def paper():
    return paper_trajectory()


def test_paper_values_equal_the_printed_definitions_on_a_grid(paper):
    # grid includes the boundaries themselves (right-continuity) and points just before them
    ts = np.concatenate([np.linspace(0.0, 0.7, 701), [b - LEFT for b in (0.05, 0.55, 0.6)]])
    for t in ts:
        y = paper.motion_derivatives(t)
        lam = paper.force_derivatives(t)
        assert y[0, 0] == pytest.approx(x2_printed(t), abs=1e-12), t
        assert y[0, 1] == pytest.approx(x3_printed(t), abs=1e-12), t
        assert lam[0, 0] == pytest.approx(lambda_printed(t), abs=1e-10), t
        assert -1e-12 <= lam[0, 0] <= 50.0 + 1e-12


def test_paper_rates_equal_differences_of_the_printed_definitions(paper):
    h = 1e-7
    for t in np.linspace(0.001, 0.699, 137):
        if any(abs(t - b) < 2 * h for b in (0.05, 0.55, 0.6)):
            continue
        y = paper.motion_derivatives(t)
        lam = paper.force_derivatives(t)
        assert y[1, 0] == pytest.approx((x2_printed(t + h) - x2_printed(t - h)) / (2 * h), abs=1e-6)
        assert y[1, 1] == pytest.approx((x3_printed(t + h) - x3_printed(t - h)) / (2 * h), abs=1e-6)
        assert lam[1, 0] == pytest.approx((lambda_printed(t + h) - lambda_printed(t - h)) / (2 * h), abs=1e-4)


def test_paper_initial_step_and_start(paper):
    y = paper.motion_derivatives(0.0)
    lam = paper.force_derivatives(0.0)
    assert y[0].tolist() == [0.66, 0.22]  # a step from the rest position x = (., 0.6160, 0.1830)
    assert np.all(y[1:] == 0.0)
    assert lam[:, 0].tolist() == [0.0, 0.0, 0.0]
    assert paper.start_time_s == 0.0
    with pytest.raises(ValueError, match="before"):
        paper.motion_derivatives(-1e-3)
    with pytest.raises(ValueError):
        paper.force_derivatives(-1e-3)


def test_paper_force_rise(paper):
    assert paper.force_derivatives(0.025)[0, 0] == pytest.approx(25.0, abs=1e-12)
    # peak rate of the rise at its midpoint: 2 * 50 / T1
    assert paper.force_derivatives(0.025)[1, 0] == pytest.approx(2 * 50 / T1)
    before = paper.force_derivatives(T1 - LEFT)[:, 0]
    assert before[0] == pytest.approx(50.0, abs=1e-6) and abs(before[1]) < 1e-3


def test_paper_boundary_at_T1(paper):
    jerk = 0.5 / T * (2 * math.pi / T) ** 2
    before = paper.motion_derivatives(T1 - LEFT)
    at = paper.motion_derivatives(T1)
    after = paper.motion_derivatives(T1 + 1e-6)
    assert before[:, 0].tolist() == [0.66, 0.0, 0.0, 0.0, 0.0]
    assert before[:, 1].tolist() == [0.22, 0.0, 0.0, 0.0, 0.0]
    # position, velocity, acceleration continuous; jerk jumps from 0 to +-(0.5/T)(2 pi/T)^2
    assert at[:3, 0].tolist() == [0.66, 0.0, 0.0] and at[:3, 1].tolist() == [0.22, 0.0, 0.0]
    assert at[3].tolist() == pytest.approx([jerk, -jerk])
    assert at[4].tolist() == [0.0, 0.0]
    assert after[3].tolist() == pytest.approx([jerk, -jerk], rel=1e-6)
    lam = paper.force_derivatives(T1)[:, 0]
    assert lam.tolist() == [50.0, 0.0, 0.0]


def test_paper_middle_of_the_motion(paper):
    y = paper.motion_derivatives(T1 + T / 2)
    assert y[0].tolist() == pytest.approx([0.91, -0.03], abs=1e-14)
    assert y[1].tolist() == pytest.approx([2 * 0.5 / T, -2 * 0.5 / T])  # peak velocity 2 m/s
    assert abs(y[2, 0]) < 1e-9 and abs(y[4, 0]) < 1e-3  # zero crossings of acceleration and jerk rate


def test_paper_boundary_at_T1_plus_T(paper):
    jerk = 0.5 / T * (2 * math.pi / T) ** 2
    before = paper.motion_derivatives(T1 + T - LEFT)
    at = paper.motion_derivatives(T1 + T)
    assert before[0].tolist() == pytest.approx([1.16, -0.28], abs=1e-12)
    assert np.abs(before[1:3]).max() < 1e-4
    assert before[3].tolist() == pytest.approx([jerk, -jerk], rel=1e-6)  # jerk at the end of the cycloid
    assert at[0].tolist() == pytest.approx([1.16, -0.28], abs=1e-15)
    assert np.all(at[1:] == 0.0)  # jerk jumps back to 0
    assert paper.motion_derivatives(0.55)[0, 0] == pytest.approx(1.16, abs=1e-15)
    lam = paper.force_derivatives(T1 + T)[:, 0]
    assert lam[0] == 50.0 and lam[1] == 0.0 and lam[2] == 0.0  # start of the return
    assert paper.force_derivatives(T1 + T + T2 / 2)[0, 0] == pytest.approx(25.0, abs=1e-12)
    assert paper.force_derivatives(T1 + T + T2 / 2)[1, 0] == pytest.approx(-2 * 50 / T2)


def test_paper_boundary_at_the_force_release_and_hold(paper):
    t_end = T1 + T + T2
    assert paper.force_derivatives(t_end - LEFT)[0, 0] == pytest.approx(0.0, abs=1e-6)
    assert paper.force_derivatives(t_end)[:, 0].tolist() == [0.0, 0.0, 0.0]
    assert paper.force_derivatives(0.6)[:, 0].tolist() == [0.0, 0.0, 0.0]
    for t in (0.6, 1.0, 10.0, 1e4):
        y = paper.motion_derivatives(t)
        assert y[0].tolist() == pytest.approx([1.16, -0.28], abs=1e-15)
        assert np.all(y[1:] == 0.0)
        assert paper.force_derivatives(t)[:, 0].tolist() == [0.0, 0.0, 0.0]


def test_paper_boundaries_and_names(paper):
    assert paper.boundaries == pytest.approx((0.0, 0.05, 0.55, 0.6))
    assert paper.motion[0].boundaries == pytest.approx((0.0, 0.05, 0.55))
    assert paper.force[0].boundaries == pytest.approx((0.0, 0.05, 0.55, 0.6))
    assert paper.motion_names == ("x2", "x3") and paper.force_names == ("lambda",)
    assert paper.motion_dim == 2 and paper.force_dim == 1
    assert paper.end_time_s == pytest.approx(0.6)


def test_sample_times_k_h_switch_at_the_intended_sample(paper):
    h = 0.001
    t_release = T1 + T + T2
    assert 600 * h < t_release  # 0.6 < 0.6000000000000001: rounding puts the sample before the boundary
    assert paper.force[0].segment_index(600 * h) == paper.force[0].segment_index(t_release) == 3
    assert paper.force[0].segment_index(599 * h) == 2


def test_segment_index_and_right_continuity():
    p = Profile([Segment(CONST, 0.0, 1.0, 1.0, 1.0), Segment(CYC, 1.0, 1.0, 1.0, 2.0)], name="p")
    assert p.boundaries == (0.0, 1.0, 2.0)
    assert [p.segment_index(t) for t in (0.0, 0.5, 1.0 - LEFT, 1.0, 1.5, 2.0, 5.0)] == [0, 0, 0, 1, 1, 2, 2]
    assert p.evaluate(1.0, 3)[3] == pytest.approx((2 * math.pi) ** 2)  # new segment's jerk at t_b
    assert p.evaluate(1.0 - LEFT, 3)[3] == 0.0
    assert p.evaluate(2.0, 3).tolist() == [2.0, 0.0, 0.0, 0.0]  # hold after the finite end
    with pytest.raises(ValueError):
        p.segment_index(-LEFT)
    with pytest.raises(ValueError):
        p.evaluate(float("nan"), 1)
    with pytest.raises(ValueError):
        p.evaluate(0.5, -1)


def test_a_profile_may_start_later_and_may_jump():
    p = Profile([Segment(CONST, 2.0, 1.0, 0.0, 0.0), Segment(CONST, 3.0, math.inf, 5.0, 5.0)])
    with pytest.raises(ValueError):
        p.evaluate(1.99, 0)
    assert p.evaluate(2.99, 0)[0] == 0.0 and p.evaluate(3.0, 0)[0] == 5.0


# ---- refused inputs -------------------------------------------------------------------------------


def _profile(*segments):
    return Profile([Segment(*s) for s in segments])


def test_overlapping_segments_are_refused():
    with pytest.raises(ConfigError, match=r"segments\[1\]\.start_time_s.*overlap"):
        _profile((CONST, 0.0, 1.0, 0.0, 0.0), (CONST, 0.5, 1.0, 0.0, 0.0))


def test_unordered_segments_are_refused():
    with pytest.raises(ConfigError, match=r"segments\[1\]\.start_time_s.*unordered"):
        _profile((CONST, 1.0, 1.0, 0.0, 0.0), (CONST, 0.0, 1.0, 0.0, 0.0))


def test_gapped_segments_are_refused_but_rounding_is_accepted():
    with pytest.raises(ConfigError, match=r"segments\[2\]\.start_time_s.*gap of 0\.1"):
        _profile((CONST, 0.0, 1.0, 0.0, 0.0), (CYC, 1.0, 1.0, 0.0, 1.0), (CONST, 2.1, 1.0, 1.0, 1.0))
    p = _profile((CONST, 0.1, 0.2, 0.0, 0.0), (CONST, 0.3, 1.0, 1.0, 1.0))  # 0.1 + 0.2 != 0.3
    assert p.segment_index(0.3) == 1


@pytest.mark.parametrize("duration", [0.0, -0.1, float("nan"), -math.inf])
def test_non_positive_duration_is_refused(duration):
    with pytest.raises(ConfigError, match="duration_s"):
        Segment(CONST, 0.0, duration, 0.0, 0.0)


@pytest.mark.parametrize("field", ["start_time_s", "start_value", "end_value"])
@pytest.mark.parametrize("bad", [float("nan"), math.inf])
def test_non_finite_numbers_are_refused(field, bad):
    args = {"kind": CYC, "start_time_s": 0.0, "duration_s": 1.0, "start_value": 0.0, "end_value": 1.0}
    args[field] = bad
    with pytest.raises(ConfigError, match=field):
        Segment(**args)


def test_constant_with_a_different_end_is_refused():
    with pytest.raises(ConfigError, match="end_value"):
        Segment(CONST, 0.0, 1.0, 0.0, 0.1)


def test_infinite_cycloid_is_refused():
    with pytest.raises(ConfigError, match="duration_s"):
        Segment(CYC, 0.0, math.inf, 0.0, 1.0)


def test_unbounded_segment_before_the_last_is_refused():
    with pytest.raises(ConfigError, match=r"segments\[0\]\.duration_s"):
        _profile((CONST, 0.0, math.inf, 0.0, 0.0), (CONST, 1.0, 1.0, 0.0, 0.0))


def test_empty_profile_and_bad_channels_are_refused():
    with pytest.raises(ConfigError, match="segments"):
        Profile([])
    with pytest.raises(ConfigError, match=r"motion\[0\]"):
        HybridTrajectory([Segment(CONST, 0.0, 1.0, 0.0, 0.0)], [])
    with pytest.raises(ConfigError):
        HybridTrajectory([], [])


def test_string_numbers_are_refused():
    with pytest.raises(ConfigError, match="start_value"):
        Segment(CONST, 0.0, 1.0, "1.0", "1.0")


# ---- dicts and in-place evaluation ----------------------------------------------------------------


def test_dict_round_trip_through_yaml(paper):
    d = trajectory_to_dict(paper)
    assert d["motion"][0]["segments"][1] == {
        "kind": "cycloidal",
        "start_time_s": 0.05,
        "duration_s": 0.5,
        "start_value": 0.66,
        "end_value": pytest.approx(1.16, abs=1e-15),
    }
    assert d["force"][0]["segments"][3]["duration_s"] == math.inf
    back = trajectory_from_dict(yaml.safe_load(yaml.safe_dump(d)))
    assert trajectory_to_dict(back) == d
    assert back.motion_names == paper.motion_names and back.force_names == paper.force_names
    for a, b in zip(back.motion + back.force, paper.motion + paper.force, strict=True):
        assert a.segments == b.segments
    for t in (0.0, 0.03, 0.3, 0.58, 2.0):
        assert np.array_equal(back.motion_derivatives(t), paper.motion_derivatives(t))
        assert np.array_equal(back.force_derivatives(t), paper.force_derivatives(t))


def test_dict_errors_name_the_key_path(paper):
    def broken(edit):
        d = trajectory_to_dict(paper)
        edit(d)
        with pytest.raises(ConfigError) as err:
            trajectory_from_dict(d)
        return err.value.field

    assert (
        broken(lambda d: d["motion"][1]["segments"][2].update(kind="quintic")) == "motion[1].segments[2].kind"
    )
    assert (
        broken(lambda d: d["force"][0]["segments"][1].pop("duration_s")) == "force[0].segments[1].duration_s"
    )
    assert broken(lambda d: d.pop("force")) == "force"
    assert broken(lambda d: d["motion"][0].pop("name")) == "motion[0].name"
    assert (
        broken(lambda d: d["motion"][0]["segments"][0].update(durations=1.0))
        == "motion[0].segments[0].durations"
    )
    assert broken(lambda d: d["motion"][0]["segments"][1].update(duration_s=-1.0)) == (
        "motion[0].segments[1].duration_s"
    )
    assert broken(lambda d: d["motion"][0]["segments"][1].update(duration_s=0.4)) == (
        "motion[0].segments[2].start_time_s"
    )
    assert broken(lambda d: d["force"][0].update(segments="none")) == "force[0].segments"


def test_kind_names_are_case_insensitive(paper):
    d = trajectory_to_dict(paper)
    d["motion"][0]["segments"][1]["kind"] = "Cycloidal"
    assert trajectory_from_dict(d).motion[0].segments[1].kind is SegmentKind.CYCLOIDAL


def test_evaluate_into_equals_evaluate(paper):
    out = np.empty(5)
    y_out = np.empty((5, 2))
    lam_out = np.empty((3, 1))
    for t in np.linspace(0.0, 0.7, 71):
        for p in paper.motion + paper.force:
            assert p.evaluate_into(t, out) is out
            assert np.array_equal(out, p.evaluate(t, 4))
        assert paper.motion_derivatives(t, out=y_out) is y_out
        assert paper.force_derivatives(t, out=lam_out) is lam_out
        assert np.array_equal(y_out, np.column_stack([p.evaluate(t, 4) for p in paper.motion]))
        assert np.array_equal(lam_out, np.column_stack([p.evaluate(t, 2) for p in paper.force]))
    with pytest.raises(ValueError):
        paper.motion_derivatives(0.1, out=np.empty((4, 2)))
    with pytest.raises(ValueError):
        paper.motion[0].evaluate_into(0.1, np.empty((5, 1)))
