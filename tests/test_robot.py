"""Robot descriptions: the built-in data against its published sources, and the loader's error messages."""

import copy
import math

import numpy as np
import pytest

from plant import RobotDescriptionError, builtin_robots, load_robot, parse_robot
from plant.robot import ROBOTS_DIR, tomllib


def test_builtins_load():
    assert builtin_robots() == ["panda", "puma560", "two_link", "ur5e"]
    assert load_robot("puma560").n == 6
    assert load_robot("two_link").n == 2
    by_path = load_robot(ROBOTS_DIR / "two_link.toml")
    assert by_path.name == "TwoLinkArm" and by_path.source.endswith("two_link.toml")


def test_unknown_builtin_names_the_choices():
    with pytest.raises(FileNotFoundError, match="puma560"):
        load_robot("puma600")


def test_puma_matches_robotics_toolbox_model():
    """Numbers of mdl_puma560.m (Robotics Toolbox for MATLAB), typed independently of the TOML file."""
    r = load_robot("puma560")
    dh = [(l.a, math.degrees(l.alpha), l.d) for l in r.links]
    assert dh == [(0, 90, 0), (0.4318, 0, 0), (0.0203, -90, 0.15005), (0, 90, 0.4318), (0, -90, 0), (0, 0, 0)]
    assert [l.m for l in r.links] == [0, 17.4, 4.8, 0.82, 0.34, 0.09]
    assert [l.G for l in r.links] == [-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686]
    assert [l.Jm for l in r.links] == [200e-6] * 3 + [33e-6] * 3
    assert [l.B for l in r.links] == [1.48e-3, 0.817e-3, 1.38e-3, 71.2e-6, 82.6e-6, 36.7e-6]
    assert [l.Tc for l in r.links] == [
        (0.395, -0.435),
        (0.126, -0.071),
        (0.132, -0.105),
        (11.2e-3, -16.9e-3),
        (9.26e-3, -14.5e-3),
        (3.96e-3, -10.5e-3),
    ]
    np.testing.assert_array_equal(r.links[1].r, [-0.3638, 0.006, 0.2275])
    np.testing.assert_array_equal(r.links[3].r, [0, 0.019, 0])
    np.testing.assert_array_equal(r.links[5].r, [0, 0, 0.032])
    np.testing.assert_array_equal(np.diag(r.links[3].I), [1.8e-3, 1.3e-3, 1.8e-3])
    np.testing.assert_array_equal(np.diag(r.links[4].I), [0.3e-3, 0.4e-3, 0.3e-3])
    np.testing.assert_array_equal(np.diag(r.links[5].I), [0.15e-3, 0.15e-3, 0.04e-3])
    qlim_deg = [(-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266)]
    np.testing.assert_allclose([l.qlim for l in r.links], np.radians(qlim_deg), rtol=1e-15)
    np.testing.assert_array_equal(r.tau_max, [97.6, 186.4, 89.4, 24.2, 20.1, 21.3])
    np.testing.assert_array_equal(r.gravity, [0, 0, -9.81])
    assert r.task_rows("position") == (0, 1, 2) and r.task_rows("pose") == (0, 1, 2, 3, 4, 5)


def test_ur5e_matches_universal_robots_tables():
    """UR's DH page (DH rows, masses, centres of mass) and the ROS 2 description's inertia tensors, typed
    independently of the TOML file."""
    r = load_robot("ur5e")
    assert r.convention == "standard" and r.n == 6
    dh = [(l.a, math.degrees(l.alpha), l.d) for l in r.links]
    assert dh == [(0, 90, 0.1625), (-0.425, 0, 0), (-0.3922, 0, 0), (0, 90, 0.1333), (0, -90, 0.0997), (0, 0, 0.0996)]
    assert [l.m for l in r.links] == [3.761, 8.058, 2.846, 1.37, 1.3, 0.365]
    com = [
        (0, -0.02561, 0.00193),
        (0.2125, 0, 0.11336),
        (0.15, 0, 0.0265),
        (0, -0.0018, 0.01634),
        (0, 0.0018, 0.01634),
        (0, 0, -0.001159),
    ]
    np.testing.assert_array_equal([l.r for l in r.links], com)
    # shoulder (ixx, ixy, ixz, iyy, iyz, izz) and forearm of physical_parameters.yaml
    np.testing.assert_array_equal(
        r.links[0].I,
        [
            [0.00700210, 0.00000073, -0.00001053],
            [0.00000073, 0.00648091, 0.00049994],
            [-0.00001053, 0.00049994, 0.00657286],
        ],
    )
    np.testing.assert_array_equal(
        r.links[2].I,
        [
            [0.00399632, -0.00001365, 0.00137272],
            [-0.00001365, 0.07879254, -0.00000660],
            [0.00137272, -0.00000660, 0.07848510],
        ],
    )
    np.testing.assert_array_equal(r.tau_max, [150, 150, 150, 28, 28, 28])
    np.testing.assert_allclose([l.qlim for l in r.links], [(-2 * math.pi, 2 * math.pi)] * 6, rtol=1e-15)
    assert all(l.Jm == 0 and l.G == 1 and l.B == 0 and l.Tc == (0, 0) for l in r.links)  # none published


