"""Static axle loads (paper §2, Eq. 5) and the Fig. 2 plot."""

from __future__ import annotations
import dataclasses

import json
import math
import threading

import numpy as np
import pytest

from busopt.loads import (
    GRAVITY,
    UnloadingAccelerations,
    axle_load_table,
    axle_loads,
    equal_load_acceleration,
    format_axle_load_rows,
    unloading_accelerations,
)

# The paper's bus (Yutong ZK6105HNGS1): 12 000 kg, wheelbase 9 m with the rear axle carrying 2/3 of
# the weight, so b = 6 m (CG -> front axle), c = 3 m (CG -> rear axle), CG height 1.5 m.
M, B, C, H = 12000.0, 6.0, 3.0, 1.5
A_FIG2 = np.linspace(-10.0, 8.0, 181)


def test_gravity_constant_is_9_81():
    assert GRAVITY == 9.81


def test_forces_sum_to_weight_for_every_acceleration():
    front, rear = axle_loads(M, B, C, H, A_FIG2)
    # Acceleration only transfers load between the axles: vertical equilibrium F_f + F_r = m g.
    np.testing.assert_allclose(front + rear, M * GRAVITY, rtol=1e-14)


def test_moment_balance_about_cg():
    # Axes x forward, z up, pitch moment positive nose-up.  About the CG: the front support force
    # (lever b ahead) gives +F_f b; the rear one (lever c behind) gives -F_r c; the ground's total
    # longitudinal force m a acts h below the CG and pushes forward, giving +m a h (a forward push
    # below the CG lifts the nose, which is why the front unloads when accelerating).  Gravity and
    # the D'Alembert force act at the CG and give no moment.  A non-pitching body needs the sum to
    # vanish: F_f b - F_r c + m a h = 0.
    front, rear = axle_loads(M, B, C, H, A_FIG2)
    residual = front * B - rear * C + M * A_FIG2 * H
    np.testing.assert_allclose(residual, 0.0, atol=1e-9 * M * GRAVITY * (B + C))
    # The sign matters: the opposite convention would not balance for a != 0.
    wrong = front * B - rear * C - M * A_FIG2 * H
    assert np.max(np.abs(wrong)) > 1e5


def test_paper_equations_3_and_4():
    # Eq. (3): b P + h F_g - (b + c) F_NB = 0;  Eq. (4): (b + c) F_NA + h F_g - c P = 0.
    front, rear = axle_loads(M, B, C, H, A_FIG2)
    p, fg = M * GRAVITY, M * A_FIG2
    np.testing.assert_allclose(B * p + H * fg - (B + C) * rear, 0.0, atol=1e-8)
    np.testing.assert_allclose((B + C) * front + H * fg - C * p, 0.0, atol=1e-8)


def test_paper_bus_at_constant_speed():
    front, rear = axle_loads(M, B, C, H, 0.0)
    # a = 0: F_rear = m g b/L = 12000 * 9.81 * 6/9 = 78 480 N = 2/3 m g; F_front = 39 240 N.
    assert float(rear) == pytest.approx(2.0 / 3.0 * M * GRAVITY, rel=1e-15)
    assert float(rear) == pytest.approx(78480.0, rel=1e-15)
    assert float(front) == pytest.approx(39240.0, rel=1e-15)


def test_paper_bus_hand_values_at_fig2_ends():
    # a = 8: F_front = 12000 (3*9.81 - 1.5*8)/9 = 12000 * 17.43/9 = 23 240 N,
    #        F_rear  = 12000 (6*9.81 + 1.5*8)/9 = 12000 * 70.86/9 = 94 480 N.
    # a = -10: F_front = 12000 (29.43 + 15)/9 = 59 240 N, F_rear = 12000 (58.86 - 15)/9 = 58 480 N.
    front, rear = axle_loads(M, B, C, H, np.array([8.0, -10.0]))
    np.testing.assert_allclose(front, [23240.0, 59240.0], rtol=1e-13)
    np.testing.assert_allclose(rear, [94480.0, 58480.0], rtol=1e-13)


def test_broadcasting_keeps_the_shape_of_acceleration():
    a = np.linspace(-1.0, 1.0, 12).reshape(3, 4)
    front, rear = axle_loads(M, B, C, H, a)
    assert front.shape == rear.shape == (3, 4)