def test_panda_matches_franka_and_gaz_tables():
    """Franka's modified-DH table, limits and torques, and Gaz et al.'s (2019) masses, centres of mass and
    inertias (xx, xy, xz, yy, yz, zz), typed independently of the TOML file."""
    r = load_robot("panda")
    assert r.convention == "modified" and r.n == 7
    dh = [(l.a, math.degrees(l.alpha), l.d) for l in r.links]
    assert dh == [
        (0, 0, 0.333),
        (0, -90, 0),
        (0, 90, 0.316),
        (0.0825, 90, 0),
        (-0.0825, -90, 0.384),
        (0, 90, 0),
        (0.088, 90, 0),
    ]
    np.testing.assert_array_equal(r.tool, [0, 0, 0.107])  # the flange row
    assert [l.m for l in r.links] == [4.970684, 0.646926, 3.228604, 3.587895, 1.225946, 1.666555, 0.735522]
    np.testing.assert_array_equal(r.links[3].r, [-5.317e-02, 1.04419e-01, 2.7454e-02])
    np.testing.assert_array_equal(r.links[6].r, [1.0517e-02, -4.252e-03, 6.1597e-02])
    xx, xy, xz, yy, yz, zz = 3.7242e-02, -4.7610e-03, -1.1396e-02, 3.6155e-02, -1.2805e-02, 1.0830e-02  # link 3
    np.testing.assert_array_equal(r.links[2].I, [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    xx, xy, xz, yy, yz, zz = 1.2516e-02, -4.2800e-04, -1.1960e-03, 1.0027e-02, -7.4100e-04, 4.8150e-03  # link 7
    np.testing.assert_array_equal(r.links[6].I, [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    np.testing.assert_array_equal(r.tau_max, [87, 87, 87, 87, 12, 12, 12])
    q_min = [-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973]
    q_max = [2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973]
    np.testing.assert_allclose([l.qlim for l in r.links], np.column_stack([q_min, q_max]), atol=5e-9)


def test_panda_coulomb_levels_are_the_limits_of_the_identified_sigmoid():
    """Gaz et al.'s friction phi1 / (1 + exp(-phi2 (q' + phi3))) - phi1 / (1 + exp(-phi2 phi3)) tends to the
    file's Tc[0] for q' -> +inf and Tc[1] for q' -> -inf (their get_FrictionTorque.m numbers, joints 1 and 4)."""
    r = load_robot("panda")
    for j, (phi1, phi3, phi2) in ((0, (0.54615, 0.039533, 5.1181)), (3, (1.2794, 0.036194, 5.5903))):

        def sigmoid(v, phi1=phi1, phi2=phi2, phi3=phi3):
            return phi1 / (1 + math.exp(-phi2 * (v + phi3))) - phi1 / (1 + math.exp(-phi2 * phi3))

        assert r.links[j].Tc == pytest.approx((sigmoid(50.0), sigmoid(-50.0)), abs=1e-6)


def test_reflected_motor_quantities():
    link = load_robot("puma560").links[0]  # G = -62.6111
    assert link.armature == pytest.approx(200e-6 * 62.6111**2, rel=1e-15)
    assert link.viscous == pytest.approx(1.48e-3 * 62.6111**2, rel=1e-15)
    assert link.coulomb == pytest.approx((0.395 * 62.6111, -0.435 * 62.6111), rel=1e-15)


def test_two_link_is_the_papers_arm():
    r = load_robot("two_link")
    assert [l.a for l in r.links] == [0.55, 0.45]
    assert r.task_rows("position") == (0, 1)
    for link in r.links:  # uniform link: centre of mass at mid-length, Izz = m l^2 / 12
        assert link.r[0] == pytest.approx(-link.a / 2)
        assert link.I[2, 2] == pytest.approx(link.m * link.a**2 / 12)


def test_unknown_task_is_a_clear_error():
    with pytest.raises(ValueError, match="pose"):
        load_robot("two_link").task_rows("pose")


@pytest.fixture
def two_link_data():
    return tomllib.loads((ROBOTS_DIR / "two_link.toml").read_text())


_DELETE = object()


def _set(data, path, value):
    *head, last = path
    target = data
    for key in head:
        target = target[key]
    if value is _DELETE:
        del target[last]
    else:
        target[last] = value


@pytest.mark.parametrize(
    "path, value, field",
    [
        (("links", 0, "a"), _DELETE, "'a'"),
        (("links", 1, "m"), -1.0, "mass m"),
        (("links", 0, "m"), "heavy", "'m'"),
        (("links", 0, "m"), True, "'m'"),
        (("links", 0, "r"), [0.0, 0.0], "'r'"),
        (("links", 0, "r"), [0.0, "x", 0.0], "'r'"),
        (("links", 0, "I"), [-1.0, 1.0, 1.0, 0.0, 0.0, 0.0], "link 1: field 'I': the inertia tensor is not positive"),
        (
            ("links", 1, "I"),
            [0.3, 0.1, 0.1, 0.0, 0.0, 0.0],
            r"link 2: field 'I': principal moments 0\.1, 0\.1, 0\.3 "
            r"kg m\^2 break the triangle inequality \(0\.3 > 0\.1 \+ 0\.1\)",
        ),
        (("links", 0, "I_physical"), "no", "link 1: field 'I_physical' must be true or false"),
        (("links", 0, "alpha_deg"), float("nan"), "'alpha_deg'"),
        (("links", 1, "tau_max"), 0.0, "tau_max"),
        (("links", 0, "qlim_deg"), [90.0, -90.0], "qlim_deg"),
        (("links", 0, "Tc"), [-0.1, 0.1], "Tc"),
        (("links", 0, "Jm"), -1e-6, "Jm"),
        (("links", 0, "G"), 0.0, "G"),
        (("gravity",), _DELETE, "'gravity'"),
        (("gravity",), [0.0, -9.81], "'gravity'"),
        (("tool",), [0.0, 0.0, "x"], "'tool'"),
        (("name",), "Two Link", "'name'"),
        (("links",), [], r"\[\[links\]\]"),
        (("links",), [1, 2], r"\[\[links\]\]"),
        (("tasks",), [0, 1], "'tasks'"),
        (("tasks", "position"), [0, 0], "task 'position'"),
        (("tasks", "position"), [0, 7], "task 'position'"),
        (("tasks", "position"), ["x"], "task 'position'"),
        (("tasks", "position"), [0, 1, 2], "task 'position'"),  # 3 rows for 2 joints
        (("links", 1, "tau_mx"), 10.0, r"link 2: unknown field\(s\) \['tau_mx'\]"),  # a typo, not a default
        (("descripton",), "arm", r"unknown field\(s\) \['descripton'\]"),
        (("convention",), "craig", r"'convention' must be one of \['standard', 'modified'\]"),
        (("links",), [{}] * 8, r"8 \[\[links\]\] tables; at most 7 joints"),
    ],
)
def test_bad_description_names_the_field(two_link_data, path, value, field):
    data = copy.deepcopy(two_link_data)
    _set(data, path, value)
    with pytest.raises(RobotDescriptionError, match=field):
        parse_robot(data, "bad.toml")


def test_the_triangle_inequality_is_checked_on_the_principal_moments(two_link_data):
    """A diagonal that looks physical can hide principal moments that are not (products of inertia)."""
    data = copy.deepcopy(two_link_data)
    # [[1, 0.9, 0], [0.9, 1, 0], [0, 0, 1]] has the principal moments 0.1, 1, 1.9 about its axes: 1.9 > 1.1.
    data["links"][0]["I"] = [1.0, 1.0, 1.0, 0.9, 0.0, 0.0]
    with pytest.raises(RobotDescriptionError, match=r"link 1: field 'I': principal moments 0\.1, 1, 1\.9"):
        parse_robot(data, "bad.toml")
    data["links"][0]["I"] = [1.0, 1.0, 1.0, 0.5, 0.0, 0.0]  # 0.5, 1, 1.5: a flat body, on the boundary
    parse_robot(data, "ok.toml")
    data["links"][0]["I"] = [2.0, 0.5, 0.5, 0.0, 0.0, 0.0]  # not a rigid body's, declared as such
    data["links"][0]["I_physical"] = False
    assert parse_robot(data, "published.toml").links[0].I[0, 0] == 2.0


def test_puma_links_1_and_3_declare_their_published_inertia():
    """The toolbox's link 1 (only Iyy) and link 3 (Iyy > Ixx + Izz) are no rigid body's inertia; the file says
    so, and without that it is refused naming the link."""
    text = (ROBOTS_DIR / "puma560.toml").read_text()
    data = tomllib.loads(text)
    assert [link.get("I_physical", True) for link in data["links"]] == [False, True, False, True, True, True]
    del data["links"][2]["I_physical"]
    with pytest.raises(RobotDescriptionError, match=r"link 3: field 'I': principal moments 0\.0125, 0\.066, 0\.086"):
        parse_robot(data, "puma560.toml")


def test_link_errors_say_which_link(two_link_data):
    data = copy.deepcopy(two_link_data)
    del data["links"][1]["d"]
    with pytest.raises(RobotDescriptionError, match="link 2: missing field 'd'"):
        parse_robot(data, "bad.toml")


def test_invalid_toml_names_the_file(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("name = \n")
    with pytest.raises(RobotDescriptionError, match="broken.toml: not valid TOML"):
        load_robot(path)