def test_zero_load_exactly_at_unloading_accelerations():
    u = unloading_accelerations(M, B, C, H)
    assert isinstance(u, UnloadingAccelerations)
    # Front: c g / h = 3 * 9.81 / 1.5 = 19.62 m/s^2; rear: -b g / h = -6 * 9.81/1.5 = -39.24 m/s^2.
    assert u.front == pytest.approx(19.62, rel=1e-15)
    assert u.rear == pytest.approx(-39.24, rel=1e-15)
    front_at, _ = axle_loads(M, B, C, H, u.front)
    _, rear_at = axle_loads(M, B, C, H, u.rear)
    assert abs(float(front_at)) <= 1e-9 * M * GRAVITY
    assert abs(float(rear_at)) <= 1e-9 * M * GRAVITY
    # Both lie outside Fig. 2's range: "the critical takeoff condition is met with difficulty".
    assert not (A_FIG2[0] <= u.front <= A_FIG2[-1])
    assert not (A_FIG2[0] <= u.rear <= A_FIG2[-1])
    with pytest.raises(dataclasses.FrozenInstanceError):
        u.front = 0.0  # frozen
    assert u.to_dict() == {"front": u.front, "rear": u.rear}


def test_unloading_with_zero_cg_height_is_infinite():
    u = unloading_accelerations(M, B, C, 0.0)
    assert u.front == math.inf and u.rear == -math.inf


def test_equal_load_acceleration_matches_paper_remark():
    # (c - b) g / (2 h) = -3 * 9.81 / 3 = -9.81 m/s^2: the rear carries more for a > -9.81.
    a_eq = equal_load_acceleration(B, C, H)
    assert a_eq == pytest.approx(-9.81, rel=1e-15)
    front, rear = axle_loads(M, B, C, H, a_eq)
    assert float(front) == pytest.approx(float(rear), rel=1e-12)
    # So at the very end of Fig. 2's range, a = -10 m/s^2, the FRONT axle carries more
    # (59.24 kN vs 58.48 kN): the paper's "rear always greater when a > -10" holds for a > -9.81.
    front, rear = axle_loads(M, B, C, H, -10.0)
    assert float(front) > float(rear)
    # The literal reading of "the front wheel is 1/3 from the centre of gravity" (b = 3, c = 6)
    # would put 2/3 of the weight on the front axle, contradicting the paper's own 2/3-rear claim.
    front, rear = axle_loads(M, 3.0, 6.0, H, 0.0)
    assert float(front) == pytest.approx(2.0 / 3.0 * M * GRAVITY, rel=1e-15)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(mass=0.0), "mass"),
        (dict(cg_to_front_axle=-1.0), "cg_to_front_axle"),
        (dict(cg_to_rear_axle=math.nan), "cg_to_rear_axle"),
        (dict(cg_height=-0.1), "cg_height"),
        (dict(g=0.0), "g"),
    ],
)
def test_bad_parameters_name_the_field(kwargs, name):
    args = dict(mass=M, cg_to_front_axle=B, cg_to_rear_axle=C, cg_height=H, acceleration=0.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        axle_loads(**args)


def test_table_rows_json_and_shares():
    rows = axle_load_table(M, B, C, H, [-10.0, 0.0, 8.0])
    assert isinstance(rows, list) and len(rows) == 3
    assert set(rows[0]) == {"acceleration", "F_front", "F_rear", "front_share", "rear_share"}
    for row in rows:
        assert row["front_share"] + row["rear_share"] == pytest.approx(1.0, rel=1e-14)
    assert rows[1]["rear_share"] == pytest.approx(2.0 / 3.0, rel=1e-15)
    assert rows[2]["acceleration"] == 8.0
    assert rows[2]["F_front"] == pytest.approx(23240.0, rel=1e-13)
    # Plain floats: JSON takes the rows as they are.
    assert json.loads(json.dumps(rows)) == rows
    text = format_axle_load_rows(rows)
    assert "78.480" in text and "66.67" in text


def test_png_is_written_and_valid(tmp_path):
    from busopt.plotting import plot_axle_loads

    path = plot_axle_loads(M, B, C, H, tmp_path / "sub" / "fig2.png")
    data = path.read_bytes()
    # PNG signature, then the IHDR chunk first, and an IEND chunk closing the file.
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert data[12:16] == b"IHDR"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert width > 100 and height > 100
    assert data[-8:-4] == b"IEND"


def test_png_with_takeoff_inside_range_and_from_threads(tmp_path):
    from busopt.plotting import plot_axle_loads

    # Range covering both take-off points, drawn from two threads at once: the Figure/Agg path
    # uses no global pyplot state, so this must work.
    paths = [tmp_path / f"wide{i}.png" for i in range(2)]
    threads = [
        threading.Thread(
            target=plot_axle_loads,
            args=(M, B, C, H, p),
            kwargs=dict(accelerations=np.linspace(-45.0, 25.0, 141)),
        )
        for p in paths
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_importing_busopt_does_not_touch_the_matplotlib_backend():
    import subprocess
    import sys

    code = (
        "import matplotlib, busopt, busopt.loads, busopt.plotting, sys;"
        "sys.exit(0 if 'matplotlib.pyplot' not in sys.modules else 1)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
